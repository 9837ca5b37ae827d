"""handctl's VL6180X driver against the register model through SimI2CBus."""

from __future__ import annotations

import errno

import pytest

from handctl.drivers.vl6180x import VL6180X, RangeStatus
from handctl.drivers.vl6180x.codec import PUBLIC_SETTINGS
from handctl.errors import ConfigError, DeviceError, DeviceNotFoundError, DeviceTimeoutError
from handctl.sim.i2c import SimI2CBus
from handctl.sim.vl6180x.model import SimVL6180X


def test_initialize_loads_st_settings_once(clock, bus, model):
    d = VL6180X(bus, clock=clock)
    assert d.initialize() is True
    assert model.private_settings_mismatch() == []
    assert model.read(0x016, 1) == b"\x00"
    for addr, value in PUBLIC_SETTINGS:
        assert model.read(addr, 1)[0] == value
    n = len(bus.log)
    assert d.initialize() is False  # not fresh: settings are not loaded again
    assert not any(t.written[:2] == b"\x02\x07" for t in bus.log[n:])


def test_an4545_rev2_settings(clock, bus, model):
    VL6180X(bus, clock=clock).initialize("an4545-rev2")
    assert model.read(0x0E3, 2) == b"\x01\x03"
    assert model.private_settings_mismatch() == []
    with pytest.raises(ConfigError):
        VL6180X(bus, clock=clock).initialize("rev9")


def test_wrong_chip_and_absent_chip(clock, bus):
    class Other:
        def read(self, register, n):
            return b"\x42" * n

        def write(self, register, data):
            pass

    bus.attach(Other(), 0x29)
    with pytest.raises(DeviceNotFoundError, match="0x42"):
        VL6180X(bus, clock=clock).identify()
    with pytest.raises(OSError) as err:
        VL6180X(bus, 0x31, clock=clock).identify()
    assert err.value.errno == errno.EREMOTEIO


@pytest.mark.parametrize("distance", [15.0, 60.0, 150.0])
def test_single_shot(clock, bus, model, distance):
    d = VL6180X(bus, clock=clock)
    d.initialize()
    model.distance_mm = distance
    readings = [d.range_single() for _ in range(10)]
    assert all(r.valid and r.status is RangeStatus.VALID for r in readings)
    assert abs(sum(r.distance_mm for r in readings) / 10 - distance) < 2


def test_single_shot_no_target_and_timeout(clock, bus, model):
    d = VL6180X(bus, clock=clock)
    d.initialize()
    model.distance_mm = None
    r = d.range_single()
    assert not r.valid and r.status is RangeStatus.MAX_CONVERGENCE and r.status.no_target
    with pytest.raises(DeviceTimeoutError):
        d.range_single(timeout=0.02)  # the no-target measurement takes ~57 ms


def test_continuous_delivers_one_sample_per_period(clock, bus, model):
    d = VL6180X(bus, clock=clock)
    d.initialize()
    d.start_continuous(30)
    got = []
    end = clock.now() + 0.3
    while clock.now() < end:  # poll about every ms for 0.3 s
        clock.sleep(0.001)
        r = d.poll()
        if r is not None:
            got.append(r.timestamp)
    assert len(got) == 10
    gaps = [b - a for a, b in zip(got, got[1:], strict=False)]
    assert all(abs(g - 0.030) < 0.002 for g in gaps)
    d.stop_continuous()
    clock.sleep(0.1)
    assert d.poll() is None
    with pytest.raises(ConfigError):
        d.start_continuous(30)
        d.range_single()


@pytest.mark.parametrize("code", [1, 4, 5, 7])
def test_continuous_reports_error_codes(clock, bus, model, code):
    d = VL6180X(bus, clock=clock)
    d.initialize()
    if code == 7:
        model.distance_mm = None
    else:
        model.inject_fault(code)
    d.start_continuous(60)
    clock.sleep(0.07)
    r = d.poll()
    assert r is not None and int(r.status) == code and not r.valid
    if code in (1, 4, 5):
        assert r.status.is_system_error and d.status().error_interrupt == 0  # cleared by poll


def test_scaling_extends_the_range(clock, bus, model):
    d = VL6180X(bus, clock=clock)
    d.initialize()
    model.distance_mm, model.reflectance = 350.0, 0.9
    assert d.range_single().status is RangeStatus.RAW_OVERFLOW
    d.set_scaling(2)
    r = d.range_single()
    assert r.valid and abs(r.distance_mm - 350) <= 6
    assert model.read(0x02D, 1)[0] & 1 == 0  # early convergence off above 1x
    d.set_scaling(1)
    assert model.read(0x02D, 1)[0] & 1 == 1
    with pytest.raises(ConfigError):
        d.set_scaling(4)


def test_offset_calibration_removes_a_cover_glass_bias(clock, bus):
    m = bus.attach(SimVL6180X(clock, seed=5, distance_mm=50.0, bias_mm=9.0, reflectance=0.88))
    d = VL6180X(bus, clock=clock)
    d.initialize()
    assert abs(d.range_single().distance_mm - 59) <= 3
    offset = d.calibrate_offset(50.0, samples=20)
    assert offset == pytest.approx(-9.0, abs=1.0)
    m.distance_mm = 120.0
    readings = [d.range_single().distance_mm for _ in range(10)]
    assert abs(sum(readings) / 10 - 120) < 1.5
    m.distance_mm = None
    with pytest.raises(DeviceError):
        d.calibrate_offset(50.0)


def test_set_address(clock, bus, model):
    d = VL6180X(bus, clock=clock)
    d.initialize()
    d.set_address(0x41)
    assert model.address == 0x41
    assert d.range_single().valid
    with pytest.raises(ConfigError):
        d.set_address(0x80)


def test_poll_costs_three_transactions_per_sample_and_one_when_idle(clock, model):
    bus = SimI2CBus(clock=clock)
    bus.attach(model)
    d = VL6180X(bus, clock=clock)
    d.initialize()
    d.start_continuous(20)
    clock.sleep(0.025)
    n = len(bus.log)
    assert d.poll() is not None
    assert [t.kind for t in bus.log[n:]] == ["write_read", "write_read", "write"]
    n = len(bus.log)
    assert d.poll() is None
    assert len(bus.log) - n == 1
