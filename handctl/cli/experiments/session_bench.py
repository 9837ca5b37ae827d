"""Host-side CPU cost of a whole session, with the emulators taken out of the measurement.

``handctl bench session`` reports :func:`run_bench`. A session runs twice on the same
seed:

1. **live**: the real drivers on the wire-level emulators (``sim://fsrband``-style ports),
   with every byte the emulated bridges put on the wire recorded with its arrival time;
2. **replay**: the same drivers, fed those bytes from memory by :class:`ReplaySerial` (a
   pyserial-compatible port, the drivers' ``port=`` seam) on a fresh
   :class:`~handctl.clock.SimClock`. No emulator runs, so the CPU time spent is what a
   real rig's host pays: drivers, features, classifier, controller. The VL6180X array
   runs on the real i2c-dev transport (:class:`~handctl.drivers.i2c.bus.SMBus2Bus`, its
   ioctl blocks built by smbus2), with only the kernel's ``I2C_RDWR`` answered from the
   recorded transactions (:class:`TapeI2CKernel`): that stand-in (and the wire time it lets
   pass on the clock, which a rig spends asleep in the ioctl) is measured again on its own
   and taken off, like the simulated hand the controller drives.

CPU is ``time.process_time()`` (this process, all threads) over a simulated span of
session time; a fraction is CPU seconds per session second (1.0 = one core busy). The live
run's fraction is the baseline measured in the same run (it includes the emulators), and
the ratio says how much of it was emulation. The replayed frames must equal the live ones
bit for bit (``replay_identical``), or the replay measured something else.

Per-component figures come from replays with each device wrapped in :class:`_Metered`,
which charges the CPU time of its method calls (exclusive of metered calls nested inside) to
a meter, each component's least over ``repeats`` metered replays (CPU time on a shared
machine only ever grows with disturbance); metering costs a few us per call, so
``*_session_cpu_fraction`` is taken from unmetered replays (the least of ``repeats``) and
``*_session_cpu_fraction_metered`` (the least metered total) shows what the metering added.
The live baseline is metered.

The band driver is also replayed with its framing one frame at a time (runs off, the path
before a read's sample frames were framed together), alternated with the default, so
``fmg_band_driver_runs_speedup`` compares the two in the same run on the same tape.
"""

from __future__ import annotations

import ctypes
import gc
import importlib.util
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from serial.serialutil import PortNotOpenError, SerialBase, SerialException

from ...clock import Clock, SimClock
from ...errors import ConfigError

__all__ = ["Tape", "ReplaySerial", "record_port", "fmg_session", "run_bench"]


# -- the wire tape ------------------------------------------------------------------------------
@dataclass
class Tape:
    """Device-to-host traffic of one port, as the host saw it.

    :ivar chunks: ``(t_s, host_writes_before, bytes)`` per frame the firmware put on the
        open wire, in order; ``host_writes_before`` makes an answer wait for its command.
    :ivar clears: for each ``open``/``reset_input_buffer`` of the host, how many chunks had
        been sent by then (they were discarded unread).
    """

    chunks: list[tuple[float, int, bytes]] = field(default_factory=list)
    clears: list[int] = field(default_factory=list)

    @property
    def bytes(self) -> int:
        """Bytes on the tape."""
        return sum(len(b) for _, _, b in self.chunks)


def record_port(port: Any) -> Tape:
    """Start recording the traffic of an emulated (fault-free) port; the tape fills as the
    session runs. Bytes sent while the port is closed are lost, as on a real wire."""
    tape = Tape()
    transmit, write, open_, reset = port.transmit, port.write, port.open, port.reset_input_buffer
    writes = [0]

    def recording(wire: bytes, frame_type: int, seq: int, payload: bytes) -> None:
        if port.is_open:
            tape.chunks.append((port.clock.now(), writes[0], bytes(wire)))
        transmit(wire, frame_type, seq, payload)

    def counting(data: bytes) -> int:
        writes[0] += 1
        return int(write(data))

    def opening() -> None:
        open_()
        tape.clears.append(len(tape.chunks))

    def clearing() -> None:
        reset()
        tape.clears.append(len(tape.chunks))

    port.transmit, port.write, port.open, port.reset_input_buffer = recording, counting, opening, clearing
    return tape


class ReplaySerial(SerialBase):  # type: ignore[misc]
    """A pyserial port that plays a :class:`Tape` back at its recorded times.

    A chunk becomes readable once ``clock`` reaches its time and the host has written as
    many times as it had when the chunk was sent; ``read`` waits for it (on a
    :class:`SimClock`, by advancing it to the next arrival, never past the timeout) exactly
    as :class:`~handctl.sim.bridge.serial_port.EmulatedSerial` does, so a deterministic
    driver makes the same calls and gets the same bytes. What the host writes is kept in
    :attr:`host_written` and otherwise ignored (the answers are on the tape).

    :param tape: from :func:`record_port`. :param clock: the session's clock.
    """

    is_open: bool

    def __init__(self, tape: Tape, clock: Clock, *, name: str = "replay", **kwargs: Any) -> None:
        self._times = [t for t, _, _ in tape.chunks]
        self._writes_before = [w for _, w, _ in tape.chunks]
        self._chunks = [b for _, _, b in tape.chunks]
        self._clears = list(tape.clears)
        self._n_clears = 0
        self._writes = 0
        self._next = 0
        self.clock = clock
        self._rx = bytearray()
        self.host_written = bytearray()
        super().__init__(None, **kwargs)
        self._port = name

    def _arrive(self) -> None:
        now, i, times, writes = self.clock.now(), self._next, self._times, self._writes_before
        n = len(times)
        while i < n and times[i] <= now and writes[i] <= self._writes:
            self._rx += self._chunks[i]
            i += 1
        self._next = i

    def _clear(self) -> None:
        upto = self._clears[self._n_clears] if self._n_clears < len(self._clears) else self._next
        self._n_clears += 1
        self._next = max(self._next, upto)
        self._rx.clear()

    def open(self) -> None:
        if self.is_open:
            raise SerialException("Port is already open.")
        self._clear()
        self.is_open = True

    def close(self) -> None:
        self.is_open = False

    def _reconfigure_port(self, *args: Any, **kwargs: Any) -> None:
        """Settings have no effect on a replayed wire."""

    @property
    def in_waiting(self) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        self._arrive()
        return len(self._rx)

    def read(self, size: int = 1) -> bytes:
        if not self.is_open:
            raise PortNotOpenError()
        timeout = self._timeout
        clock = self.clock
        deadline = math.inf if timeout is None else clock.now() + timeout
        while True:
            self._arrive()
            if len(self._rx) >= size or (self._rx and timeout == 0):
                break
            now = clock.now()
            if now >= deadline:
                break
            due = self._times[self._next] if self._next < len(self._times) else None
            if due is not None and due <= now:
                due = None  # waits for a command the host has not written: nothing else arrives
            wake = deadline if due is None else min(max(due, now), deadline)
            if math.isinf(wake):
                raise SerialException("read() without a timeout at the end of the recorded wire traffic")
            if isinstance(clock, SimClock):
                clock.advance_to(wake)
            else:
                clock.sleep(wake - now)
        out = bytes(self._rx[:size])
        del self._rx[:size]
        return out

    def write(self, data: bytes) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        self.host_written += data
        self._writes += 1
        return len(data)

    def reset_input_buffer(self) -> None:
        self._clear()

    def reset_output_buffer(self) -> None:
        """Nothing is buffered towards a replayed device."""

    @property
    def out_waiting(self) -> int:
        return 0


# -- metering -------------------------------------------------------------------------------------
class _Meter:
    """CPU seconds charged to one component, exclusive of metered calls nested inside."""

    def __init__(self, on: bool = True) -> None:
        self.cpu_s = 0.0
        self.calls = 0
        self.on = on  # off: calls pass straight through (to measure the session without metering)


_open_calls: list[list[float]] = []  # per metered call in progress: [CPU time inside nested metered calls]


def _charged(fn: Callable[..., Any], meter: _Meter, args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
    if not meter.on:
        return fn(*args, **kwargs)
    inner = [0.0]
    _open_calls.append(inner)
    t0 = time.process_time()
    try:
        return fn(*args, **kwargs)
    finally:
        elapsed = time.process_time() - t0
        _open_calls.pop()
        meter.cpu_s += elapsed - inner[0]
        meter.calls += 1
        if _open_calls:
            _open_calls[-1][0] += elapsed


class _Metered:
    """Forwards everything to ``target``; the CPU time of its method calls goes to ``meter``.

    With ``keep`` the frames returned by ``read`` and ``poll`` are kept in :attr:`frames`.
    """

    def __init__(self, target: Any, meter: _Meter, *, keep: bool = False) -> None:
        self._target, self._meter = target, meter
        self.frames: list[Any] | None = [] if keep else None

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._target, name)
        if not callable(value):
            return value
        meter, frames = self._meter, (self.frames if name in ("read", "poll") else None)

        def metered(*args: Any, **kwargs: Any) -> Any:
            out = _charged(value, meter, args, kwargs)
            if frames is not None and out is not None:  # (poll: None when nothing was there)
                frames.append(out)
            return out

        # a bound method does not change: keep the wrapper, so the session loop does not
        # pay for a new one (charged to "loop") on every call
        self.__dict__[name] = metered
        return metered


def _metered_function(fn: Callable[..., Any], meter: _Meter) -> Callable[..., Any]:
    def metered(*args: Any, **kwargs: Any) -> Any:
        return _charged(fn, meter, args, kwargs)
    return metered


def _quiet_heap() -> None:
    """Before a timed span: collect, then exempt every object alive now from the garbage
    collector's scans, so the tapes and the earlier runs' frames held by the benchmark do
    not make the session's collections slower than a rig's would be (``gc.unfreeze()``
    after the span)."""
    gc.collect()
    gc.freeze()


# -- (a) the FMG session --------------------------------------------------------------------------
_FMG_REST_S = 2.0  # rest recording that fits the classifier's thresholds before the timed span
_FMG_BLOCK = 50  # samples per band read (the features' gcd(window, step) block)


def fmg_session(seed: int, seconds: float, *, tapes: dict[str, Tape] | None = None, metered: bool = True,
                runs: bool = True) -> dict[str, Any]:
    """One FMG session: both FSR bands (``fsrband+serial``, 12 sensors at 1 kHz) and the SEM
    Glove (``semglove+serial``, state at 100 Hz, an assist command per classified window),
    through :class:`~handctl.fmg.session.FMGSession` (streaming features, threshold
    classifier, grasp assistance) for ``seconds`` of session time after a 2 s rest
    recording that fits the thresholds.

    Without ``tapes`` the drivers run on the emulators and the wire traffic is recorded
    (returned as ``"tapes"``); with them the drivers are fed from memory. ``runs=False``
    makes the band driver's framing decode frame by frame (the path before sample frames
    were framed as runs), for the comparison in :func:`fmg_figures`.

    :returns: CPU seconds per component over the timed span, the span, and what the
        drivers delivered (``"frames"``: band frames, ``"states"``: glove states, ``"labels"``).
    """
    from ...drivers.fsrband.driver import FSRBandSerial
    from ...drivers.semglove.driver import SEMGloveSerial
    from ...fmg.features import extract
    from ...fmg.session import FMGSession

    if tapes is None:
        from ...sim import SimWorld
        from ...sim.fsrband.emulator import make_fsrband_port
        from ...sim.semglove.emulator import make_semglove_port

        world = SimWorld(seed=seed)
        clock: Any = world.clock
        band_port: Any = make_fsrband_port(world, seed=seed)
        glove_port: Any = make_semglove_port(world, seed=seed)
        recorded = {"fsrband": record_port(band_port), "semglove": record_port(glove_port)}
    else:
        clock = SimClock()
        band_port = ReplaySerial(tapes["fsrband"], clock, name="replay-fsrband")
        glove_port = ReplaySerial(tapes["semglove"], clock, name="replay-semglove")
        recorded = tapes
    meters = {name: _Meter(metered) for name in ("fsrband_driver", "semglove_driver", "classifier")}
    # read() waits for a 50-sample block (the features' block, 50 ms) rather than returning
    # each 1 ms sample as it lands: one read, one FSRFrame and one feature push per block
    bands = FSRBandSerial(port=band_port, clock=clock, sample_rate_hz=1000, block_samples=_FMG_BLOCK)
    if not runs:
        bands.link.decoder.run_types = frozenset()
    glove = SEMGloveSerial(port=glove_port, clock=clock)
    with bands, glove:
        fsr = _Metered(bands, meters["fsrband_driver"], keep=True)
        hand = _Metered(glove, meters["semglove_driver"], keep=True)
        session = FMGSession(fsr, hand)  # type: ignore[arg-type]
        rows: list[Any] = []
        while sum(len(r) for r in rows) < int(_FMG_REST_S * 1000):
            rows.append(bands.read(timeout=1.0).voltage_v)
        rest = np.vstack(rows)
        session.classifier.fit(extract(rest, session.spec).slope[1:])
        glove.enable()
        session.classifier.predict = _metered_function(session.classifier.predict, meters["classifier"])  # type: ignore[method-assign]
        _quiet_heap()
        t0, cpu0 = clock.now(), time.process_time()
        try:
            out = session.run(seconds)
        finally:
            cpu = time.process_time() - cpu0
            gc.unfreeze()
        span = clock.now() - t0
    components = {k: m.cpu_s for k, m in meters.items()}
    components["features_assistance_loop"] = max(0.0, cpu - sum(components.values()))
    return {"cpu_s": cpu, "span_s": span, "components_cpu_s": components, "tapes": recorded,
            "frames": fsr.frames, "states": hand.frames, "labels": list(out.label),
            "written": {"fsrband": bytes(band_port.host_written), "semglove": bytes(glove_port.host_written)}}


def _frames_equal(a: list[Any], b: list[Any]) -> bool:
    """Same frames bit for bit: every field, arrays compared with NaN equal to NaN."""
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):
        if type(x) is not type(y):
            return False
        for key, u in vars(x).items():
            v = getattr(y, key)
            if isinstance(u, np.ndarray) or isinstance(v, np.ndarray):
                if not np.array_equal(np.asarray(u), np.asarray(v), equal_nan=np.asarray(u).dtype.kind == "f"):
                    return False
            elif u != v and not (isinstance(u, float) and math.isnan(u) and isinstance(v, float) and math.isnan(v)):
                return False
    return True


def _fractions(run: dict[str, Any]) -> dict[str, float]:
    span = run["span_s"]
    return {k: v / span for k, v in sorted(run["components_cpu_s"].items())}


def _three_runs(session: Callable[..., dict[str, Any]], seed: int, seconds: float,
               repeats: int) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    """``session`` live on the emulators (recording the tapes), then replayed from them
    ``repeats`` times metered per component and ``repeats`` times unmetered, alternated:
    ``(live, replay, bare)``. CPU time on a shared machine only grows with disturbance, so
    ``bare`` is the least disturbed unmetered run, and ``replay`` the first metered run
    with each component's (and the total's) least CPU over the metered runs."""
    live = session(seed, seconds)
    replays, bares = [], []
    for _ in range(repeats):
        replays.append(session(seed, seconds, tapes=live["tapes"]))
        bares.append(session(seed, seconds, tapes=live["tapes"], metered=False))
    replay = dict(replays[0])
    replay["components_cpu_s"] = {k: min(r["components_cpu_s"][k] for r in replays)
                                  for k in replays[0]["components_cpu_s"]}
    replay["cpu_s"] = min(r["cpu_s"] for r in replays)
    bare = min(bares, key=lambda r: r["cpu_s"])
    return live, replay, bare


def fmg_figures(seed: int, seconds: float, repeats: int = 3) -> dict[str, Any]:
    """The FMG session live (baseline) and replayed, with the comparison of their frames."""
    live, replay, bare = _three_runs(fmg_session, seed, seconds, repeats)
    identical = (_frames_equal(live["frames"], replay["frames"]) and _frames_equal(live["states"], replay["states"])
                 and live["labels"] == replay["labels"] and live["written"] == replay["written"])
    # the band driver with its framing one frame at a time, in the same run: the least of
    # ``repeats`` metered replays each way, alternated
    pairs = [(fmg_session(seed, seconds, tapes=live["tapes"], runs=False),
              fmg_session(seed, seconds, tapes=live["tapes"])) for _ in range(repeats)]
    by_frame = min(p[0]["components_cpu_s"]["fsrband_driver"] / p[0]["span_s"] for p in pairs)
    by_run = min(p[1]["components_cpu_s"]["fsrband_driver"] / p[1]["span_s"] for p in pairs)
    fraction = bare["cpu_s"] / bare["span_s"]
    baseline = live["cpu_s"] / live["span_s"]
    return {
        "fmg_session_cpu_fraction": fraction,
        "fmg_session_cpu_fraction_metered": replay["cpu_s"] / replay["span_s"],
        "fmg_session_components": _fractions(replay),
        "fmg_baseline_live_emulated_cpu_fraction": baseline,
        "fmg_live_over_replay": baseline / fraction if fraction > 0 else math.inf,
        "fmg_replay_identical": identical,
        "fmg_band_driver_cpu_fraction": by_run,
        "fmg_band_driver_frame_by_frame_cpu_fraction": by_frame,
        "fmg_band_driver_runs_speedup": by_frame / by_run if by_run > 0 else math.inf,
        "fmg_band_driver_runs_identical": all(_frames_equal(a["frames"], b["frames"]) for a, b in pairs),
        "fmg_session_s": replay["span_s"],
        "fmg_band_frames": len(replay["frames"]),
        "fmg_band_samples": sum(f.n_samples for f in replay["frames"]),
        "fmg_glove_states": len(replay["states"]),
        "fmg_windows": len(replay["labels"]),
    }


# -- (b) the proximity session ---------------------------------------------------------------------
class ReplayI2CBus:
    """An :class:`~handctl.drivers.i2c.bus.I2CBus` answering from a recorded transaction log.

    Each call must be the next recorded transaction (same kind, address and bytes written),
    or the replay has diverged and :class:`ConfigError` says so. The answer (or the NACK) is
    the recorded one, and the transaction's wire time passes on ``clock`` as it did on the
    simulated bus (``clocks / bus_hz``).

    :param log: ``SimI2CBus.log`` of the live run. :param clock: the session's clock.
    :param bus_hz: SCL frequency of the recorded bus, Hz.
    """

    def __init__(self, log: list[Any], clock: Clock, bus_hz: float) -> None:
        self._log, self._i, self.clock, self.bus_hz = log, 0, clock, float(bus_hz)

    def _next(self, kind: str, address: int, data: bytes) -> Any:
        if self._i >= len(self._log):
            raise ConfigError("the I2C replay ran past the recorded transactions: record a longer session")
        tr = self._log[self._i]
        self._i += 1
        if tr.kind != kind or tr.address != address or tr.written != bytes(data):
            raise ConfigError(f"the I2C replay diverged at transaction {self._i - 1}: the driver did {kind} "
                              f"0x{address:02x} {bytes(data).hex()}, the recording has {tr.kind} "
                              f"0x{tr.address:02x} {tr.written.hex()}")
        self.clock.sleep(tr.clocks / self.bus_hz)
        if not tr.acked:
            import errno
            import os

            raise OSError(errno.EREMOTEIO, os.strerror(errno.EREMOTEIO))
        return tr

    def write(self, address: int, data: bytes) -> None:
        self._next("write", address, data)

    def write_read(self, address: int, data: bytes, n: int) -> bytes:
        return bytes(self._next("write_read", address, data).read)


class TapeI2CKernel:
    """The kernel's ``ioctl(fd, I2C_RDWR, block)`` answered from a :class:`ReplayI2CBus`, for
    :class:`~handctl.drivers.i2c.bus.SMBus2Bus` (its ``ioctl=`` seam): the replayed driver
    runs on the real i2c-dev transport code, and only the kernel and the wire are stood in.

    The block is read as the kernel reads it (``struct i2c_rdwr_ioctl_data`` of
    ``linux/i2c-dev.h``: one write message, or a write and a read joined by a repeated
    START), checked against the recording and answered into the read buffer. What a block
    says is remembered by its identity (SMBus2Bus reuses the blocks of repeated
    transactions; the blocks are kept alive so an identity is never reused).
    """

    def __init__(self, replay: ReplayI2CBus) -> None:
        self.replay = replay
        self._seen: dict[int, tuple[Any, tuple[bool, int, bytes], int, Any]] = {}
        #: every block in the order it came (for :meth:`cpu_s`)
        self.blocks: list[Any] = []
        # the recording as flat lists: this stand-in should cost little next to the driver
        log = replay._log
        self._expect = [(t.kind == "write", t.address, t.written) for t in log]
        self._wire_s = [t.clocks / replay.bus_hz for t in log]
        self._acked = [t.acked for t in log]
        self._answers = [t.read for t in log]
        clock = replay.clock
        # SimClock.sleep(dt) is advance_to(now + dt): the same float, two calls fewer
        self._advance_to = clock.advance_to if isinstance(clock, SimClock) else None

    def cpu_s(self, lo: int, hi: int) -> float:
        """CPU seconds this stand-in spent on calls ``lo..hi - 1``, measured by doing that
        work again on a fresh replay of the same recording (a tight loop runs warmer than
        the session did, so this slightly understates what is subtracted with it)."""
        again = TapeI2CKernel(ReplayI2CBus(self.replay._log, SimClock(), self.replay.bus_hz))
        blocks = self.blocks
        for block in blocks[:lo]:
            again(-1, 0, block)
        cpu0 = time.process_time()
        for block in blocks[lo:hi]:
            again(-1, 0, block)
        return time.process_time() - cpu0

    def __call__(self, fd: int, request: int, block: Any) -> int:
        self.blocks.append(block)
        seen = self._seen.get(id(block))
        if seen is None:
            msgs = block.msgs
            write = msgs[0]
            written = ctypes.string_at(write.buf, write.len)
            n, dst = -1, None
            if block.nmsgs == 2:
                n = msgs[1].len
                address = ctypes.cast(msgs[1].buf, ctypes.c_void_p).value
                if n and address:  # the read buffer, written through a view (cheaper than memmove)
                    dst = (ctypes.c_char * n).from_address(address)
            seen = (block, (n < 0, int(write.addr), written), n, dst)
            if len(self._seen) > 4096:
                self._seen.clear()
            self._seen[id(block)] = seen
        _, asked, n, dst = seen
        replay = self.replay
        i = replay._i
        if i >= len(self._expect) or self._expect[i] != asked:  # diverged: the bus says how
            is_write, address, written = asked
            if is_write:
                replay.write(address, written)
            else:
                replay.write_read(address, written, n)
            raise AssertionError("unreachable: the replay bus accepted a transaction the tape does not have")
        replay._i = i + 1
        clock = replay.clock
        if self._advance_to is not None:
            self._advance_to(clock.now() + self._wire_s[i])
        else:
            clock.sleep(self._wire_s[i])
        if not self._acked[i]:
            import errno
            import os

            raise OSError(errno.EREMOTEIO, os.strerror(errno.EREMOTEIO))
        if dst is not None:
            answer = self._answers[i][:n]
            dst[:len(answer)] = answer
        return 0


class _Latest:
    """What the controller reads: the newest frame the session loop read from a device."""

    def __init__(self, device: Any, first: Any) -> None:
        self._device, self.frame = device, first

    @property
    def info(self) -> Any:
        return self._device.info

    def read(self, timeout: float | None = None) -> Any:
        return self.frame


class _PoseTape:
    """Pose frames as read in the live run, handed back in order (the T265 has no
    wire-level emulator here to record: see :func:`proximity_session`)."""

    def __init__(self, frames: list[Any], info: Any) -> None:
        self._frames, self._i, self.info = frames, 0, info

    def read(self, timeout: float | None = None) -> Any:
        f = self._frames[self._i]
        self._i += 1
        return f


_PROX_TICK_S = 0.005  # the session loop: pose at 200 Hz; EMG and range frames read as they come


def _pose_frames(seed: int, seconds: float) -> list[Any]:
    """``sim://pose`` frames at 200 Hz on a world of their own (one spare at each end)."""
    from ... import open_pose
    from ...sim import SimWorld
    from ...sim.world import wait_until

    world = SimWorld(seed=seed)
    pose = open_pose("sim://pose", world=world)
    frames = []
    try:
        for k in range(int(round(seconds / _PROX_TICK_S)) + 2):
            wait_until(world.clock, k * _PROX_TICK_S)
            frames.append(pose.read())
    finally:
        pose.close()
    return frames


def proximity_session(seed: int, seconds: float, *, tapes: dict[str, Any] | None = None,
                      metered: bool = True) -> dict[str, Any]:
    """One proximity session: 16 VL6180X behind two TCA9548A on a 400 kHz bus
    (``vl6180x+i2c``, 20 ms inter-measurement period: every frame read), EMG at 1 kHz
    (``emg+serial``, 16-sample packets, drained at 200 Hz through the close/open trigger,
    calibrated on 0.5 s of rest; the user contracts from half-way through),
    pose at 200 Hz, and the 40 Hz :class:`~handctl.p2gi.controller.P2GIController` with the
    packaged decoders, driving ``sim://hand/allegro``.

    The hand is an in-process fake: its calls are metered and left out of the session figure
    (``excluded_cpu_s``). Pose frames are generated beforehand by ``sim://pose`` on a world of
    their own and handed out from memory in both runs (there is no T265 wire-level emulator to
    record, so the T265 driver's own cost is not in the figure).
    """
    from ... import open_hand
    from ...drivers.emg.driver import EMGSerial
    from ...drivers.vl6180x import VL6180XArray, VL6180XLayout
    from ...p2gi import EMGCloseOpen, P2GIController, load_baseline
    from ...sim import SimWorld
    from ...sim.world import wait_until

    world = SimWorld(seed=seed)
    clock = world.clock
    muxes = (0x70, 0x71)
    if tapes is None:
        from ...sim.emgbridge.emulator import make_emg_port
        from ...sim.i2c.bus import SimI2CBus
        from ...sim.i2c.tca9548a import SimTCA9548A
        from ...sim.vl6180x.model import SimVL6180X

        bus: Any = SimI2CBus(400_000.0, clock=clock)
        rng = np.random.default_rng(seed)
        distances = rng.uniform(30.0, 150.0, 16)
        chips = [bus.attach_device(SimTCA9548A(a)) for a in muxes]
        for i in range(16):
            chips[i // 8].attach(i % 8, SimVL6180X(clock, seed=seed * 1000 + i, distance_mm=float(distances[i])))
        emg_port: Any = make_emg_port(world, channels=1, sample_rate_hz=1000.0, seed=seed)
        recorded: dict[str, Any] = {"emg": record_port(emg_port), "i2c": bus.log,
                                    "pose": _pose_frames(seed, seconds)}
    names = ("vl6180x_driver", "emg_driver", "pose", "trigger", "controller", "excluded_hand_fake")
    meters = {name: _Meter(metered or name == "excluded_hand_fake") for name in names}
    transport, kernel = "sim", None
    if tapes is not None:
        # the real i2c-dev transport (smbus2's ioctl blocks) with the kernel answering from the tape
        from ...drivers.i2c.bus import SMBus2Bus

        replay_bus = ReplayI2CBus(tapes["i2c"], clock, 400_000.0)
        if importlib.util.find_spec("smbus2") is not None:
            kernel = TapeI2CKernel(replay_bus)
            bus, transport = SMBus2Bus(1, ioctl=kernel), "smbus2"
        else:  # without the i2c extra: the tape as the bus (cheaper than the real transport)
            bus, transport = replay_bus, "tape"
        emg_port = ReplaySerial(tapes["emg"], clock, name="replay-emg")
        recorded = tapes
    array = VL6180XArray(bus=bus, clock=clock, layout=VL6180XLayout.behind_muxes(16, muxes), period_ms=20)
    emg = EMGSerial(port=emg_port, clock=clock, sample_rate_hz=1000.0)
    hand = open_hand("sim://hand/allegro", world=world)
    decoders = load_baseline()
    try:
        array.open()
        emg.open()
        hand.enable()
        pose_dev = _PoseTape(recorded["pose"], None)
        prox_m = _Metered(array, meters["vl6180x_driver"], keep=True)
        emg_m = _Metered(emg, meters["emg_driver"], keep=True)
        pose_m = _Metered(pose_dev, meters["pose"], keep=True)
        trig = EMGCloseOpen(emg_m)  # type: ignore[arg-type]
        # thresholds from 0.5 s of rest, before the timed span; the emulated subject's
        # contraction raises its envelope by only ~25 %, hence factors this close to 1
        trig.calibrate(0.5, on_factor=1.15, off_factor=1.05)
        if tapes is None:  # the user contracts (close) from half-way through the session
            world.extensions["emg_band_subject"].set_powers(clock.now() + seconds / 2, 1.0, 1.0)
        trig_closing = _metered_function(trig.closing, meters["trigger"])
        prox_latest = _Latest(array, prox_m.read(timeout=1.0))
        pose_latest = _Latest(pose_m, pose_m.read())
        ctl = P2GIController(_Metered(hand, meters["excluded_hand_fake"]), prox_latest, pose_latest,  # type: ignore[arg-type]
                             trig, decoders=decoders, clock=clock, rate_hz=40.0, keep_records=False)
        step = _metered_function(ctl.step, meters["controller"])
        _quiet_heap()
        k0 = len(kernel.blocks) if kernel is not None else 0
        t0, cpu0 = clock.now(), time.process_time()
        decisions = []
        for k in range(1, int(round(seconds / _PROX_TICK_S)) + 1):
            target = t0 + k * _PROX_TICK_S
            if clock.now() < target:
                wait_until(clock, target)
            pose_latest.frame = pose_m.read()
            trig_closing()  # at most one EMG packet per call: 200 calls/s drain 62.5 packets/s
            frame = prox_m.poll()  # every range frame (the sensors' 20 ms period) as soon as it is due
            if frame is not None:
                prox_latest.frame = frame
            if k % 5 == 0:  # 40 Hz
                decisions.append(step())
        cpu = time.process_time() - cpu0
        span = clock.now() - t0
        k1 = len(kernel.blocks) if kernel is not None else 0
    finally:
        gc.unfreeze()
        for dev in (emg, array, hand):
            dev.close()
    # the kernel stand-in is not host code a rig runs (there the wire time passes in the
    # ioctl, asleep): what it cost in the span comes off the VL6180X driver and the session
    kernel_s = kernel.cpu_s(k0, k1) if kernel is not None else 0.0
    components = {k: m.cpu_s for k, m in meters.items()}
    excluded = components.pop("excluded_hand_fake")
    if metered:
        components["vl6180x_driver"] = max(0.0, components["vl6180x_driver"] - kernel_s)
    components["loop"] = max(0.0, cpu - excluded - kernel_s - sum(components.values()))
    return {"cpu_s": cpu - excluded - kernel_s, "excluded_cpu_s": excluded, "i2c_kernel_cpu_s": kernel_s,
            "i2c_transactions": k1 - k0, "i2c_transport": transport, "span_s": span, "components_cpu_s": components,
            "tapes": recorded, "frames": prox_m.frames, "emg": emg_m.frames, "written": bytes(emg_port.host_written),
            "decisions": [(d.t, d.posture, d.phase, d.size_m, d.closing) for d in decisions]}


def i2c_transport_figures(log: list[Any], repeats: int = 3) -> dict[str, Any]:
    """Host CPU per I2C transaction of :class:`~handctl.drivers.i2c.bus.SMBus2Bus` on the
    session's recorded transactions, against the straightforward smbus2 path it replaced
    (new ``i2c_msg`` objects and ``i2c_rdwr_ioctl_data.create`` on every call, as
    ``SMBus.i2c_rdwr`` does), both with the ioctl itself a no-op: what the transport's
    Python costs, without the system call. The least of ``repeats`` each, alternated."""
    if importlib.util.find_spec("smbus2") is None:
        return {}
    from smbus2 import smbus2 as impl

    from ...drivers.i2c.bus import SMBus2Bus

    def no_kernel(fd: int, request: int, block: Any) -> int:
        return 0

    ops = [(t.kind == "write", t.address, t.written, len(t.read)) for t in log if t.kind in ("write", "write_read")]

    def kept() -> None:
        bus = SMBus2Bus(1, ioctl=no_kernel)
        for is_write, address, data, n in ops:
            if is_write:
                bus.write(address, data)
            else:
                bus.write_read(address, data, n)

    def fresh() -> None:
        msg, request = impl.i2c_msg, impl.I2C_RDWR
        create: Any = impl.i2c_rdwr_ioctl_data.create  # (its stub types each argument as a sequence)
        for is_write, address, data, n in ops:
            if is_write:
                no_kernel(-1, request, create(msg.write(address, bytes(data))))
            else:
                w, r = msg.write(address, bytes(data)), msg.read(address, n)
                no_kernel(-1, request, create(w, r))
                bytes(r)

    def cpu(fn: Callable[[], None]) -> float:
        t0 = time.process_time()
        fn()
        return time.process_time() - t0

    pairs = [(cpu(fresh), cpu(kept)) for _ in range(repeats)]
    ref, new = min(p[0] for p in pairs), min(p[1] for p in pairs)
    n = max(1, len(ops))
    return {"i2c_transport_cpu_us_per_transaction": new / n * 1e6,
            "i2c_transport_smbus2_rdwr_cpu_us_per_transaction": ref / n * 1e6,
            "i2c_transport_speedup": ref / new if new > 0 else math.inf}


def proximity_figures(seed: int, seconds: float, repeats: int = 3) -> dict[str, Any]:
    """The proximity session live (baseline) and replayed, with the comparison of their frames."""
    live, replay, bare = _three_runs(proximity_session, seed, seconds, repeats)
    identical = (_frames_equal(live["frames"], replay["frames"]) and _frames_equal(live["emg"], replay["emg"])
                 and live["decisions"] == replay["decisions"] and live["written"] == replay["written"])
    fraction = bare["cpu_s"] / bare["span_s"]
    baseline = live["cpu_s"] / live["span_s"]
    return {
        "proximity_session_cpu_fraction": fraction,
        "proximity_session_cpu_fraction_metered": replay["cpu_s"] / replay["span_s"],
        "proximity_session_components": _fractions(replay),
        "proximity_baseline_live_emulated_cpu_fraction": baseline,
        "proximity_live_over_replay": baseline / fraction if fraction > 0 else math.inf,
        "proximity_replay_identical": identical,
        "proximity_excluded_hand_fake_cpu_fraction": replay["excluded_cpu_s"] / replay["span_s"],
        "proximity_excluded_i2c_kernel_standin_cpu_fraction": replay["i2c_kernel_cpu_s"] / replay["span_s"],
        "proximity_i2c_transport": replay["i2c_transport"],
        "proximity_i2c_transactions": replay["i2c_transactions"],
        "proximity_session_s": replay["span_s"],
        "proximity_range_frames": len(replay["frames"]),
        "proximity_emg_chunks": len(replay["emg"]),
        "proximity_decisions": len(replay["decisions"]),
        "proximity_decisions_closing": sum(1 for d in replay["decisions"] if d[4]),
        **i2c_transport_figures(live["tapes"]["i2c"], repeats),
    }


def run_bench(seed: int = 0, seconds: float = 10.0, *, repeats: int = 3, show_progress: bool = False) -> dict[str, Any]:
    """Everything ``handctl bench session`` prints (CPU figures vary by machine and load;
    the counts and ``*_replay_identical`` are the same for a seed).

    :param seconds: session time measured per session, s (> 0).
    :param repeats: unmetered replays per session; the one with the least CPU is reported (>= 1).
    :param show_progress: draw a progress bar over the two sessions on a terminal.
    :raises ConfigError: for ``seconds <= 0`` or ``repeats < 1``.
    """
    from ..common import progress

    if not seconds > 0:
        raise ConfigError(f"seconds must be positive, got {seconds!r}")
    if repeats < 1:
        raise ConfigError(f"repeats must be at least 1, got {repeats!r}")
    out: dict[str, Any] = {"seed": seed, "session_seconds": seconds, "repeats": repeats, "target_cpu_fraction": 0.05}
    for figures in progress((fmg_figures, proximity_figures), 2, "sessions (live, then replayed)", enabled=show_progress):
        out.update(figures(seed, seconds, repeats))
    return out
