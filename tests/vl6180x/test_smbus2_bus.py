"""SMBus2Bus with smbus2's real i2c_msg objects; only SMBus (the ioctl) is replaced by a
bridge to the simulated bus, so the message pairing and buffers are smbus2's own."""

from __future__ import annotations

import ctypes
import errno

import pytest

smbus2 = pytest.importorskip("smbus2")

from handctl.drivers.i2c.bus import I2CBus, SMBus2Bus  # noqa: E402
from handctl.drivers.vl6180x import VL6180X  # noqa: E402
from handctl.errors import ConfigError, DeviceNotFoundError  # noqa: E402

I2C_M_RD = 0x0001


class BridgeSMBus:
    """Stands in for smbus2.SMBus: executes i2c_rdwr message lists on a SimI2CBus."""

    instances: list[BridgeSMBus] = []
    sim = None

    def __init__(self, bus):
        if bus != 1:
            raise FileNotFoundError(2, "No such file or directory", f"/dev/i2c-{bus}")
        self.calls, self.closed = [], False
        BridgeSMBus.instances.append(self)

    def i2c_rdwr(self, *msgs):
        self.calls.append([(m.addr, bool(m.flags & I2C_M_RD), m.len) for m in msgs])
        if len(msgs) == 1 and not msgs[0].flags & I2C_M_RD:
            self.sim.write(msgs[0].addr, bytes(msgs[0]))
        elif len(msgs) == 2 and msgs[1].flags & I2C_M_RD:
            data = self.sim.write_read(msgs[0].addr, bytes(msgs[0]), msgs[1].len)
            ctypes.memmove(msgs[1].buf, data, len(data))
        else:
            raise AssertionError(f"unexpected message list {self.calls[-1]}")

    def close(self):
        self.closed = True


@pytest.fixture
def smbus(monkeypatch, bus):
    BridgeSMBus.instances = []
    BridgeSMBus.sim = bus
    monkeypatch.setattr(smbus2, "SMBus", BridgeSMBus)
    return BridgeSMBus


def test_reads_are_one_combined_transaction(smbus, clock, model):
    real = SMBus2Bus("/dev/i2c-1")
    assert isinstance(real, I2CBus) and smbus.instances == []  # constructing does no I/O
    d = VL6180X(real, clock=clock)
    d.initialize()
    model.distance_mm = 42.0
    r = d.range_single()
    assert r.valid and abs(r.distance_mm - 42) <= 4
    calls = smbus.instances[0].calls
    assert [(0x29, False, 2), (0x29, True, 1)] in calls  # index write + read, one ioctl
    real.close()
    real.close()
    assert smbus.instances[0].closed


def test_nack_surfaces_as_eremoteio(smbus, clock, model):
    real = SMBus2Bus(1)
    with pytest.raises(OSError) as err:
        real.write_read(0x31, b"\x00\x00", 1)
    assert err.value.errno == errno.EREMOTEIO


def test_missing_bus_and_bad_path(smbus):
    with pytest.raises(DeviceNotFoundError, match="/dev/i2c-7"):
        SMBus2Bus(7).write(0x29, b"\x00")
    with pytest.raises(ConfigError):
        SMBus2Bus("/dev/ttyUSB0")


def test_array_opens_its_own_bus_from_the_url_and_closes_it(smbus, clock, model):
    import handctl

    model.distance_mm = 64.0
    with handctl.open_proximity("vl6180x+i2c:///dev/i2c-1?sensors=1", clock=clock) as prox:
        prox.read()
        frame = prox.read()
    assert frame.valid[0] and abs(frame.distance_mm[0] - 64) <= 4
    assert smbus.instances[0].closed


def test_open_on_a_missing_bus_names_it_chains_the_cause_and_hints(smbus, clock):
    import handctl

    with pytest.raises(DeviceNotFoundError) as info:
        handctl.open_proximity("vl6180x+i2c:///dev/i2c-9?sensors=1", clock=clock)
    message = str(info.value)
    assert "/dev/i2c-9 does not exist" in message and "i2cdetect -l" in message and "\n" not in message
    assert isinstance(info.value.__cause__, FileNotFoundError)
    assert "none of the" not in message  # the bus error itself, not "no sensor answered"


def test_open_with_no_sensor_puts_the_bus_error_in_the_exception_and_releases_the_bus(smbus, clock):
    import handctl

    with pytest.raises(DeviceNotFoundError) as info:
        handctl.open_proximity("vl6180x+i2c:///dev/i2c-1?sensors=1", clock=clock)  # nothing attached
    message = str(info.value)
    assert "\n" not in message
    assert "Remote I/O error, errno 121 (no acknowledge)" in message and message.count("121") == 1
    assert "i2cdetect -y 1" in message and "p0 at 0x29" in message
    assert isinstance(info.value.__cause__, OSError) and info.value.__cause__.errno == errno.EREMOTEIO
    assert smbus.instances and all(i.closed for i in smbus.instances)


def test_a_failure_anywhere_in_open_releases_the_bus(smbus, clock, model):
    """A CE pin that raises (a GPIO library's RuntimeError) before any sensor is reached."""
    import handctl
    from handctl.drivers.vl6180x import VL6180XLayout

    class BrokenPin:
        def set(self, high):
            raise RuntimeError("GPIO busy")

    with pytest.raises(RuntimeError):  # open_proximity opens the device
        handctl.open_proximity("vl6180x+i2c:///dev/i2c-1", clock=clock, layout=VL6180XLayout.addressed(2),
                               pins=[BrokenPin(), BrokenPin()])
    assert smbus.instances and all(i.closed for i in smbus.instances)
