"""SimI2CBus routing, NACKs, auto-increment, logging, and the TCA9548A model."""

from __future__ import annotations

import errno

import pytest
from hypothesis import given
from hypothesis import strategies as st

from handctl.drivers.i2c import I2CBus
from handctl.sim.i2c import SimI2CBus
from handctl.sim.i2c.tca9548a import SimTCA9548A


class Regs:
    def __init__(self):
        self.mem = bytearray(0x10000)
        self.writes = []

    def read(self, register, n):
        return bytes(self.mem[register:register + n])

    def write(self, register, data):
        self.writes.append((register, bytes(data)))
        self.mem[register:register + len(data)] = data


def test_is_an_i2cbus_and_routes_by_address():
    bus = SimI2CBus()
    assert isinstance(bus, I2CBus)
    a, b = Regs(), Regs()
    bus.attach(a, 0x29)
    bus.attach(b, 0x30)
    bus.write(0x30, b"\x02\x12\xAB\xCD")
    assert b.writes == [(0x212, b"\xAB\xCD")] and a.writes == []
    assert bus.write_read(0x30, b"\x02\x12", 2) == b"\xAB\xCD"


def test_nack_is_eremoteio_and_logged():
    bus = SimI2CBus()
    with pytest.raises(OSError) as err:
        bus.write_read(0x29, b"\x00\x00", 1)
    assert err.value.errno == errno.EREMOTEIO
    assert [(t.acked, t.clocks) for t in bus.log] == [(False, 11)]


def test_pointer_kept_between_transactions_and_auto_increments():
    bus = SimI2CBus()
    r = Regs()
    r.mem[0x100:0x104] = b"\x01\x02\x03\x04"
    bus.attach(r, 0x29)
    bus.write(0x29, b"\x01\x00")  # index only
    assert bus.read(0x29, 2) == b"\x01\x02"
    assert bus.read(0x29, 2) == b"\x03\x04"


@pytest.mark.parametrize("hz", [100_000, 400_000, 1_000_000])
def test_wire_clocks_and_time(hz):
    bus = SimI2CBus(hz)
    bus.attach(Regs(), 0x29)
    bus.write(0x29, b"\x00\x15\x07")  # S + 4 bytes + P = 38 clocks
    bus.write_read(0x29, b"\x00\x62", 1)  # S + 3 bytes + Sr + 2 bytes + P = 48
    assert [t.clocks for t in bus.log] == [38, 48]
    assert bus.wire_us() == pytest.approx(86 / hz * 1e6)
    assert bus.log[1].read == b"\x00" and bus.log[1].kind == "write_read"


def test_wire_time_passes_on_the_clock(clock):
    bus = SimI2CBus(400_000, clock=clock)
    bus.attach(Regs(), 0x29)
    bus.write(0x29, b"\x00\x15\x07")
    assert clock.now() == pytest.approx(38 / 400_000)
    assert bus.log[0].start_s == 0.0


def test_two_devices_on_one_address_give_the_wired_and():
    bus = SimI2CBus()
    a, b = Regs(), Regs()
    a.mem[0] = 0b1100
    b.mem[0] = 0b1010
    bus.attach(a, 0x29)
    bus.attach(b, 0x29)
    assert bus.write_read(0x29, b"\x00\x00", 1) == bytes([0b1000])


def test_mux_connects_only_selected_channels():
    bus = SimI2CBus()
    mux = bus.attach_device(SimTCA9548A(0x70))
    a, b = Regs(), Regs()
    a.mem[0], b.mem[0] = 0xAA, 0xBB
    mux.attach(0, a)
    mux.attach(5, b)
    with pytest.raises(OSError):
        bus.write_read(0x29, b"\x00\x00", 1)  # nothing connected at power-up
    bus.write(0x70, bytes([1 << 5]))
    assert bus.write_read(0x29, b"\x00\x00", 1) == b"\xBB"
    assert bus.write_read(0x70, b"", 1) == bytes([1 << 5])
    bus.write(0x70, bytes([1]))
    assert bus.write_read(0x29, b"\x00\x00", 1) == b"\xAA"
    mux.reset()
    with pytest.raises(OSError):
        bus.write_read(0x29, b"\x00\x00", 1)
    with pytest.raises(ValueError):
        SimTCA9548A(0x60)


@given(st.lists(st.tuples(st.integers(0, 0xFFF0), st.binary(min_size=0, max_size=12)), max_size=20),
       st.integers(0, 0xFFF0), st.integers(1, 12))
def test_register_port_matches_a_flat_memory(writes, at, n):
    """Any sequence of index(+data) writes, then a combined read, sees exactly what a flat
    byte array with big-endian 16-bit indices and auto-increment would hold."""
    bus = SimI2CBus()
    regs = Regs()
    bus.attach(regs, 0x29)
    ref = bytearray(0x10000)
    for index, data in writes:
        bus.write(0x29, index.to_bytes(2, "big") + data)
        ref[index:index + len(data)] = data
    assert bus.write_read(0x29, at.to_bytes(2, "big"), n) == bytes(ref[at:at + n])
    assert bus.read(0x29, 2) == bytes(ref[at + n:at + n + 2])  # the pointer moved on by n


class _GlitchyMux(SimTCA9548A):
    """A live TCA9548A whose address byte is lost to noise ``glitches`` times."""

    glitches = 0

    def acks(self, address: int) -> bool:
        if address == self.address and self.glitches:
            self.glitches -= 1
            return False
        return super().acks(address)


@pytest.mark.parametrize("glitches, connected_after", [(0, 0x00), (1, 0x00), (2, 0x08)])
def test_selector_disconnects_the_other_multiplexer_despite_one_glitch(glitches, connected_after):
    """Selecting on mux 0x70 must disconnect 0x71 first: a single NACK from a live 0x71 is
    retried (else both channels would share 0x29); one that keeps silent is taken as off
    and does not fail the selection."""
    from handctl.drivers.i2c.tca9548a import ChannelSelector

    bus = SimI2CBus()
    first = bus.attach_device(SimTCA9548A(0x70))
    second = bus.attach_device(_GlitchyMux(0x71))
    selector = ChannelSelector(bus, (0x70, 0x71))
    selector.select(0x71, 3)
    selector.forget()  # as after a sensor failure: nothing known about either mux
    second.glitches = glitches
    selector.select(0x70, 0)
    assert first.control == 0x01
    assert second.control == connected_after
