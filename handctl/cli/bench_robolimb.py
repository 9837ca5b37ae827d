"""``handctl bench robolimb``: codec throughput against the CAN bus limit, command-to-feedback
round trip on a virtual bus, and the driver's CPU cost for six digits at 50 Hz."""

from __future__ import annotations

import argparse
import itertools
import time
from typing import Any

import numpy as np

from .common import add_common, emit, positive_float, positive_int

__all__ = ["register", "run_bench"]

BITRATE = 1_000_000
#: bits of a standard data frame with 4 data bytes: SOF, id, RTR, IDE, r0, DLC, data, CRC,
#: CRC delimiter, ACK slot + delimiter, EOF, interframe space
FRAME_BITS = 1 + 11 + 1 + 1 + 1 + 4 + 32 + 15 + 1 + 2 + 7 + 3
#: worst-case stuff bits over the stuffed part (SOF..CRC, 66 bits): one per 4 after the first
WORST_STUFF_BITS = (1 + 11 + 1 + 1 + 1 + 4 + 32 + 15 - 1) // 4
_channels = itertools.count()


def register(benches: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = benches.add_parser("robolimb", help="Robo-Limb codec, virtual-bus round trip and driver CPU cost")
    add_common(p)
    p.add_argument("--frames", type=positive_int, default=100_000, help="frames encoded and decoded")
    p.add_argument("--roundtrips", type=positive_int, default=200, help="command-to-feedback round trips")
    p.add_argument("--sim-s", type=positive_float, default=20.0, help="simulated seconds for the CPU measurement")
    p.set_defaults(func=_main)


def bench_codec(frames: int, seed: int) -> float:
    """Feedback frames encoded and decoded per second (one frame = one encode + one decode)."""
    from ..drivers.robolimb import codec

    rng = np.random.default_rng(seed)
    digits = rng.integers(1, 7, frames).tolist()
    status = rng.integers(0, 5, frames).tolist()
    raw = rng.integers(0, 4096, frames).tolist()
    start = time.perf_counter()
    for d, s, r in zip(digits, status, raw):
        frame_id, data = codec.encode_feedback(d, s, r)
        codec.decode_feedback(frame_id, data)
    return frames / (time.perf_counter() - start)


def bench_roundtrip(n: int) -> list[float]:
    """Wall-clock ms from ``move_digit`` to the driver holding feedback that reflects it.

    A responder thread on another virtual bus end answers every command frame at once with
    the matching status, so this is the software path (python-can, Notifier, codec, driver);
    a real hand adds up to one 20 ms feedback period.
    """
    import can

    import handctl
    from handctl.drivers.robolimb import codec
    from handctl.types import DigitMotion

    channel = f"bench-{next(_channels)}"
    peer = can.Bus(interface="virtual", channel=channel)

    def respond(msg: can.Message) -> None:
        if codec.COMMAND_BASE_ID < msg.arbitration_id <= codec.COMMAND_BASE_ID + 6:
            cmd = codec.decode_digit_command(msg.arbitration_id, bytes(msg.data))
            frame_id, data = codec.encode_feedback(cmd.digit, int(cmd.motion), 600)
            peer.send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))

    notifier = can.Notifier(peer, [respond], timeout=0.05)
    hand = handctl.open_hand(f"robolimb+can://virtual/{channel}?serial_timeout_s=0&open_timeout_s=0&watchdog_s=5&feedback_timeout_s=5")
    times = []
    try:
        hand.enable()
        st = hand._digits["index"]  # type: ignore[attr-defined]
        for i in range(n):
            motion = DigitMotion.CLOSE if i % 2 == 0 else DigitMotion.OPEN
            t0 = time.perf_counter()
            hand.move_digit("index", motion)
            while st.feedback is None or int(st.feedback.status) != int(motion):
                if time.perf_counter() - t0 > 1.0:
                    break
                time.sleep(0)
            times.append((time.perf_counter() - t0) * 1000)
    finally:
        hand.close()
        notifier.stop()
        peer.shutdown()
    return times


def bench_emulated_roundtrip(n: int, seed: int) -> list[float]:
    """Simulated ms from ``move_digit`` to a ``read()`` that shows the digit moving, through
    the driver, the virtual bus and the firmware emulator (its 20 ms feedback grid included),
    for commands at random phases of that grid."""
    import handctl
    from handctl.sim import SimWorld
    from handctl.types import DigitMotion, DigitStatus

    rng = np.random.default_rng(seed)
    world = SimWorld(seed=seed)
    out = []
    with handctl.open_hand("sim://robolimb?watchdog_s=5", world=world) as hand:
        hand.enable()
        for i in range(n):
            world.advance(0.3 + float(rng.uniform(0, 0.02)))
            motion = DigitMotion.CLOSE if i % 2 == 0 else DigitMotion.OPEN
            want = DigitStatus.CLOSING if motion == DigitMotion.CLOSE else DigitStatus.OPENING
            t0 = world.now()
            hand.move_digit("index", motion, duration_s=0.1)
            while hand.read().status[1] != want and world.now() - t0 < 0.2:
                world.advance(0.0005)
            out.append((world.now() - t0) * 1000)
    return out


def bench_cpu(sim_s: float, seed: int) -> float:
    """CPU seconds the driver spends per second of operation: receive path, safety service
    and a 50 Hz ``read()`` loop, six digits streaming feedback at 50 Hz (on the emulator)."""
    import handctl
    from handctl.sim import SimWorld
    from handctl.types import DigitMotion

    world = SimWorld(seed=seed)
    hand: Any = handctl.open_hand("sim://robolimb?watchdog_s=1", world=world, do_not_open=True)
    spent = [0.0]
    service = hand._service

    def timed_service() -> None:
        t0 = time.thread_time()
        service()
        spent[0] += time.thread_time() - t0

    hand._service = timed_service
    with hand:
        hand.enable()
        steps = int(sim_s / 0.02)
        for k in range(steps):
            if k % 100 == 0:
                for d in hand.info.digits:
                    hand.move_digit(d, DigitMotion.CLOSE if (k // 100) % 2 == 0 else DigitMotion.OPEN, duration_s=1.0)
            world.advance(0.02)
            t0 = time.thread_time()
            hand.heartbeat()
            hand.read()
            spent[0] += time.thread_time() - t0
    return spent[0] / sim_s


def run_bench(seed: int, frames: int, roundtrips: int, sim_s: float) -> dict[str, Any]:
    codec_fps = bench_codec(frames, seed)
    rt = np.array(bench_roundtrip(roundtrips))
    emulated = np.array(bench_emulated_roundtrip(min(roundtrips, 100), seed))
    cpu = bench_cpu(sim_s, seed)
    nominal = BITRATE / FRAME_BITS
    worst = BITRATE / (FRAME_BITS + WORST_STUFF_BITS)
    return {
        "seed": seed, "frames": frames, "roundtrips": roundtrips,
        "codec_frames_per_s": codec_fps,
        "bus_limit_frames_per_s": worst,
        "bus_limit_frames_per_s_unstuffed": nominal,
        "codec_vs_bus_limit": codec_fps / worst,
        "hand_feedback_frames_per_s": 6 * 50,
        "roundtrip_ms_p50": float(np.percentile(rt, 50)),
        "roundtrip_ms_p95": float(np.percentile(rt, 95)),
        "emulated_roundtrip_ms_p50": float(np.percentile(emulated, 50)),
        "emulated_roundtrip_ms_max": float(emulated.max()),
        "driver_cpu_fraction": cpu,
    }


def _text(r: dict[str, Any]) -> str:
    return "\n".join([
        f"codec: {r['codec_frames_per_s']:,.0f} frames/s encoded+decoded; the 1 Mbit/s bus carries at most "
        f"{r['bus_limit_frames_per_s']:,.0f}..{r['bus_limit_frames_per_s_unstuffed']:,.0f} frames/s "
        f"({r['codec_vs_bus_limit']:.1f}x headroom); the hand sends {r['hand_feedback_frames_per_s']} frames/s",
        f"command -> feedback round trip on the virtual bus: p50 {r['roundtrip_ms_p50']:.3f} ms, "
        f"p95 {r['roundtrip_ms_p95']:.3f} ms (software path only)",
        f"with the emulated hand's 20 ms feedback grid (simulated time): p50 {r['emulated_roundtrip_ms_p50']:.1f} ms, "
        f"max {r['emulated_roundtrip_ms_max']:.1f} ms",
        f"driver CPU for 6 digits at 50 Hz: {100 * r['driver_cpu_fraction']:.2f} % of one core",
    ])


def _main(args: argparse.Namespace) -> int:
    emit(args, run_bench(args.seed, args.frames, args.roundtrips, args.sim_s), _text)
    return 0


