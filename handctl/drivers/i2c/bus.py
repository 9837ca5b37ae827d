"""I2C transport: the :class:`I2CBus` protocol every I2C driver talks through.

Two operations cover what register-based sensors need:

* ``write(address, data)``: ``[S] addr+W data... [P]``;
* ``write_read(address, data, n)``: ``[S] addr+W data... [Sr] addr+R n bytes [P]``, one
  combined transaction with a repeated START, so no other master can slip in between
  the register index and the read, and Linux needs only one ``ioctl``.

:class:`SMBus2Bus` implements it over Linux i2c-dev with smbus2's ``i2c_rdwr``;
``handctl.sim.i2c.SimI2CBus`` implements it over register models. A NACK surfaces as
``OSError`` with ``errno.EREMOTEIO`` (121), exactly as the kernel reports it.
"""

from __future__ import annotations

import ctypes
import errno
from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

from ...errors import BackendUnavailableError, ConfigError, DeviceError, DeviceNotFoundError

__all__ = ["I2CBus", "SMBus2Bus", "is_nack", "check_address", "transaction_clocks"]


@runtime_checkable
class I2CBus(Protocol):
    """A master on one I2C bus (7-bit addresses)."""

    def write(self, address: int, data: bytes) -> None:
        """Write ``data`` to the device at ``address`` in one transaction.

        :raises OSError: ``errno.EREMOTEIO`` when the device does not acknowledge.
        """
        ...

    def write_read(self, address: int, data: bytes, n: int) -> bytes:
        """Write ``data``, then read ``n`` bytes after a repeated START.

        :raises OSError: ``errno.EREMOTEIO`` when the device does not acknowledge.
        """
        ...


def transaction_clocks(n_written: int, n_read: int | None = None, *, read_only: bool = False) -> int:
    """SCL clocks of one transaction (a floor: bus idle time is not counted).

    START, repeated START and STOP take one clock each, every byte nine (eight bits and
    the acknowledge), the address byte included. ``write(a, n_written bytes)``, or with
    ``n_read`` a combined ``write_read``; ``read_only`` is a plain read of ``n_read`` bytes.
    """
    if read_only:
        if n_read is None:
            raise ConfigError("a read-only transaction needs n_read")
        return 1 + 9 * (1 + n_read) + 1
    clocks = 1 + 9 * (1 + n_written) + 1  # START, address + data, STOP
    if n_read is not None:
        clocks += 1 + 9 * (1 + n_read)  # Sr, address + data
    return clocks


def is_nack(exc: BaseException) -> bool:
    """True when ``exc`` is the kernel's report of a missing acknowledge."""
    return isinstance(exc, OSError) and exc.errno in (errno.EREMOTEIO, errno.ENXIO, errno.EIO)


def check_address(address: int) -> int:
    """Validate a 7-bit address (0x08..0x77, the range not reserved by the I2C spec).

    :raises ConfigError: outside that range.
    """
    if not isinstance(address, int) or isinstance(address, bool) or not 0x08 <= address <= 0x77:
        raise ConfigError(f"I2C address must be a 7-bit address 0x08..0x77, got {address!r}")
    return address


class SMBus2Bus:
    """:class:`I2CBus` over Linux i2c-dev through ``smbus2`` (extra ``i2c``).

    The bus device is opened on first use (constructing does no I/O); ``close()`` releases it.

    Every transaction is one ``I2C_RDWR`` ioctl built from smbus2's message structures
    (``i2c_msg``, ``i2c_rdwr_ioctl_data``, the kernel's ``i2c.h`` / ``i2c-dev.h`` layout).
    A driver polling a sensor repeats the same few transactions (the same address, index
    bytes and length) hundreds of times a second, and building those structures costs more
    than the ioctl itself, so each distinct transaction is built once and kept (at most
    :attr:`CACHE_SIZE` of them; then the cache starts again): a repeated read only copies
    its answer out. Only for a genuine ``smbus2.SMBus``; any other object smbus2's
    ``SMBus`` name stands for (a test's bridge) gets ``i2c_rdwr(*msgs)``, as before. One
    thread at a time per bus (the kept buffers are reused).

    :param bus: bus number (``1`` for ``/dev/i2c-1``) or a device path.
    :param ioctl: stands in for the kernel's ``ioctl(fd, I2C_RDWR, data)`` (a replay, a
        test); with it no bus device is opened and ``fd`` is -1.
    :raises BackendUnavailableError: (on first use) when smbus2 is not installed.
    """

    #: distinct transactions kept built
    CACHE_SIZE = 256

    def __init__(self, bus: int | str, *, ioctl: Callable[[int, int, Any], Any] | None = None) -> None:
        if isinstance(bus, str):
            digits = bus.rsplit("-", 1)[-1]
            if not (bus.startswith("/dev/i2c-") and digits.isdigit()):
                raise ConfigError(f"expected an i2c-dev path like /dev/i2c-1 or a bus number, got {bus!r}")
            bus = int(digits)
        self.bus_number = int(bus)
        self._smbus: Any = None
        self._msg: Any = None
        self._given_ioctl = ioctl
        self._ioctl: Callable[[int, int, Any], Any] | None = None  # set when transactions go straight to ioctl
        self._fd = -1
        self._built: dict[tuple[int, bytes, int], tuple[Any, Any, Any, Any]] = {}

    def _bus(self) -> Any:
        if self._smbus is None:
            try:
                import smbus2
                from smbus2 import smbus2 as impl
            except ImportError as exc:
                raise BackendUnavailableError(
                    "the I2C transport needs smbus2, which is not installed: pip install 'handctl[i2c]'",
                    extra="i2c", name="smbus2") from exc
            self._msg, self._rdwr_data, self._rdwr = smbus2.i2c_msg, impl.i2c_rdwr_ioctl_data, impl.I2C_RDWR
            if self._given_ioctl is not None:
                self._smbus, self._ioctl, self._fd = _NoDevice(), self._given_ioctl, -1
                return self._smbus
            path = f"/dev/i2c-{self.bus_number}"
            try:
                self._smbus = smbus2.SMBus(self.bus_number)
            except FileNotFoundError as exc:
                raise DeviceNotFoundError(
                    f"{path} does not exist: is I2C enabled and the i2c-dev module loaded (`sudo modprobe i2c-dev`)? "
                    "`i2cdetect -l` lists the buses there are") from exc
            except PermissionError as exc:
                raise DeviceError(
                    f"no permission to open {path}: add the user to the 'i2c' group (`sudo usermod -aG i2c $USER`, "
                    "then log in again)") from exc
            except OSError as exc:
                raise DeviceError(f"cannot open {path}: {exc.strerror or exc} (errno {exc.errno}); "
                                  "`i2cdetect -l` lists the buses there are") from exc
            if type(self._smbus) is impl.SMBus:  # what SMBus.i2c_rdwr does, without rebuilding the structures
                import fcntl

                fd = self._smbus.fd
                self._ioctl, self._fd = fcntl.ioctl, (-1 if fd is None else fd)
        return self._smbus

    def _build(self, address: int, data: bytes, n: int) -> tuple[Any, Any, Any, Any]:
        """The ioctl block of one transaction (``n`` < 0: a write only): ``(block, messages,
        read message, view of the read buffer)``; the messages keep the buffers alive."""
        msg = self._msg
        read = msg.read(address, n) if n >= 0 else None
        msgs: tuple[Any, ...] = (msg.write(address, data),) if read is None else (msg.write(address, data), read)
        block = self._rdwr_data.create(*msgs)
        # a view of the read buffer: ``.raw`` copies the answer out (ctypes.string_at costs 20x more)
        view = (ctypes.c_char * n).from_address(ctypes.addressof(read.buf.contents)) if read is not None and n else None
        entry = (block, msgs, read, view)
        built = self._built
        if len(built) >= self.CACHE_SIZE:
            built.clear()
        built[(address, data, n)] = entry
        return entry

    def open(self) -> None:
        """Open the bus device now (otherwise the first transaction does).

        :raises DeviceNotFoundError: no such ``/dev/i2c-N``.
        :raises DeviceError: no permission, or another error opening it.
        :raises BackendUnavailableError: smbus2 is not installed.
        """
        self._bus()

    # write and write_read each spell out the look-up and the ioctl: they run for every
    # register access of every sensor, where one more call level costs what the ioctl does
    def write(self, address: int, data: bytes) -> None:
        if type(data) is not bytes:
            data = bytes(data)
        entry = self._built.get((address, data, -1))
        if entry is None:
            self._bus()
            entry = self._build(address, data, -1)
        if self._ioctl is not None:
            self._ioctl(self._fd, self._rdwr, entry[0])
        else:
            self._smbus.i2c_rdwr(*entry[1])

    def write_read(self, address: int, data: bytes, n: int) -> bytes:
        # both messages in one I2C_RDWR: the kernel joins them with a repeated START
        if type(data) is not bytes:
            data = bytes(data)
        entry = self._built.get((address, data, n))
        if entry is None:
            self._bus()
            entry = self._build(address, data, n)
        if self._ioctl is not None:
            self._ioctl(self._fd, self._rdwr, entry[0])
        else:
            self._smbus.i2c_rdwr(*entry[1])
        view = entry[3]
        return view.raw if view is not None else bytes(entry[2])

    def close(self) -> None:
        """Release the bus device. Idempotent."""
        if self._smbus is not None:
            try:
                self._smbus.close()
            finally:
                self._smbus, self._ioctl, self._fd = None, None, -1
                self._built.clear()

    def __repr__(self) -> str:
        return f"SMBus2Bus({self.bus_number})"


class _NoDevice:
    """The bus device of an :class:`SMBus2Bus` whose ioctl is a stand-in: nothing to close."""

    fd = -1

    def close(self) -> None:
        """Nothing was opened."""
