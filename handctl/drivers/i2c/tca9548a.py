"""TCA9548A I2C multiplexer: one control byte, bit i connects downstream channel i.

:class:`ChannelSelector` remembers what every multiplexer on the bus has connected and
writes a control byte only when the selection must change, so a group of reads on one
channel costs one select, not two extra transactions per register access (the pattern
of per-access select/deselect wrappers).
"""

from __future__ import annotations

from ...errors import ConfigError
from .bus import I2CBus, is_nack

__all__ = ["ChannelSelector"]

_CONTROL_BYTE = [bytes((value,)) for value in range(256)]  # the one-byte writes, made once


class ChannelSelector:
    """Selects ``(mux address, channel)`` on one bus, with at most one channel connected
    across all multiplexers (sensors behind them may share an address).

    :param bus: the bus the multiplexers sit on.
    :param muxes: their addresses (0x70..0x77).
    """

    def __init__(self, bus: I2CBus, muxes: tuple[int, ...] = ()) -> None:
        for m in muxes:
            if not 0x70 <= m <= 0x77:
                raise ConfigError(f"a TCA9548A sits at 0x70..0x77, got {m:#x}")
        self.bus = bus
        self.muxes = tuple(muxes)
        # None = unknown (after a bus error or at start): the next select writes.
        self._state: dict[int, int | None] = {m: None for m in self.muxes}
        self.writes = 0
        # (mux, channel) when that is connected and every other multiplexer known to have
        # nothing connected: selecting it again writes nothing, so it returns at once
        self._selected: tuple[int, int] | None = None

    def select(self, mux: int, channel: int) -> None:
        """Connect ``channel`` (0..7) of ``mux`` and disconnect everything else.

        :raises OSError: when ``mux`` does not acknowledge (its state is then forgotten); a
            NACK from another multiplexer while disconnecting it is not an error.
        """
        selected = self._selected
        if selected is not None and selected[0] == mux:
            if selected[1] == channel:
                return
            # another channel of the one multiplexer connected, every other one known off:
            # one control byte (what the general case below comes to, without its loops)
            if not 0 <= channel <= 7:
                raise ConfigError(f"TCA9548A channels are 0..7, got {channel}")
            self._write(mux, 1 << channel)
            self._selected = (mux, channel)
            return
        if mux not in self._state:
            raise ConfigError(f"multiplexer {mux:#x} is not one of {[hex(m) for m in self.muxes]}")
        if not 0 <= channel <= 7:
            raise ConfigError(f"TCA9548A channels are 0..7, got {channel}")
        state = self._state
        others_off = True
        for other in self.muxes:
            if other != mux and state[other] != 0:
                self._disconnect(other)
        if state[mux] != 1 << channel:
            self._write(mux, 1 << channel)
        for other in self.muxes:  # (a multiplexer that NACKed twice stays unknown)
            if other != mux and state[other] != 0:
                others_off = False
        if others_off:
            self._selected = (mux, channel)

    def _disconnect(self, mux: int) -> None:
        # A TCA9548A that does not acknowledge is unpowered or held in reset, and then
        # connects none of its channels: it must not blind the sensors behind the other
        # multiplexers. One NACK may also be a glitch on a live one that still connects a
        # channel, so it is asked twice before being taken as off (its state stays
        # unknown, so the next select asks again).
        for _ in range(2):
            try:
                self._write(mux, 0)
                return
            except OSError as exc:
                if not is_nack(exc):
                    raise

    def release(self) -> None:
        """Disconnect every channel of every multiplexer (errors ignored: used on close)."""
        for m in self.muxes:
            try:
                self._write(m, 0)
            except OSError:
                pass

    def forget(self) -> None:
        """Assume nothing about the multiplexers (after an error or a reset)."""
        self._selected = None
        for m in self.muxes:
            self._state[m] = None

    def _write(self, mux: int, value: int) -> None:
        self._selected = None
        self._state[mux] = None
        self.bus.write(mux, _CONTROL_BYTE[value])
        self.writes += 1
        self._state[mux] = value
