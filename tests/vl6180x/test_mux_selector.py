"""ChannelSelector's shortcut (another channel of the connected multiplexer: one control
byte) writes exactly what the general selection wrote, in every state, through NACKs and
``forget()``. The reference is the selector before the shortcut, copied here."""

from __future__ import annotations

import errno
import os

from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.drivers.i2c.bus import is_nack
from handctl.drivers.i2c.tca9548a import _CONTROL_BYTE, ChannelSelector


class ReferenceSelector:
    def __init__(self, bus, muxes):
        self.bus, self.muxes = bus, tuple(muxes)
        self._state = {m: None for m in self.muxes}
        self.writes = 0
        self._selected = None

    def select(self, mux, channel):
        if self._selected == (mux, channel):
            return
        state = self._state
        others_off = True
        for other in self.muxes:
            if other != mux and state[other] != 0:
                self._disconnect(other)
        if state[mux] != 1 << channel:
            self._write(mux, 1 << channel)
        for other in self.muxes:
            if other != mux and state[other] != 0:
                others_off = False
        if others_off:
            self._selected = (mux, channel)

    def _disconnect(self, mux):
        for _ in range(2):
            try:
                self._write(mux, 0)
                return
            except OSError as exc:
                if not is_nack(exc):
                    raise

    def forget(self):
        self._selected = None
        for m in self.muxes:
            self._state[m] = None

    def _write(self, mux, value):
        self._selected = None
        self._state[mux] = None
        self.bus.write(mux, _CONTROL_BYTE[value])
        self.writes += 1
        self._state[mux] = value


class FlakyBus:
    """Logs every write; NACKs the writes whose index is in ``nacks``."""

    def __init__(self, nacks):
        self.nacks, self.log = set(nacks), []

    def write(self, address, data):
        self.log.append((address, bytes(data)))
        if len(self.log) - 1 in self.nacks:
            raise OSError(errno.EREMOTEIO, os.strerror(errno.EREMOTEIO))


@settings(max_examples=200, deadline=None)
@given(ops=st.lists(st.one_of(st.tuples(st.sampled_from([0x70, 0x71]), st.integers(0, 7)), st.just("forget")),
                    min_size=1, max_size=60),
       nacks=st.sets(st.integers(0, 80), max_size=10))
def test_the_shortcut_writes_what_the_general_selection_wrote(ops, nacks) -> None:
    buses = FlakyBus(nacks), FlakyBus(nacks)
    selectors = ReferenceSelector(buses[0], (0x70, 0x71)), ChannelSelector(buses[1], (0x70, 0x71))
    for op in ops:
        outcomes = []
        for sel in selectors:
            try:
                sel.forget() if op == "forget" else sel.select(*op)
                outcomes.append(None)
            except OSError as exc:
                outcomes.append(exc.errno)
        assert outcomes[0] == outcomes[1]
        assert selectors[0]._state == selectors[1]._state and selectors[0]._selected == selectors[1]._selected
    assert buses[0].log == buses[1].log and selectors[0].writes == selectors[1].writes
