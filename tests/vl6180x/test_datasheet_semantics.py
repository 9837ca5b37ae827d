"""VL6180X register semantics as the datasheet defines them, read from the registers (or
by an Adafruit-style reader), not the way handctl's driver or model reads them.

Sources: ST DocID026171 (datasheet) register descriptions: SYSRANGE__START bit 0
(``sysrange__startstop``) "is auto-cleared in both modes of operation", bit 1 selects
continuous mode; RESULT__INTERRUPT_STATUS_GPIO bits 2:0 = 4 when a new range sample is
ready. ST AN4545 Rev 1, Table 1 (range error codes): valid results 0-200 mm, raw / final
ranging-algorithm overflow (13 / 15, value 255) "typically around 200 mm". ST's VL6180x
API (vl6180x_api.c): ``UpperLimitLookUP = {185, 370, 580}`` mm at 1x / 2x / 3x.
"""

from __future__ import annotations

import pytest

from handctl.cli.experiments.vl6180x_wire import build_sim_array
from handctl.drivers.vl6180x import VL6180X, VL6180XArray
from handctl.drivers.vl6180x.codec import RangeStatus

from .thirdparty_reader import ThirdPartyVL6180X, TinyI2CDevice

SYSRANGE_START, INTERRUPT_STATUS = 0x018, 0x04F


def new_samples_within(model, seconds: float, clock) -> int:
    """Range samples the chip flags (0x04F bits 2:0 == 4) over ``seconds``, clearing each
    (0x015 bit 0) as a host would."""
    seen, end = 0, clock.now() + seconds
    while clock.now() < end:
        if model.read(INTERRUPT_STATUS, 1)[0] & 0x07 == 4:
            seen += 1
            model.write(0x015, b"\x01")
        clock.sleep(0.002)
    return seen


# -- SYSRANGE__START in continuous mode --------------------------------------------------
def test_sysrange_start_reads_0x02_while_ranging_continuously_and_0_after_a_single_shot(clock, bus, model):
    r = ThirdPartyVL6180X(TinyI2CDevice(bus), clock.sleep)
    assert 90 <= r.range <= 110  # a single shot; afterwards the register is all clear
    assert r.read8(SYSRANGE_START) == 0x00
    r.start_continuous(50)
    for _ in range(3):
        r.read_continuous()
        assert r.read8(SYSRANGE_START) == 0x02  # bit 0 auto-cleared, mode bit kept
    assert r.continuous_mode_enabled  # Adafruit's test: SYSRANGE__START > 1


def test_stop_continuous_stops_a_sensor_that_is_ranging(clock, bus, model):
    d = VL6180X(bus, clock=clock)
    d.initialize()
    d.start_continuous(20)
    clock.sleep(0.05)
    assert new_samples_within(model, 0.1, clock) >= 4
    d.stop_continuous()
    assert not d.continuous
    assert new_samples_within(model, 0.2, clock) == 0
    assert model.read(SYSRANGE_START, 1)[0] & 0x02 == 0  # single-shot mode selected


def test_a_single_shot_after_a_stop_measures_now_not_before_the_stop(clock, bus, model):
    """Stopped while a continuous measurement converges on 50 mm, then the target moves:
    the single shot must be a new measurement of the new distance."""
    d = VL6180X(bus, clock=clock)
    d.initialize()
    model.distance_mm = 50.0
    d.start_continuous(100)
    clock.sleep(0.005)  # inside the first measurement's convergence window
    d.stop_continuous()
    model.distance_mm = 120.0
    k = model.measurements
    r = d.range_single()
    assert r.valid and abs(r.distance_mm - 120.0) <= 4
    assert model.measurements == k + 1  # exactly one measurement, the single shot
    assert new_samples_within(model, 0.2, clock) == 0  # and the sensor is idle after it


def test_initialize_stops_a_sensor_left_ranging_by_an_earlier_program(clock, bus, model):
    VL6180X(bus, clock=clock).initialize()
    bus.write(0x29, bytes([0x00, 0x1B, 0x01]))  # another program left it ranging every 20 ms
    bus.write(0x29, bytes([0x00, 0x18, 0x03]))
    clock.sleep(0.05)
    assert new_samples_within(model, 0.1, clock) >= 4
    d = VL6180X(bus, clock=clock)  # a new driver knows nothing of that
    assert d.initialize() is False
    assert new_samples_within(model, 0.2, clock) == 0


def test_close_leaves_no_sensor_ranging():
    array, bus, models, clock = build_sim_array(4, seed=3)
    with array:
        for _ in range(3):
            array.read()
    for m in models:
        assert new_samples_within(m, 0.2, clock) == 0


def test_a_brief_nack_behind_a_mux_recovers_in_two_frames_without_halting_the_sensor():
    array, bus, models, clock = build_sim_array(16, seed=5, mux=True)
    with array:
        for _ in range(4):
            array.read()
        sensor = models[3]
        sensor.acks = lambda address: False  # a glitch: one frame of NACKs
        assert not array.read().valid[3]
        del sensor.acks
        frames = 0
        while not array.read().valid[3]:
            frames += 1
            assert frames < 4, "sensor 3 not back within 4 frames"
        assert frames + 1 <= 2
        k = sensor.measurements
        for _ in range(10):
            f = array.read()
        assert f.valid.all()
        assert sensor.measurements - k >= 9  # still ranging every period: never halted
        assert array.health()["p3"]["recoveries"] == 1


# -- beyond the specified range ------------------------------------------------------------
SCALER = {1: 253, 2: 127, 3: 84}  # RANGE_SCALER (0x096, 16 bit) per scaling factor


@pytest.mark.parametrize("scale,distance,code,value", [
    (1, 195.0, 0, 195), (1, 230.0, 13, 255), (1, 250.0, 13, 255),
    (2, 360.0, 0, 180), (2, 400.0, 13, 255),
    (3, 570.0, 0, 190), (3, 620.0, 13, 255),
])
def test_past_its_range_the_chip_reports_an_overflow_not_a_distance(clock, bus, model, scale, distance, code, value):
    r = ThirdPartyVL6180X(TinyI2CDevice(bus), clock.sleep)
    r.write8(0x096, SCALER[scale] >> 8)
    r.write8(0x097, SCALER[scale] & 0xFF)
    model.distance_mm, model.reflectance, model.noise_mm = distance, 0.88, 0.0  # white card
    got = r.range
    assert (r.range_status, got) == (code, value)


def test_final_range_past_the_limit_after_the_offset_is_a_range_overflow(clock, bus, model):
    r = ThirdPartyVL6180X(TinyI2CDevice(bus), clock.sleep)
    r.write8(0x024, 20)  # +20 mm part-to-part offset
    model.distance_mm, model.reflectance, model.noise_mm = 190.0, 0.88, 0.0
    assert (r.range, r.range_status) == (255, 15)


def test_the_array_reports_the_chip_limit_and_marks_far_targets_invalid(clock, bus, model):
    model.distance_mm, model.reflectance = 230.0, 0.88
    with VL6180XArray(bus=bus, clock=clock) as arr:
        assert arr.info.limits["distance_mm"] == (0.0, 200.0)
        for _ in range(3):
            f = arr.read()
    assert not f.valid[0] and f.status[0] == RangeStatus.RAW_OVERFLOW


# -- continuous-mode timing ------------------------------------------------------------------
def test_a_sample_reflects_the_target_during_its_own_measurement(clock, bus, model):
    """Period 50 ms: the target moves 5 ms before the second measurement starts; the second
    sample must already see it (not the distance frozen when the first one ended)."""
    r = ThirdPartyVL6180X(TinyI2CDevice(bus), clock.sleep)
    model.distance_mm, model.noise_mm = 40.0, 0.0
    t0 = clock.now()
    r.start_continuous(50)
    first = r.read_continuous()  # completes ~9 ms after the start
    clock.sleep(t0 + 0.045 - clock.now())
    model.distance_mm = 100.0
    second = r.read_continuous()
    assert (first, second) == (40, 100)
