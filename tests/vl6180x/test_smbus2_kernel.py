"""SMBus2Bus's ioctl blocks as the kernel reads them.

The kernel side here is written from ``linux/i2c.h`` and ``linux/i2c-dev.h``, not from
smbus2 or handctl: ``struct i2c_msg {__u16 addr; __u16 flags; __u16 len; __u8 *buf;}``,
``struct i2c_rdwr_ioctl_data {struct i2c_msg *msgs; __u32 nmsgs;}``, ``I2C_RDWR = 0x0707``,
``I2C_M_RD = 0x0001``. It executes each block on a simulated bus, so the transactions the
driver meant and the ones the kernel would run can be compared one for one.
"""

from __future__ import annotations

import ctypes
import errno
import os

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("smbus2")

from handctl.clock import SimClock
from handctl.drivers.i2c.bus import SMBus2Bus
from handctl.drivers.vl6180x import VL6180X
from handctl.sim.i2c import SimI2CBus
from handctl.sim.vl6180x.model import SimVL6180X

I2C_RDWR = 0x0707
I2C_M_RD = 0x0001


class KMsg(ctypes.Structure):
    _fields_ = [("addr", ctypes.c_uint16), ("flags", ctypes.c_uint16), ("len", ctypes.c_uint16),
                ("buf", ctypes.POINTER(ctypes.c_uint8))]


class KRdwr(ctypes.Structure):
    _fields_ = [("msgs", ctypes.POINTER(KMsg)), ("nmsgs", ctypes.c_uint32)]


class Kernel:
    """``ioctl(fd, I2C_RDWR, block)`` on a bus object with ``write`` / ``write_read``."""

    def __init__(self, target) -> None:
        self.target, self.calls = target, []

    def __call__(self, fd: int, request: int, block) -> int:
        assert request == I2C_RDWR
        data = KRdwr.from_buffer(block)  # the bytes the kernel's copy_from_user sees
        msgs = [data.msgs[i] for i in range(data.nmsgs)]
        self.calls.append([(m.addr, bool(m.flags & I2C_M_RD), m.len) for m in msgs])
        written = bytes(msgs[0].buf[:msgs[0].len])
        assert not msgs[0].flags & I2C_M_RD
        if len(msgs) == 1:
            self.target.write(msgs[0].addr, written)
        else:
            assert len(msgs) == 2 and msgs[1].flags & I2C_M_RD and msgs[1].addr == msgs[0].addr
            answer = self.target.write_read(msgs[0].addr, written, msgs[1].len)
            ctypes.memmove(msgs[1].buf, answer, len(answer))
        return 0


def _sensor_session(bus, clock: SimClock) -> list:
    d = VL6180X(bus, clock=clock)
    d.initialize()
    d.start_continuous(20)
    out = []
    for _ in range(30):
        clock.advance(0.007)
        out.append(d.poll())
    d.stop_continuous()
    return out


def test_a_sensor_session_through_the_ioctl_is_the_same_transactions_as_on_the_bus() -> None:
    def rig():
        clock = SimClock()
        sim = SimI2CBus(400_000, clock=clock)
        sim.attach(SimVL6180X(clock, seed=4, distance_mm=77.0))
        return clock, sim

    clock_a, direct = rig()
    want = _sensor_session(direct, clock_a)
    clock_b, behind = rig()
    kernel = Kernel(behind)
    got = _sensor_session(SMBus2Bus(1, ioctl=kernel), clock_b)
    assert got == want and any(r is not None for r in got)
    assert behind.log == direct.log  # every transaction, byte for byte, and its timing
    assert [(0x29, False, 2), (0x29, True, 1)] in kernel.calls  # index + read: one combined transaction


class Answers:
    """A bus that answers each read with bytes that depend on everything asked and on how
    many calls came before (so a stale buffer shows), and NACKs at 0x55."""

    def __init__(self) -> None:
        self.k = 0
        self.log: list[tuple] = []

    def _next(self, address: int) -> None:
        self.k += 1
        if address == 0x55:
            raise OSError(errno.EREMOTEIO, os.strerror(errno.EREMOTEIO))

    def write(self, address: int, data: bytes) -> None:
        self._next(address)
        self.log.append(("w", address, data))

    def write_read(self, address: int, data: bytes, n: int) -> bytes:
        self._next(address)
        self.log.append(("wr", address, data, n))
        return bytes((self.k * 7 + address + sum(data) + i) % 256 for i in range(n))


_OPS = st.tuples(st.sampled_from([0x29, 0x30, 0x55, 0x70]), st.binary(min_size=1, max_size=4),
                 st.one_of(st.none(), st.integers(0, 6)))


@settings(max_examples=40, deadline=None)
@given(ops=st.lists(st.one_of(_OPS, st.sampled_from([(0x29, b"\x00\x4f", 1), (0x29, b"\x00\x15\x07", None)])),
                    min_size=1, max_size=200),
       cache=st.sampled_from([2, 8, 256]))
def test_kept_transactions_answer_exactly_what_fresh_ones_do(ops, cache) -> None:
    reference, fast = Answers(), Answers()
    bus = SMBus2Bus(1, ioctl=Kernel(fast))
    bus.CACHE_SIZE = cache
    for address, data, n in ops:
        for target in (reference, bus):
            try:
                result = target.write(address, data) if n is None else target.write_read(address, data, n)
            except OSError as exc:
                result = ("nack", exc.errno)
            if target is reference:
                expected = result
        assert result == expected
    assert fast.log == reference.log


def test_a_genuine_smbus2_device_goes_straight_to_the_ioctl(monkeypatch) -> None:
    import fcntl

    import smbus2
    from smbus2 import smbus2 as impl

    clock = SimClock()
    sim = SimI2CBus(400_000, clock=clock)
    sim.attach(SimVL6180X(clock, seed=1, distance_mm=50.0))
    device = impl.SMBus()  # unopened: only its type and fd matter
    device.fd = 1234
    seen_fds = []
    kernel = Kernel(sim)

    def ioctl(fd, request, block):
        seen_fds.append(fd)
        return kernel(fd, request, block)

    monkeypatch.setattr(smbus2, "SMBus", lambda number: device)
    monkeypatch.setattr(fcntl, "ioctl", ioctl)
    monkeypatch.setattr(impl.SMBus, "close", lambda self: None)
    bus = SMBus2Bus(1)
    assert _sensor_session(bus, clock)
    assert set(seen_fds) == {1234} and len(seen_fds) == len(sim.log)
    bus.close()
