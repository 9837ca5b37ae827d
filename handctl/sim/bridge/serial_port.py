"""A pyserial port with an emulated bridge firmware on the other end, and wire faults.

:class:`EmulatedSerial` subclasses ``serial.SerialBase`` (as pyserial's own ``loop://``
does), so a real driver uses it exactly as it would use ``serial.Serial``: ``open``,
``read(size)`` honouring ``timeout``, ``in_waiting``, ``write``, ``reset_input_buffer``.
Waiting in ``read`` lets time pass on the injected clock (instantly on a
:class:`~handctl.clock.SimClock`), and the firmware produces its frames for exactly the
instants that passed, so a whole session is deterministic.

Fault injection (:class:`WireFaults`) acts on the device-to-host bytes, one frame at a
time, from its own seeded stream: a byte replaced, a byte dropped, a frame sent twice.
:meth:`EmulatedSerial.unplug` makes every port operation raise ``SerialException`` (as
pyserial does when a USB adapter disappears) until the driver closes and reopens the port
after :meth:`EmulatedSerial.replug`, when the firmware has rebooted. Stalling is a
firmware fault (:meth:`BridgeFirmware.stall`).

Every frame the firmware sent is logged (:attr:`EmulatedSerial.log`) with what happened
to it on the wire, so tests can count delivered frames against what was deliverable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import serial
from serial.serialutil import PortNotOpenError, SerialBase, SerialException

from ...clock import Clock, SimClock
from ..world import wait_until

__all__ = ["EmulatedSerial", "WireFaults", "SentFrame", "Firmware"]


class Firmware(Protocol):
    """What the port needs from the emulated device on its far end."""

    def service(self, now: float) -> None:
        """Produce every frame due up to ``now`` (s)."""

    def next_output_time(self) -> float | None:
        """When the device will next produce bytes, or ``None`` (stalled / idle)."""

    def receive(self, data: bytes, now: float) -> None:
        """Bytes the host wrote, at ``now``."""

    def boot(self, now: float) -> None:
        """Power up (also after a replug)."""

    def power_off(self) -> None:
        """Lose power (unplugged)."""


@dataclass(frozen=True)
class WireFaults:
    """Per-frame probabilities of damage on the device-to-host wire.

    :ivar corrupt_p: replace one byte of the frame (delimiter included) with another value.
    :ivar drop_p: drop one byte of the frame (delimiter included).
    :ivar duplicate_p: send the frame twice.
    """

    corrupt_p: float = 0.0
    drop_p: float = 0.0
    duplicate_p: float = 0.0


@dataclass(frozen=True)
class SentFrame:
    """One frame the firmware handed to the wire.

    :ivar t: s, when it was sent. :ivar type, seq, payload: the frame.
    :ivar damaged: a byte was replaced or dropped. :ivar clean_start: the bytes before it
        on the wire ended with an intact delimiter (else it merges with junk).
    :ivar overflow: dropped because the host's receive buffer was full.
    :ivar repeat: a second copy of a frame whose first copy got through (a receiver skips it).
    """

    t: float
    type: int
    seq: int
    payload: bytes
    damaged: bool = False
    clean_start: bool = True
    overflow: bool = False
    repeat: bool = False

    @property
    def deliverable(self) -> bool:
        """A correct receiver must deliver exactly the frames for which this is True."""
        return not (self.damaged or self.overflow or self.repeat) and self.clean_start


class EmulatedSerial(SerialBase):  # type: ignore[misc]
    """A pyserial port wired to ``firmware``.

    :param firmware: the emulated bridge.
    :param clock: shared with the firmware and the driver.
    :param faults: device-to-host damage to inject. :param host_faults: host-to-device
        damage, applied to each ``write()`` (the drivers write one frame per call).
    :param seed: seed of the damage streams.
    :param rx_buffer_bytes: host receive buffer; frames that do not fit are lost (as an OS
        serial buffer overflows when nobody reads).
    :param name: the port name shown in errors.
    """

    is_open: bool

    def __init__(self, firmware: Firmware, clock: Clock, *, faults: WireFaults | None = None,
                 host_faults: WireFaults | None = None, seed: int = 0,
                 rx_buffer_bytes: int = 1 << 16, name: str = "emulated", **kwargs: Any) -> None:
        self.firmware = firmware
        self.clock = clock
        self.faults = faults or WireFaults()
        self.host_faults = host_faults or WireFaults()
        self.host_damaged = 0
        self._rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5E71A1]))
        self.rx_buffer_bytes = rx_buffer_bytes
        self._rx = bytearray()
        self._clean = True
        self.plugged = True
        self._dead = False  # this open session saw an unplug; only close + open revives it
        self.log: list[SentFrame] = []
        self.host_written = bytearray()
        super().__init__(None, **kwargs)
        self._port = name
        attach = getattr(firmware, "attach", None)
        if attach is not None:
            attach(self)
        self.firmware.boot(clock.now())

    # -- what the firmware calls -----------------------------------------------------------
    def transmit(self, wire: bytes, frame_type: int, seq: int, payload: bytes) -> None:
        """Device-to-host bytes of one frame, at ``clock.now()``."""
        t = self.clock.now()
        if not self.is_open or self._dead:
            return  # nobody listening: a real device's bytes are lost too
        f = self.faults
        copies = [bytes(wire)]
        if f.duplicate_p and self._rng.random() < f.duplicate_p:
            copies.append(bytes(wire))
        delivered = False
        for data in copies:
            damaged = False
            buf = bytearray(data)
            if f.corrupt_p and self._rng.random() < f.corrupt_p:
                i = int(self._rng.integers(len(buf)))
                buf[i] = (buf[i] + int(self._rng.integers(1, 256))) % 256
                damaged = True
            if f.drop_p and self._rng.random() < f.drop_p:
                del buf[int(self._rng.integers(len(buf)))]
                damaged = True
            overflow = len(self._rx) + len(buf) > self.rx_buffer_bytes
            # a copy is a repeat (to be skipped) only when an earlier copy got through
            entry = SentFrame(t, frame_type, seq, bytes(payload), damaged, self._clean, overflow, delivered)
            delivered = delivered or entry.deliverable
            self.log.append(entry)
            if overflow:
                continue
            self._rx += buf
            self._clean = bool(buf) and buf[-1] == 0

    # -- fault injection -------------------------------------------------------------------
    def unplug(self) -> None:
        """Pull the cable: the firmware loses power, the open port dies."""
        self.plugged = False
        self._dead = self.is_open
        self._rx.clear()
        self.firmware.power_off()

    def replug(self) -> None:
        """Plug back in: the firmware boots; the host must reopen the port."""
        self.plugged = True
        self.firmware.boot(self.clock.now())

    def deliverable(self, frame_type: int | None = None) -> list[SentFrame]:
        """Logged frames a correct receiver delivers (optionally of one type)."""
        return [s for s in self.log if s.deliverable and (frame_type is None or s.type == frame_type)]

    # -- pyserial API ----------------------------------------------------------------------
    def open(self) -> None:
        if self.is_open:
            raise SerialException("Port is already open.")
        if not self.plugged:
            raise SerialException(f"could not open port {self._port}: [Errno 2] No such file or directory")
        self._dead = False
        self._rx.clear()
        self._clean = True
        self.is_open = True

    def close(self) -> None:
        self.is_open = False
        self._dead = False

    def _reconfigure_port(self, *args: Any, **kwargs: Any) -> None:
        """Settings have no effect on an emulated wire."""

    def _check(self) -> None:
        if not self.is_open:
            raise PortNotOpenError()
        if self._dead or not self.plugged:
            raise SerialException("device reports readiness to read but returned no data "
                                  "(device disconnected or multiple access on port?)")

    @property
    def in_waiting(self) -> int:
        self._check()
        self.firmware.service(self.clock.now())
        return len(self._rx)

    def read(self, size: int = 1) -> bytes:
        self._check()
        timeout = self._timeout
        deadline = math.inf if timeout is None else self.clock.now() + timeout
        while True:
            self.firmware.service(self.clock.now())
            if len(self._rx) >= size or (self._rx and timeout == 0):
                break
            now = self.clock.now()
            if now >= deadline:
                break
            due = self.firmware.next_output_time()
            wake = deadline if due is None else min(max(due, now), deadline)
            if math.isinf(wake):
                if isinstance(self.clock, SimClock):
                    raise SerialException("read() without a timeout on a silent emulated device would block forever")
                wake = now + 0.05
            wait_until(self.clock, wake)
            self._check()
        out = bytes(self._rx[:size])
        del self._rx[:size]
        return out

    def write(self, data: bytes) -> int:
        self._check()
        data = serial.to_bytes(data)
        self.host_written += data
        n = len(data)
        f = self.host_faults
        if data and (f.corrupt_p or f.drop_p):
            buf = bytearray(data)
            if f.corrupt_p and self._rng.random() < f.corrupt_p:
                i = int(self._rng.integers(len(buf)))
                buf[i] = (buf[i] + int(self._rng.integers(1, 256))) % 256
                self.host_damaged += 1
            if f.drop_p and self._rng.random() < f.drop_p:
                del buf[int(self._rng.integers(len(buf)))]
                self.host_damaged += 1
            data = bytes(buf)
        self.firmware.receive(data, self.clock.now())
        return n

    def reset_input_buffer(self) -> None:
        self._check()
        self.firmware.service(self.clock.now())
        self._rx.clear()
        self._clean = True

    def reset_output_buffer(self) -> None:
        self._check()

    @property
    def out_waiting(self) -> int:
        return 0
