"""Host side of a handctl serial bridge: port, framing, acknowledged commands, replug.

:class:`BridgeLink` owns one pyserial-compatible port. It never runs a thread: frames are
read when the driver asks (``receive``/``request``), so a driver on a simulated clock stays
deterministic. A port that fails (unplugged adapter: pyserial raises ``SerialException``,
an ``OSError``) is closed and reported; :meth:`BridgeLink.maintain` reopens it, at most
every ``reconnect_interval_s``, once the device is back.
"""

from __future__ import annotations

import errno as errno_codes
import math
import os
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ...clock import Clock
from ...errors import ConfigError, DeviceError, DeviceNotFoundError, DeviceTimeoutError, ProtocolError
from ...types import FaultKind, HandFault
from .batch import FrameRun
from .codec import Ack, BridgeProtocol, Hello
from .config import BridgeConfig
from .framing import Frame, FrameDecoder, encode_frame

__all__ = ["SerialPort", "BridgeLink", "TickMapper", "LinkCounters", "serial_port_factory", "describe_serial_error"]

#: what to try when a serial port cannot be opened
_LIST_PORTS = "list the serial ports with `python -m serial.tools.list_ports`"
_DIALOUT = ("on Linux, add yourself to the port's group (`sudo usermod -aG dialout $USER`, then log in again) "
            "or check the device's permissions")


def describe_serial_error(exc: BaseException, port: str) -> str:
    """One line for a failed serial port: the OS reason once (pyserial repeats the errno
    inside its own message) and what to do about it.

    :param exc: what pyserial (or the OS) raised. :param port: the port name.
    """
    code: int | None = None
    cause: BaseException | None = exc
    while cause is not None:  # the innermost errno is the OS's own reason
        if isinstance(cause, OSError) and isinstance(cause.errno, int):
            code = cause.errno
        elif len(cause.args) == 2 and isinstance(cause.args[0], int) and isinstance(cause.args[1], str):
            code = cause.args[0]  # termios.error: (errno, message), not an OSError
        cause = cause.__cause__ or cause.__context__
    if code is not None:
        reason = os.strerror(code)
    else:
        reason = str(exc).strip() or type(exc).__name__
        prefix = f"could not open port {port}: "
        reason = reason[len(prefix):] if reason.startswith(prefix) else reason
    if code in (errno_codes.EACCES, errno_codes.EPERM):
        hint = _DIALOUT
    elif code == errno_codes.EBUSY:
        hint = "another program has the port open (a serial monitor?); close it"
    elif code == errno_codes.ENOTTY:
        hint = f"this path is not a serial device; {_LIST_PORTS}"
    else:
        hint = f"{_LIST_PORTS}; {_DIALOUT}" if code is None else _LIST_PORTS
        if code in (errno_codes.ENOENT, errno_codes.ENODEV, errno_codes.ENXIO):
            hint = f"no such device: is the bridge plugged in? {_LIST_PORTS}"
    return f"cannot open serial port {port}: {reason}; {hint}"


class SerialPort(Protocol):
    """The part of ``serial.Serial`` the bridges use (pyserial 3.x)."""

    is_open: bool
    timeout: float | None

    def open(self) -> None: ...
    def close(self) -> None: ...
    def read(self, size: int = 1) -> bytes: ...
    def write(self, data: bytes) -> int | None: ...
    @property
    def in_waiting(self) -> int: ...
    def reset_input_buffer(self) -> None: ...


def serial_port_factory(port: str, baud: int, poll_s: float) -> Callable[[], SerialPort]:
    """A factory of unopened pyserial ports for ``port`` (a device path or pyserial URL)."""

    def make() -> SerialPort:
        import serial  # lazily: `import handctl` must not need pyserial

        return serial.serial_for_url(port, baudrate=baud, timeout=poll_s, write_timeout=1.0,  # type: ignore[no-any-return]
                                     do_not_open=True)

    return make


class TickMapper:
    """Map a bridge's wrapping tick counter onto the host clock.

    The offset ``host - device`` is the smallest one seen (a frame is never stamped later
    than it arrived), allowed to grow by ``drift_ppm`` of elapsed time so a slow device
    crystal does not leave the stamps lagging. Stamps never go backwards.
    """

    def __init__(self, tick_hz: float, *, wrap_bits: int = 32, drift_ppm: float = 200.0) -> None:
        self.tick_hz = float(tick_hz)
        self._modulus = 1 << wrap_bits
        self._drift = drift_ppm * 1e-6
        self.reset()

    def reset(self) -> None:
        self._last_tick: int | None = None
        self._ticks = 0
        self._offset: float | None = None
        self._last_host = -math.inf
        self._last_t = -math.inf

    def to_host(self, ticks: list[int], arrivals: list[float]) -> list[float]:
        """Host times (s) of consecutive device ``ticks`` received at ``arrivals`` (s).

        A batch is mapped with the offset its newest frame gives (the one that waited
        least), so frames that queued up while the reader was busy keep their spacing.
        """
        extended = []
        for tick in ticks:
            if self._last_tick is not None:
                self._ticks += (tick - self._last_tick) % self._modulus
            else:
                self._ticks = tick
            self._last_tick = tick
            extended.append(self._ticks / self.tick_hz)
        if not extended:
            return []
        candidate = min(a - d for a, d in zip(arrivals, extended))
        host_now = max(arrivals)
        if self._offset is None:
            self._offset = candidate
        else:
            self._offset = min(self._offset + self._drift * max(0.0, host_now - self._last_host), candidate)
        self._last_host = host_now
        out = []
        for device_s in extended:
            self._last_t = max(self._last_t, self._offset + device_s)
            out.append(self._last_t)
        return out

    def to_host_array(self, ticks: NDArray[np.integer[Any]], arrivals: NDArray[np.float64] | float, *,
                      steps: NDArray[np.integer[Any]] | None = None) -> NDArray[np.float64]:
        """:meth:`to_host` for a whole batch at once, with numpy: bit-identical results
        (``ticks`` and ``arrivals`` as arrays, the same state carried between calls).

        :param arrivals: (n,) s, or one float when every frame arrived at that time (one read).
        :param steps: ``(ticks[1:] - ticks[:-1]) % 2**wrap_bits`` when the caller has them
            already (non-negative integers; e.g. u32 differences of u32 ticks).
        """
        ticks = np.asarray(ticks)
        if ticks.size == 0:
            return np.zeros(0)
        if steps is None:
            wide = ticks.astype(np.int64)
            steps = (wide[1:] - wide[:-1]) % self._modulus
        first = int(ticks[0])
        start = first if self._last_tick is None else self._ticks + (first - self._last_tick) % self._modulus
        # the unwrapped tick count of each frame: integers, so any order of summing is exact
        total = np.empty(ticks.size, dtype=np.int64)
        total[0] = start
        np.cumsum(steps, dtype=np.int64, out=total[1:])
        total[1:] += start
        self._ticks, self._last_tick = int(total[-1]), int(ticks[-1])
        extended = total / self.tick_hz
        if isinstance(arrivals, float):
            # every step >= 0, so extended never decreases and the smallest arrival - device
            # time is the last frame's (subtraction is monotone under rounding: exact)
            candidate = arrivals - float(extended[-1])
            host_now = arrivals
        else:
            arrivals = np.asarray(arrivals, dtype=np.float64)
            candidate = float((arrivals - extended).min())
            host_now = float(arrivals.max())
        if self._offset is None:
            self._offset = candidate
        else:
            self._offset = min(self._offset + self._drift * max(0.0, host_now - self._last_host), candidate)
        self._last_host = host_now
        # non-decreasing already (offset + a non-decreasing extended, then a floor): the
        # running maximum of the per-frame rule changes nothing
        out = np.maximum(self._offset + extended, self._last_t)
        self._last_t = float(out[-1])
        return out

    def to_host_first(self, first_tick: int, last_tick: int, steps: NDArray[np.integer[Any]], arrival: float) -> float:
        """:meth:`to_host_array` for frames that all arrived at ``arrival`` (s) when only
        the first one's host time is wanted: that time, bit-identical, and the same state
        left for the next call, without the array of the others.

        :param first_tick: and ``last_tick``: the first and the last frame's tick.
        :param steps: as for :meth:`to_host_array` (empty for one frame).
        """
        start = first_tick if self._last_tick is None else self._ticks + (first_tick - self._last_tick) % self._modulus
        end = start + int(steps.sum(dtype=np.int64))
        self._ticks, self._last_tick = end, last_tick
        # int -> float is correctly rounded in Python as in numpy, and so is each operation
        # below, so these are the array's own numbers (the last frame waited least: steps >= 0)
        candidate = arrival - end / self.tick_hz
        if self._offset is None:
            self._offset = candidate
        else:
            self._offset = min(self._offset + self._drift * max(0.0, arrival - self._last_host), candidate)
        self._last_host = arrival
        stamp = max(self._offset + start / self.tick_hz, self._last_t)
        self._last_t = max(self._offset + end / self.tick_hz, self._last_t)
        return stamp


@dataclass
class LinkCounters:
    """Link events beyond the decoder's :class:`~.serial_framing.LinkStats`."""

    disconnects: int = 0
    reconnects: int = 0
    ack_timeouts: int = 0
    retries: int = 0
    bad_payloads: int = 0
    reboots: int = 0
    identify_probes: int = 0


class BridgeLink:
    """One bridge on one serial port.

    :param make_port: returns an unopened pyserial-compatible port (called once).
    :param protocol: the bridge's message set.
    :param clock: host clock; frames are stamped with it.
    :param name: shown in errors (the backend URL).
    :param poll_s: longest single wait on the port, s.
    :param ack_timeout_s: wait for each ACK, s. :param retries: resends after a missing ACK.
    :param reconnect_interval_s: least time between reopen attempts after a failure, s.
    :param silence_s: a configured bridge silent for this long is sent IDENTIFY (again
        every ``silence_s``); its answer tells a hung bridge from a rebooted one, s.
    :param port_name: the port as the user named it (shown in errors).
    :param run_types: frame types (a streaming bridge's samples) that :meth:`receive` may
        hand over as :class:`~.batch.FrameRun` batches rather than one
        :class:`~.framing.Frame` each (never HELLO or ACK); empty: frames only.

    Restart evidence is the bridge's own: every frame carries its boot counter, so a
    frame from another boot means the bridge rebooted (whether or not its HELLO got
    through), and a frame far behind under the same boot is an old one, dropped
    (``stale``). A reboot bumps :attr:`generation` once and reports one
    ``FaultKind.BRIDGE`` fault; the driver then re-identifies and configures it again.
    """

    def __init__(self, make_port: Callable[[], SerialPort], protocol: BridgeProtocol, clock: Clock, *, name: str,
                 poll_s: float = 0.01, ack_timeout_s: float = 0.1, retries: int = 2,
                 reconnect_interval_s: float = 0.2, silence_s: float = 0.25, port_name: str = "",
                 run_types: frozenset[int] = frozenset()) -> None:
        self._make_port = make_port
        self._port: SerialPort | None = None
        self.protocol = protocol
        self.clock = clock
        self.name = name
        self.poll_s, self.ack_timeout_s, self.retries = poll_s, ack_timeout_s, retries
        self.reconnect_interval_s = reconnect_interval_s
        self.silence_s = silence_s
        self.port_name = port_name or name
        self.decoder = FrameDecoder(reset_types=protocol.reset_types,
                                    run_types=frozenset(run_types) - {protocol.HELLO, protocol.ACK})
        self.counters = LinkCounters()
        self.hello: Hello | None = None
        #: the bridge's boot counter (from its frames' headers); None before the first HELLO
        self.boot: int | None = None
        self._hello_boot: int | None = None  # boot counter of the newest HELLO
        self._last_rx = -math.inf
        self._next_probe = -math.inf
        self.connected = False
        self._ready = False
        #: bumped on every successful (re)connection, so a driver knows to re-configure
        self.generation = 0
        self._seq = 0
        self._pending: deque[tuple[Frame | FrameRun, float]] = deque()
        self._faults: list[HandFault] = []
        self._next_attempt = -math.inf
        self._port_timeout: float | None = None

    @classmethod
    def for_config(cls, config: Any, port: SerialPort | None, protocol: BridgeProtocol, clock: Clock, *,
                   backend: str, url_form: str, run_types: frozenset[int] = frozenset()) -> BridgeLink:
        """The link a bridge driver needs: on ``port`` when given, else on ``config.port``
        opened with pyserial (``config`` has ``port``, ``baud``, ``poll_s``, ``ack_timeout_s``
        and ``reconnect_interval_s``, as :class:`~.config.BridgeConfig` does; a config
        without ``silence_s`` gets BridgeConfig's default).

        :raises ConfigError: when neither names a port.
        """
        if port is None and not config.port:
            raise ConfigError(f"no serial port given; expected {url_form}")
        make_port = (lambda: port) if port is not None else serial_port_factory(config.port, config.baud, config.poll_s)
        port_name = config.port or str(getattr(port, "name", None) or getattr(port, "port", None) or "port")
        return cls(make_port, protocol, clock, name=f"{backend} {port_name}",  # type: ignore[arg-type]
                   poll_s=config.poll_s, ack_timeout_s=config.ack_timeout_s,
                   reconnect_interval_s=config.reconnect_interval_s,
                   silence_s=getattr(config, "silence_s", BridgeConfig.model_fields["silence_s"].default),
                   port_name=port_name, run_types=run_types)

    # -- connection ------------------------------------------------------------------------
    def connect(self, timeout: float) -> Hello:
        """Open the port and wait for the bridge's HELLO. On any failure the port is
        closed again before the exception leaves.

        :raises DeviceNotFoundError: when the port cannot be opened, or nothing answers
            IDENTIFY with a HELLO within ``timeout`` (the message says what was heard).
        :raises DeviceError: when the bridge is another kind of device.
        """
        try:
            if self._port is None:
                self._port = self._make_port()
            port = self._port
            if not port.is_open:
                port.open()
            port.reset_input_buffer()
        except OSError as exc:
            self._close_port()
            raise DeviceNotFoundError(f"{self.name}: {describe_serial_error(exc, self.port_name)}") from exc
        except BaseException:
            self._close_port()
            raise
        try:
            return self._start(timeout)
        except BaseException:
            self.disconnect()
            raise

    def _start(self, timeout: float) -> Hello:
        self.decoder.reset()
        self._pending.clear()
        self.connected = True
        self._ready = False
        self.hello = None
        self.boot = self._hello_boot = None
        self._write(b"\x00")  # flush the bridge's parser of any half-received frame
        hello = self._identify(timeout, what="connecting")
        self.generation += 1
        self._ready = True
        return hello

    def _identify(self, timeout: float, *, what: str) -> Hello:
        """Send IDENTIFY until a HELLO of the current boot arrives; check the device kind."""
        deadline = self.clock.now() + timeout
        stats0 = self.decoder.stats.as_dict()
        while True:
            self.send(self.protocol.IDENTIFY)
            until = min(deadline, self.clock.now() + max(self.ack_timeout_s, self.poll_s))
            while not self._hello_current() and self.connected and self.clock.now() < until:
                self._pump(until - self.clock.now())
            if self._hello_current():
                break
            if not self.connected:
                raise DeviceError(f"{self.name}: the serial port was lost while {what}")
            if self.clock.now() >= deadline:
                raise DeviceNotFoundError(f"{self.name}: no HELLO within {timeout:g} s after IDENTIFY; heard "
                                          f"{self._heard(stats0)} (is a handctl bridge on this port, at this baud rate?)")
        hello = self.hello
        assert hello is not None
        if hello.device_kind != self.protocol.DEVICE_KIND:
            raise DeviceError(f"{self.name}: the bridge is device kind {hello.device_kind}, expected "
                              f"{self.protocol.DEVICE_KIND} ({self.protocol.NAME})")
        self._last_rx = self.clock.now()
        return hello

    def _hello_current(self) -> bool:
        return self.hello is not None and self._hello_boot == self.boot

    def _heard(self, before: dict[str, int]) -> str:
        now = self.decoder.stats.as_dict()
        d = {k: now[k] - before.get(k, 0) for k in now}
        if not d["bytes"]:
            return "nothing"
        parts = [f"{d['bytes']} bytes", f"{d['frames']} frames"]
        parts += [f"{d[k]} {k.replace('_', ' ')}" for k in ("crc_errors", "malformed", "oversize") if d[k]]
        if d["frames"] and self.hello is None:
            parts.append("no HELLO among them")
        return ", ".join(parts)

    def reidentify(self, timeout: float) -> Hello:
        """After a reboot: IDENTIFY the bridge again (unless its new HELLO is already
        here) so the driver configures the device it now talks to.

        :raises DeviceNotFoundError: when no HELLO arrives within ``timeout``.
        :raises DeviceError: when the port is lost or another kind of device answers.
        """
        if self._hello_current():
            assert self.hello is not None
            return self.hello
        return self._identify(timeout, what="re-identifying the bridge")

    def disconnect(self) -> None:
        """Close the port; never raises."""
        self.connected = False
        self._ready = False
        self._close_port()

    def maintain(self, timeout: float) -> bool:
        """Reopen a lost port if a reconnect attempt is due; True when connected."""
        if self.connected:
            return True
        now = self.clock.now()
        if now < self._next_attempt:
            return False
        self._next_attempt = now + self.reconnect_interval_s
        try:
            self.connect(max(timeout, self.ack_timeout_s))
        except DeviceError:
            return False
        self.counters.reconnects += 1
        return True

    def take_faults(self) -> list[HandFault]:
        faults, self._faults = self._faults, []
        return faults

    def fault(self, kind: FaultKind, detail: str) -> None:
        self._faults.append(HandFault(kind, self.clock.now(), None, detail))

    # -- sending ---------------------------------------------------------------------------
    def send(self, frame_type: int, payload: bytes = b"") -> int:
        """Send one frame and return its sequence number.

        :raises DeviceError: when the port is gone.
        """
        seq = self._seq
        self._seq = (self._seq + 1) & 0xFFFF
        self._write(encode_frame(frame_type, seq, payload))
        return seq

    def request(self, frame_type: int, payload: bytes = b"", *, patience_s: float = 0.0) -> Ack:
        """Send a command and wait for its ACK, resending ``retries`` times (commands are
        idempotent: each resend carries the same value under a new sequence number).

        :param patience_s: keep resending for at least this long (s); configuration at
            connect time uses the connect timeout, so a lossy link still comes up.
        :raises DeviceTimeoutError: when no ACK arrives.
        :raises DeviceError: when the port is gone.
        """
        tries = max(self.retries + 1, math.ceil(patience_s / self.ack_timeout_s))
        for attempt in range(tries):
            if attempt:
                self.counters.retries += 1
            seq = self.send(frame_type, payload)
            deadline = self.clock.now() + self.ack_timeout_s
            while True:
                for i, (frame, _) in enumerate(self._pending):
                    if frame.type == self.protocol.ACK and isinstance(frame, Frame):  # (never a run)
                        try:
                            ack = self.protocol.decode_ack(frame.payload)
                        except ProtocolError:
                            continue
                        if ack.command_seq == seq:
                            del self._pending[i]
                            return ack
                if not self.connected:
                    raise DeviceError(f"{self.name}: the serial port was lost waiting for an ACK (unplugged?)")
                remaining = deadline - self.clock.now()
                if remaining <= 0:
                    break
                self._pump(remaining)
        self.counters.ack_timeouts += 1
        raise DeviceTimeoutError(f"{self.name}: no ACK for frame type 0x{frame_type:02X} after {tries} tries")

    # -- receiving -------------------------------------------------------------------------
    def receive(self, timeout: float) -> list[tuple[Frame | FrameRun, float]]:
        """Frames received so far (oldest first, with their host arrival time), waiting up
        to ``timeout`` s for the first one; consecutive frames of ``run_types`` may come as
        one :class:`~.batch.FrameRun`. Acknowledgements are left for :meth:`request`.

        :raises DeviceError: when the port is gone.
        """
        drained = False  # the last pump read the port empty (it looks again after reading)
        if timeout <= 0:  # the loop below, which then only probes a silent bridge
            if self.connected and not self._has_data():
                self._probe_if_silent()
        else:
            deadline = self.clock.now() + timeout
            generation = self.generation
            # stop waiting early when the bridge rebooted: the driver must configure it again
            while not self._has_data() and self.connected and self.generation == generation:
                self._probe_if_silent()
                remaining = deadline - self.clock.now()
                if remaining <= 0:
                    break
                drained = self._pump(remaining)
        if not drained:
            self._pump(0.0)  # whatever else is already buffered
        # an ACK still here belongs to a request that already gave up: drop it
        out = [(f, t) for f, t in self._pending if f.type != self.protocol.ACK]
        self._pending.clear()
        return out

    def _probe_if_silent(self) -> None:
        """A configured bridge that has been silent for ``silence_s``: send IDENTIFY (at
        most every ``silence_s``). A bridge that rebooted and lost its HELLO answers with
        its new boot counter; a hung one does not answer, and is asked again later."""
        now = self.clock.now()
        if not self._ready or not self.connected or now - self._last_rx < self.silence_s or now < self._next_probe:
            return
        self._next_probe = now + self.silence_s
        self.counters.identify_probes += 1
        try:
            self.send(self.protocol.IDENTIFY)
        except DeviceError:
            pass  # the port is gone: reported by _lost, reopened by maintain()

    def _has_data(self) -> bool:
        ack = self.protocol.ACK
        for f, _ in self._pending:
            if f.type != ack:
                return True
        return False

    def _pump(self, wait_s: float) -> bool:
        """Read what the port has, waiting up to ``wait_s`` for the first byte. True when
        bytes were read (and the port looked at again after them: what it had is read)."""
        port = self._port
        if port is None or not self.connected:
            return False
        try:
            want = min(self.poll_s, max(wait_s, 0.0))
            waiting = port.in_waiting
            if not want:
                if not waiting:
                    return False  # a read that may not wait, with nothing there, returns nothing: spare it
                # the bytes are there, so read(waiting) returns at once whatever the port's
                # timeout: leave it (setting it costs pyserial a termios round trip)
            elif want != self._port_timeout:
                port.timeout = want
                self._port_timeout = want
            data = port.read(max(1, waiting))
            if data and port.in_waiting:
                data += port.read(port.in_waiting)
        except OSError as exc:
            self._lost(exc)
            return False
        if not data:
            return False
        now = self.clock.now()
        restarts = self.decoder.stats.restarts
        frames = self.decoder.feed_runs(data)
        rebased = self.decoder.stats.restarts > restarts
        # a FrameRun is handled as its first frame: its frames share type and boot, and its
        # type is never HELLO, so the ones after the first change nothing here
        for frame in frames:
            self._last_rx = now
            is_hello = frame.type == self.protocol.HELLO
            if self._ready and (frame.boot != self.boot or (is_hello and rebased)):
                # the bridge's own evidence that it booted again: a frame of another boot
                # (its unasked HELLO, or when that HELLO was lost, the first answer or
                # sample of the new boot), or a HELLO that restarts the sequence
                self._rebooted(frame, is_hello)
                rebased = False
            elif self.boot is None:
                self.boot = frame.boot
            if is_hello and isinstance(frame, Frame):  # (never a run)
                try:
                    self.hello = self.protocol.decode_hello(frame.payload)
                except ProtocolError:
                    self.counters.bad_payloads += 1
                    continue
                self._hello_boot = frame.boot
                continue
            self._pending.append((frame, now))
        return True

    def _rebooted(self, frame: Frame | FrameRun, is_hello: bool) -> None:
        how = "its HELLO" if is_hello else f"a frame of type 0x{frame.type:02X}; its HELLO was lost"
        self.fault(FaultKind.BRIDGE, f"bridge rebooted (boot counter {self.boot} -> {frame.boot}, seen in {how}); "
                                     "configuring it again")
        self.boot = frame.boot
        self.generation += 1
        self.counters.reboots += 1
        # anything queued from the previous boot is stale now
        self._pending.clear()

    def _write(self, data: bytes) -> None:
        if self._port is None or not self.connected:
            raise DeviceError(f"{self.name}: the serial port is not connected (unplugged?)")
        try:
            self._port.write(data)
        except OSError as exc:
            self._lost(exc)
            raise DeviceError(f"{self.name}: write failed, port lost ({describe_serial_error(exc, self.port_name)})") from exc

    def _lost(self, exc: BaseException) -> None:
        if self.connected:
            self.counters.disconnects += 1
            self.fault(FaultKind.BUS_ERROR, f"serial port lost: {exc}")
        self.disconnect()
        self._next_attempt = self.clock.now()

    def _close_port(self) -> None:
        port = self._port
        self._port_timeout = None
        if port is None:
            return
        try:
            port.close()
        except Exception:  # a vanished device may fail to close; it is gone either way
            pass

    def stats(self) -> dict[str, Any]:
        """Decoder and link counters, for logs and ``DeviceInfo``-style reports."""
        out: dict[str, Any] = self.decoder.stats.as_dict()
        out.update(vars(self.counters))
        out["connected"] = self.connected
        return out
