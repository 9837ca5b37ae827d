"""``handctl bench serial``: the serial bridge stack's speed and its behaviour under faults.

Speed (wall clock, varies by machine): frames per second the pure-Python decoder and the
whole FSR band driver sustain, against the 1 kHz stream of 12 sensors they must keep up
with. Faults (simulated clock, same for a seed): a stream with damaged, dropped and
duplicated bytes, delivered frames counted against the emulator's log; and the SEM Glove
watchdog's trip and ramp times.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

from .common import add_common, emit, positive_int

__all__ = ["register", "run_bench"]


def register(benches: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = benches.add_parser("serial", help="serial bridge framing and drivers: frames/s, fault recovery, glove watchdog")
    add_common(p)
    p.add_argument("--frames", type=positive_int, default=5000, help="FSR frames per measurement")
    p.add_argument("--corrupt-p", type=float, default=0.1, help="per-frame probability of a damaged byte")
    p.set_defaults(func=_main)


def _decoder_rate(frames: int) -> dict[str, float]:
    import numpy as np

    from ..drivers.bridge.framing import FrameDecoder, encode_frame
    from ..drivers.fsrband.codec import FSRBandProtocol

    proto = FSRBandProtocol()
    counts = np.arange(12) * 300
    stream = b"".join(encode_frame(proto.SAMPLES, k & 0xFFFF, proto.encode_samples(k, np.array([100, 100]), counts))
                      for k in range(frames))
    dec = FrameDecoder()
    start = time.perf_counter()
    for i in range(0, len(stream), 512):  # USB CDC-ACM hands over at most 512-byte chunks
        dec.feed(stream[i:i + 512])
    wall = time.perf_counter() - start
    return {"frames_per_s": frames / wall, "bytes_per_s": len(stream) / wall}


def _driver_run(seed: int, frames: int, corrupt_p: float) -> dict[str, Any]:
    from ..drivers.fsrband.codec import FSRBandProtocol
    from ..drivers.fsrband.driver import FSRBandSerial
    from ..sim import SimWorld
    from ..sim.bridge.serial_port import WireFaults
    from ..sim.fsrband.emulator import make_fsrband_port

    world = SimWorld(seed=seed)
    faults = WireFaults(corrupt_p=corrupt_p, drop_p=corrupt_p / 2, duplicate_p=corrupt_p / 4)
    port = make_fsrband_port(world, faults=faults, seed=seed)
    with FSRBandSerial(port=port, clock=world.clock, sample_rate_hz=1000) as bands:
        t0 = world.now()
        start = time.perf_counter()
        got, n = [], 0  # FSR frames are blocks: read until `frames` samples arrived
        while n < frames:
            got.append(bands.read(timeout=1.0))
            n += got[-1].n_samples
        wall = time.perf_counter() - start
        times = [float(t) for f in got for t in f.sample_times()]
        stats = bands.link_stats()
    sim_s = world.now() - t0
    samples = FSRBandProtocol.SAMPLES
    sent = [s for s in port.log if s.type == samples and s.t <= times[-1] + 1e-9]
    deliverable = [s for s in sent if s.deliverable]
    wanted = {round(s.t, 6) for s in deliverable}
    accepted_wrong = sum(1 for t in times if round(t, 6) not in wanted)
    return {
        "frames_per_s": len(times) / wall, "realtime_factor_at_1khz": sim_s / wall,
        "faults": {"corrupt_p": faults.corrupt_p, "drop_p": faults.drop_p, "duplicate_p": faults.duplicate_p},
        "sent": len(sent), "damaged": sum(1 for s in sent if s.damaged), "deliverable": len(deliverable),
        "delivered": len(times), "delivered_not_deliverable": accepted_wrong, "reads": len(got),
        "crc_errors": stats["crc_errors"], "malformed": stats["malformed"], "duplicates": stats["duplicates"],
        "sequence_gaps": stats["sequence_gaps"],
    }


def _glove_watchdog(seed: int) -> dict[str, Any]:
    from ..drivers.semglove.driver import SEMGloveSerial
    from ..sim import SimWorld
    from ..sim.semglove.emulator import SEMGloveFirmware, make_semglove_port

    world = SimWorld(seed=seed)
    port = make_semglove_port(world, seed=seed)
    firmware = port.firmware
    assert isinstance(firmware, SEMGloveFirmware)
    with SEMGloveSerial(port=port, clock=world.clock, watchdog_s=0.5, ramp_down_s=0.5) as glove:
        glove.enable()
        glove.set_assist_level(0.8)
        t_cmd = world.now()
        zero_at = None
        while world.now() < t_cmd + 2.0:
            world.advance(0.001)
            s = glove.read()
            if zero_at is None and firmware.trips and s.assist_level == 0.0:
                zero_at = s.timestamp
    trip = firmware.trips[0] - t_cmd if firmware.trips else None
    return {"watchdog_s": 0.5, "ramp_down_s": 0.5, "level": 0.8, "trip_after_s": trip,
            "zero_after_trip_s": None if zero_at is None or trip is None else zero_at - t_cmd - trip,
            "expected_zero_after_trip_s": 0.8 * 0.5}


def run_bench(seed: int, frames: int, corrupt_p: float) -> dict[str, Any]:
    return {"seed": seed, "frames": frames, "decoder": _decoder_rate(frames),
            "fsrband_driver": _driver_run(seed, frames, corrupt_p), "semglove_watchdog": _glove_watchdog(seed)}


def _text(r: dict[str, Any]) -> str:
    d, f, g = r["decoder"], r["fsrband_driver"], r["semglove_watchdog"]
    return "\n".join([
        f"decoder: {d['frames_per_s']:,.0f} FSR frames/s ({d['bytes_per_s'] / 1e6:.2f} MB/s); the bands stream 1,000/s",
        f"fsrband driver on the emulator: {f['frames_per_s']:,.0f} frames/s = {f['realtime_factor_at_1khz']:.1f}x a 1 kHz stream",
        f"faults {f['faults']}: {f['sent']} sent, {f['damaged']} damaged, {f['deliverable']} deliverable, "
        f"{f['delivered']} delivered, {f['delivered_not_deliverable']} delivered that should not have been",
        f"  crc errors {f['crc_errors']}, malformed {f['malformed']}, duplicates {f['duplicates']}, gaps {f['sequence_gaps']}",
        f"glove watchdog {g['watchdog_s']} s: tripped {g['trip_after_s']:.3f} s after the last command, level "
        f"{g['level']} reached zero {g['zero_after_trip_s']:.3f} s later (expected {g['expected_zero_after_trip_s']:.3f} s)",
    ])


def _main(args: argparse.Namespace) -> int:
    emit(args, run_bench(args.seed, args.frames, args.corrupt_p), _text)
    return 0
