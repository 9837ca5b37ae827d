"""Host side of a handctl serial bridge: port, framing, acknowledged commands, replug.

:class:`BridgeLink` owns one pyserial-compatible port. It never runs a thread: frames are
read when the driver asks (``receive``/``request``), so a driver on a simulated clock stays
deterministic. A port that fails (unplugged adapter: pyserial raises ``SerialException``,
an ``OSError``) is closed and reported; :meth:`BridgeLink.maintain` reopens it, at most
every ``reconnect_interval_s``, once the device is back.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from ...clock import Clock
from ...errors import ConfigError, DeviceError, DeviceNotFoundError, DeviceTimeoutError, ProtocolError
from ...types import FaultKind, HandFault
from .codec import Ack, BridgeProtocol, Hello
from .framing import Frame, FrameDecoder, encode_frame

__all__ = ["SerialPort", "BridgeLink", "TickMapper", "LinkCounters", "serial_port_factory"]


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


@dataclass
class LinkCounters:
    """Link events beyond the decoder's :class:`~.serial_framing.LinkStats`."""

    disconnects: int = 0
    reconnects: int = 0
    ack_timeouts: int = 0
    retries: int = 0
    bad_payloads: int = 0


class BridgeLink:
    """One bridge on one serial port.

    :param make_port: returns an unopened pyserial-compatible port (called once).
    :param protocol: the bridge's message set.
    :param clock: host clock; frames are stamped with it.
    :param name: shown in errors (the backend URL).
    :param poll_s: longest single wait on the port, s.
    :param ack_timeout_s: wait for each ACK, s. :param retries: resends after a missing ACK.
    :param reconnect_interval_s: least time between reopen attempts after a failure, s.
    """

    def __init__(self, make_port: Callable[[], SerialPort], protocol: BridgeProtocol, clock: Clock, *, name: str,
                 poll_s: float = 0.01, ack_timeout_s: float = 0.1, retries: int = 2,
                 reconnect_interval_s: float = 0.2) -> None:
        self._make_port = make_port
        self._port: SerialPort | None = None
        self.protocol = protocol
        self.clock = clock
        self.name = name
        self.poll_s, self.ack_timeout_s, self.retries = poll_s, ack_timeout_s, retries
        self.reconnect_interval_s = reconnect_interval_s
        self.decoder = FrameDecoder(reset_types=protocol.reset_types)
        self.counters = LinkCounters()
        self.hello: Hello | None = None
        self.connected = False
        self._ready = False
        #: bumped on every successful (re)connection, so a driver knows to re-configure
        self.generation = 0
        self._seq = 0
        self._pending: deque[tuple[Frame, float]] = deque()
        self._faults: list[HandFault] = []
        self._next_attempt = -math.inf
        self._port_timeout: float | None = None

    @classmethod
    def for_config(cls, config: Any, port: SerialPort | None, protocol: BridgeProtocol, clock: Clock, *,
                   backend: str, url_form: str) -> BridgeLink:
        """The link a bridge driver needs: on ``port`` when given, else on ``config.port``
        opened with pyserial (``config`` has ``port``, ``baud``, ``poll_s``, ``ack_timeout_s``
        and ``reconnect_interval_s``).

        :raises ConfigError: when neither names a port.
        """
        if port is None and not config.port:
            raise ConfigError(f"no serial port given; expected {url_form}")
        make_port = (lambda: port) if port is not None else serial_port_factory(config.port, config.baud, config.poll_s)
        return cls(make_port, protocol, clock, name=f"{backend} {config.port or 'port'}",  # type: ignore[arg-type, return-value]
                   poll_s=config.poll_s, ack_timeout_s=config.ack_timeout_s,
                   reconnect_interval_s=config.reconnect_interval_s)

    # -- connection ------------------------------------------------------------------------
    def connect(self, timeout: float) -> Hello:
        """Open the port and wait for the bridge's HELLO.

        :raises DeviceNotFoundError: when the port cannot be opened.
        :raises DeviceTimeoutError: when nothing answers IDENTIFY within ``timeout``.
        :raises DeviceError: when the bridge is another kind of device.
        """
        if self._port is None:
            self._port = self._make_port()
        port = self._port
        try:
            if not port.is_open:
                port.open()
            port.reset_input_buffer()
        except OSError as exc:
            self._close_port()
            raise DeviceNotFoundError(f"{self.name}: cannot open the serial port ({exc})") from exc
        self.decoder.reset()
        self._pending.clear()
        self.connected = True
        self._ready = False
        self.hello = None
        deadline = self.clock.now() + timeout
        self._write(b"\x00")  # flush the bridge's parser of any half-received frame
        while True:
            self.send(self.protocol.IDENTIFY)
            until = min(deadline, self.clock.now() + max(self.ack_timeout_s, self.poll_s))
            while self.hello is None and self.connected and self.clock.now() < until:
                self._pump(until - self.clock.now())
            if self.hello is not None:
                break
            if not self.connected:
                raise DeviceError(f"{self.name}: the serial port was lost while connecting")
            if self.clock.now() >= deadline:
                self.disconnect()
                raise DeviceTimeoutError(f"{self.name}: no HELLO within {timeout:g} s (is this a handctl bridge?)")
        hello = self.hello
        if hello.device_kind != self.protocol.DEVICE_KIND:
            self.disconnect()
            raise DeviceError(f"{self.name}: the bridge is device kind {hello.device_kind}, expected "
                              f"{self.protocol.DEVICE_KIND} ({self.protocol.NAME})")
        self.generation += 1
        self._ready = True
        return hello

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
                    if frame.type == self.protocol.ACK:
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
    def receive(self, timeout: float) -> list[tuple[Frame, float]]:
        """Frames received so far (oldest first, with their host arrival time), waiting up
        to ``timeout`` s for the first one. Acknowledgements are left for :meth:`request`.

        :raises DeviceError: when the port is gone.
        """
        deadline = self.clock.now() + timeout
        generation = self.generation
        # stop waiting early when the bridge rebooted: the driver must configure it again
        while not self._has_data() and self.connected and self.generation == generation:
            remaining = deadline - self.clock.now()
            if remaining <= 0:
                break
            self._pump(remaining)
        self._pump(0.0)  # whatever else is already buffered
        # an ACK still here belongs to a request that already gave up: drop it
        out = [(f, t) for f, t in self._pending if f.type != self.protocol.ACK]
        self._pending.clear()
        return out

    def _has_data(self) -> bool:
        return any(f.type != self.protocol.ACK for f, _ in self._pending)

    def _pump(self, wait_s: float) -> None:
        """Read what the port has, waiting up to ``wait_s`` for the first byte."""
        port = self._port
        if port is None or not self.connected:
            return
        try:
            want = min(self.poll_s, max(wait_s, 0.0))
            if want != self._port_timeout:
                port.timeout = want
                self._port_timeout = want
            data = port.read(max(1, port.in_waiting))
            if data and port.in_waiting:
                data += port.read(port.in_waiting)
        except OSError as exc:
            self._lost(exc)
            return
        if not data:
            return
        now = self.clock.now()
        restarts = self.decoder.stats.restarts
        frames = self.decoder.feed(data)
        hello_seen = False
        for frame in frames:
            if frame.type == self.protocol.HELLO:
                hello_seen = True
                try:
                    self.hello = self.protocol.decode_hello(frame.payload)
                except ProtocolError:
                    self.counters.bad_payloads += 1
                    continue
                if self._ready:
                    # an unasked HELLO: the bridge rebooted and lost its configuration
                    self.generation += 1
                    self.fault(FaultKind.BUS_ERROR, "bridge rebooted (unexpected HELLO)")
                continue
            self._pending.append((frame, now))
        if self._ready and not hello_seen and self.decoder.stats.restarts > restarts:
            # the bridge's sequence started over but its HELLO was lost on the wire: it
            # rebooted all the same, and a driver that waited for the HELLO would go on
            # with an unconfigured bridge (no stream, actuator off) forever
            self.generation += 1
            self.fault(FaultKind.BUS_ERROR, "bridge rebooted (its frame sequence restarted; the HELLO was lost)")

    def _write(self, data: bytes) -> None:
        if self._port is None or not self.connected:
            raise DeviceError(f"{self.name}: the serial port is not connected (unplugged?)")
        try:
            self._port.write(data)
        except OSError as exc:
            self._lost(exc)
            raise DeviceError(f"{self.name}: write failed, port lost ({exc})") from exc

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
