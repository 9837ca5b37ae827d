"""``SimI2CBus``: an :class:`~handctl.drivers.i2c.I2CBus` over simulated devices.

Devices are found by 7-bit address. Two kinds attach:

* **register models** (``read(register, n) -> bytes``, ``write(register, data)``) with a
  16-bit big-endian register index, as the VL6180X uses: a write phase carries the index
  then optional data; a read phase reads from the index and auto-increments it. A model
  with an ``acks(address) -> bool`` method decides itself whether it answers (its address
  can change, its chip-enable can be low); otherwise it answers at its attach address.
* **byte devices** (``acks``, ``receive(data)``, ``transmit(n)``), such as the TCA9548A
  multiplexer, which also exposes the devices of its enabled channels (``downstream()``).

A transaction nobody acknowledges raises ``OSError(errno.EREMOTEIO)``, as Linux does.
Every transaction is logged with its bytes and its cost in SCL clocks: START, repeated
START and STOP one clock each, every byte (address byte included) nine (eight data bits
plus ACK). With a clock given, the bus lets the wire time pass on it.
"""

from __future__ import annotations

import errno
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from ...clock import Clock
from ...drivers.i2c.bus import transaction_clocks
from ...errors import ConfigError

__all__ = ["SimI2CBus", "I2CTransaction", "RegisterModel", "ByteDevice", "wire_clocks"]


@runtime_checkable
class RegisterModel(Protocol):
    """A device with 16-bit register addresses (auto-increment over multi-byte access)."""

    def read(self, register: int, n: int) -> bytes: ...

    def write(self, register: int, data: bytes) -> None: ...


@runtime_checkable
class ByteDevice(Protocol):
    """A device addressed without a register index (e.g. a multiplexer's control byte)."""

    def acks(self, address: int) -> bool: ...

    def receive(self, data: bytes) -> None: ...

    def transmit(self, n: int) -> bytes: ...


def wire_clocks(n_written: int, n_read: int | None = None) -> int:
    """SCL clocks of one transaction (see :func:`handctl.drivers.i2c.bus.transaction_clocks`)."""
    return transaction_clocks(n_written, n_read)


@dataclass(frozen=True)
class I2CTransaction:
    """One logged bus transaction.

    :ivar kind: ``"write"``, ``"write_read"`` or ``"read"``.
    :ivar address: 7-bit target address.
    :ivar written: bytes after the address byte of the write phase.
    :ivar read: bytes read (empty for a write or a NACK).
    :ivar acked: False when no device acknowledged the address.
    :ivar clocks: SCL clocks spent on the wire (a NACK ends after the address byte).
    :ivar start_s: clock time when the transaction began, s.
    """

    kind: str
    address: int
    written: bytes
    read: bytes
    acked: bool
    clocks: int
    start_s: float

    def wire_us(self, bus_hz: float) -> float:
        """Wire time at ``bus_hz`` SCL frequency, microseconds."""
        return self.clocks / bus_hz * 1e6


class _RegisterPort:
    """Holds a register model's index pointer between phases of a transfer."""

    def __init__(self, model: RegisterModel, address: int) -> None:
        self.model = model
        self.address = address
        self.pointer = 0

    def acks(self, address: int) -> bool:
        acks = getattr(self.model, "acks", None)
        if callable(acks):
            return bool(acks(address))
        return address == self.address

    def receive(self, data: bytes) -> None:
        if len(data) < 2:
            return  # an incomplete index changes nothing
        self.pointer = (data[0] << 8) | data[1]
        if len(data) > 2:
            self.model.write(self.pointer, bytes(data[2:]))
            self.pointer = (self.pointer + len(data) - 2) & 0xFFFF

    def transmit(self, n: int) -> bytes:
        out = bytes(self.model.read(self.pointer, n))
        self.pointer = (self.pointer + n) & 0xFFFF
        return out


class SimI2CBus:
    """A simulated I2C bus with a transaction log.

    :param bus_hz: SCL frequency used for the logged wire time (100 kHz, 400 kHz, 1 MHz...).
    :param clock: when given, each transaction lets its wire time pass on it (``sleep``).
    """

    def __init__(self, bus_hz: float = 400_000.0, *, clock: Clock | None = None) -> None:
        if not bus_hz > 0:
            raise ConfigError(f"bus_hz must be positive, got {bus_hz!r}")
        self.bus_hz = float(bus_hz)
        self.clock = clock
        self._devices: list[ByteDevice | _RegisterPort] = []
        self.log: list[I2CTransaction] = []
        self.logging = True

    # -- wiring ------------------------------------------------------------------------
    def attach(self, model: RegisterModel, address: int = 0x29) -> RegisterModel:
        """Attach a 16-bit-register model (answers at ``address`` unless it has ``acks``)."""
        self._devices.append(_RegisterPort(model, address))
        return model

    def attach_device(self, device: ByteDevice) -> ByteDevice:
        """Attach a byte-addressed device such as :class:`~handctl.sim.i2c.tca9548a.SimTCA9548A`."""
        self._devices.append(device)
        return device

    def _reachable(self, devices: Sequence[ByteDevice | _RegisterPort]) -> Iterator[ByteDevice | _RegisterPort]:
        for dev in devices:
            yield dev
            downstream = getattr(dev, "downstream", None)
            if callable(downstream):
                yield from self._reachable(downstream())

    def _targets(self, address: int) -> list[ByteDevice | _RegisterPort]:
        return [dev for dev in self._reachable(self._devices) if dev.acks(address)]

    # -- the I2CBus protocol -------------------------------------------------------------
    def write(self, address: int, data: bytes) -> None:
        data = bytes(data)
        targets = self._targets(address)
        if not targets:
            self._record("write", address, data, b"", False, wire_clocks(0))
            raise OSError(errno.EREMOTEIO, os.strerror(errno.EREMOTEIO))
        for dev in targets:  # two devices on one address both take a write
            dev.receive(data)
        self._record("write", address, data, b"", True, wire_clocks(len(data)))

    def write_read(self, address: int, data: bytes, n: int) -> bytes:
        data = bytes(data)
        if n < 1:
            raise ConfigError(f"read length must be >= 1, got {n}")
        targets = self._targets(address)
        if not targets:
            self._record("write_read", address, data, b"", False, wire_clocks(0))
            raise OSError(errno.EREMOTEIO, os.strerror(errno.EREMOTEIO))
        for dev in targets:
            dev.receive(data)
        result = bytearray(b"\xff" * n)
        for dev in targets:  # open-drain: devices answering together give the wired AND
            result = bytearray(a & b for a, b in zip(result, dev.transmit(n), strict=True))
        out = bytes(result)
        self._record("write_read", address, data, out, True, wire_clocks(len(data), n))
        return out

    def read(self, address: int, n: int) -> bytes:
        """A plain read transaction ``[S] addr+R n bytes [P]`` (not part of
        :class:`I2CBus`; for drivers that write the index and read in two transactions)."""
        if n < 1:
            raise ConfigError(f"read length must be >= 1, got {n}")
        targets = self._targets(address)
        if not targets:
            self._record("read", address, b"", b"", False, wire_clocks(0))
            raise OSError(errno.EREMOTEIO, os.strerror(errno.EREMOTEIO))
        result = bytearray(b"\xff" * n)
        for dev in targets:
            result = bytearray(a & b for a, b in zip(result, dev.transmit(n), strict=True))
        self._record("read", address, b"", bytes(result), True, transaction_clocks(0, n, read_only=True))
        return bytes(result)

    def _record(self, kind: str, address: int, data: bytes, read: bytes, acked: bool, clocks: int) -> None:
        start = self.clock.now() if self.clock is not None else 0.0
        if self.logging:
            self.log.append(I2CTransaction(kind, address, data, read, acked, clocks, start))
        if self.clock is not None:
            self.clock.sleep(clocks / self.bus_hz)

    # -- measuring -----------------------------------------------------------------------
    def clear_log(self) -> None:
        self.log.clear()

    def wire_clocks(self, since: int = 0) -> int:
        """Total SCL clocks of the transactions logged from index ``since`` on."""
        return sum(t.clocks for t in self.log[since:])

    def wire_us(self, since: int = 0) -> float:
        """Total wire time of the logged transactions from ``since`` on, microseconds."""
        return self.wire_clocks(since) / self.bus_hz * 1e6

    def __repr__(self) -> str:
        return f"SimI2CBus({self.bus_hz:g} Hz, {len(self._devices)} devices, {len(self.log)} transactions)"
