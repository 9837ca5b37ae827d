"""Host-side CPU cost of a whole session, with the emulators taken out of the measurement.

``handctl bench session`` reports :func:`run_bench`. A session runs twice on the same
seed:

1. **live**: the real drivers on the wire-level emulators (``sim://fsrband``-style ports),
   with every byte the emulated bridges put on the wire recorded with its arrival time;
2. **replay**: the same drivers, fed those bytes from memory by :class:`ReplaySerial` (a
   pyserial-compatible port, the drivers' ``port=`` seam) on a fresh
   :class:`~handctl.clock.SimClock`. No emulator runs, so the CPU time spent is what a
   real rig's host pays: drivers, features, classifier, controller.

CPU is ``time.process_time()`` (this process, all threads) over a simulated span of
session time; a fraction is CPU seconds per session second (1.0 = one core busy). The live
run's fraction is the baseline measured in the same run (it includes the emulators), and
the ratio says how much of it was emulation. The replayed frames must equal the live ones
bit for bit (``replay_identical``), or the replay measured something else.

Per-component figures come from wrapping each device in :class:`_Metered`, which charges
the CPU time of its method calls to a meter (about 1 us of ``process_time`` per call, which
the figure includes).
"""

from __future__ import annotations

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
    def __init__(self) -> None:
        self.cpu_s = 0.0
        self.calls = 0


class _Metered:
    """Forwards everything to ``target``; the CPU time of its method calls goes to ``meter``.

    With ``keep`` the values returned by ``read`` are kept in :attr:`frames`.
    """

    def __init__(self, target: Any, meter: _Meter, *, keep: bool = False) -> None:
        self._target, self._meter = target, meter
        self.frames: list[Any] | None = [] if keep else None

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._target, name)
        if not callable(value):
            return value
        meter, frames = self._meter, (self.frames if name == "read" else None)

        def metered(*args: Any, **kwargs: Any) -> Any:
            t0 = time.process_time()
            try:
                out = value(*args, **kwargs)
            finally:
                meter.cpu_s += time.process_time() - t0
                meter.calls += 1
            if frames is not None:
                frames.append(out)
            return out

        return metered


def _metered_function(fn: Callable[..., Any], meter: _Meter) -> Callable[..., Any]:
    def metered(*args: Any, **kwargs: Any) -> Any:
        t0 = time.process_time()
        try:
            return fn(*args, **kwargs)
        finally:
            meter.cpu_s += time.process_time() - t0
            meter.calls += 1
    return metered


# -- (a) the FMG session --------------------------------------------------------------------------
_FMG_REST_S = 2.0  # rest recording that fits the classifier's thresholds before the timed span


def fmg_session(seed: int, seconds: float, *, tapes: dict[str, Tape] | None = None) -> dict[str, Any]:
    """One FMG session: both FSR bands (``fsrband+serial``, 12 sensors at 1 kHz) and the SEM
    Glove (``semglove+serial``, state at 100 Hz, an assist command per classified window),
    through :class:`~handctl.fmg.session.FMGSession` (streaming features, threshold
    classifier, grasp assistance) for ``seconds`` of session time after a 2 s rest
    recording that fits the thresholds.

    Without ``tapes`` the drivers run on the emulators and the wire traffic is recorded
    (returned as ``"tapes"``); with them the drivers are fed from memory.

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
    meters = {name: _Meter() for name in ("fsrband_driver", "semglove_driver", "classifier")}
    bands = FSRBandSerial(port=band_port, clock=clock, sample_rate_hz=1000)
    glove = SEMGloveSerial(port=glove_port, clock=clock)
    with bands, glove:
        fsr = _Metered(bands, meters["fsrband_driver"], keep=True)
        hand = _Metered(glove, meters["semglove_driver"], keep=True)
        session = FMGSession(fsr, hand)  # type: ignore[arg-type]
        rest = np.vstack([bands.read(timeout=1.0).voltage_v for _ in range(int(_FMG_REST_S * 1000))])
        session.classifier.fit(extract(rest, session.spec).slope[1:])
        glove.enable()
        session.classifier.predict = _metered_function(session.classifier.predict, meters["classifier"])  # type: ignore[method-assign]
        t0, cpu0 = clock.now(), time.process_time()
        out = session.run(seconds)
        cpu = time.process_time() - cpu0
        span = clock.now() - t0
    components = {k: m.cpu_s for k, m in meters.items()}
    components["features_assistance_loop"] = max(0.0, cpu - sum(components.values()))
    return {"cpu_s": cpu, "span_s": span, "components_cpu_s": components, "tapes": recorded,
            "frames": fsr.frames, "states": hand.frames, "labels": list(out.label)}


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


def fmg_figures(seed: int, seconds: float) -> dict[str, Any]:
    """The FMG session live (baseline) and replayed, with the comparison of their frames."""
    live = fmg_session(seed, seconds)
    replay = fmg_session(seed, seconds, tapes=live["tapes"])
    identical = (_frames_equal(live["frames"], replay["frames"]) and _frames_equal(live["states"], replay["states"])
                 and live["labels"] == replay["labels"])
    fraction = replay["cpu_s"] / replay["span_s"]
    baseline = live["cpu_s"] / live["span_s"]
    return {
        "fmg_session_cpu_fraction": fraction,
        "fmg_session_components": _fractions(replay),
        "fmg_baseline_live_emulated_cpu_fraction": baseline,
        "fmg_live_over_replay": baseline / fraction if fraction > 0 else math.inf,
        "fmg_replay_identical": identical,
        "fmg_session_s": replay["span_s"],
        "fmg_band_frames": len(replay["frames"]),
        "fmg_glove_states": len(replay["states"]),
        "fmg_windows": len(replay["labels"]),
    }


def run_bench(seed: int = 0, seconds: float = 10.0) -> dict[str, Any]:
    """Everything ``handctl bench session`` prints (CPU figures vary by machine and load)."""
    if not seconds > 0:
        raise ConfigError(f"seconds must be positive, got {seconds!r}")
    out: dict[str, Any] = {"seed": seed, "session_seconds": seconds, "target_cpu_fraction": 0.05}
    out.update(fmg_figures(seed, seconds))
    return out
