"""Model of the TI TCA9548A 1-to-8 I2C multiplexer (datasheet SCPS207).

The control register is one byte with no index: writing ``b`` connects downstream
channel ``i`` for every set bit ``i`` (several at once is allowed), reading returns it.
The address is 0x70 + A2..A0. Power-up and ``reset()`` (the active-low RESET pin)
disconnect every channel. Devices behind a connected channel answer on the main bus.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ...errors import ConfigError

__all__ = ["SimTCA9548A"]


class SimTCA9548A:
    """A TCA9548A with register models or byte devices attached to its channels.

    :param address: 0x70..0x77.
    """

    def __init__(self, address: int = 0x70) -> None:
        if not 0x70 <= address <= 0x77:
            raise ConfigError(f"a TCA9548A sits at 0x70..0x77, got {address:#x}")
        self.address = address
        self.control = 0x00
        self.powered = True
        self._ports: list[list[Any]] = [[] for _ in range(8)]
        self.selects = 0  # control-byte writes, for tests that count channel switches

    def attach(self, channel: int, model: Any, address: int = 0x29) -> Any:
        """Put a 16-bit register model on ``channel`` (0..7), answering at ``address``
        unless it has its own ``acks``."""
        from .bus import _RegisterPort

        self._check(channel)
        self._ports[channel].append(_RegisterPort(model, address))
        return model

    def attach_device(self, channel: int, device: Any) -> Any:
        """Put a byte device (e.g. another multiplexer) on ``channel``."""
        self._check(channel)
        self._ports[channel].append(device)
        return device

    @staticmethod
    def _check(channel: int) -> None:
        if not 0 <= channel <= 7:
            raise ConfigError(f"TCA9548A channels are 0..7, got {channel}")

    def reset(self) -> None:
        """Pulse RESET: every channel disconnected."""
        self.control = 0x00

    # -- ByteDevice ----------------------------------------------------------------------
    def acks(self, address: int) -> bool:
        return self.powered and address == self.address

    def receive(self, data: bytes) -> None:
        if data:
            # Each byte written replaces the control register; the last one stays.
            self.control = data[-1]
            self.selects += 1

    def transmit(self, n: int) -> bytes:
        return bytes([self.control]) * n

    def downstream(self) -> Sequence[Any]:
        if not self.powered:
            return []
        return [dev for ch in range(8) if self.control & (1 << ch) for dev in self._ports[ch]]
