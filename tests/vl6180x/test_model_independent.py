"""The register model, read by an independent (Adafruit-style) driver: correct ranges,
timing and every error code, without handctl's driver in the loop."""

from __future__ import annotations

import pytest

from handctl.clock import SimClock
from handctl.sim.i2c import SimI2CBus
from handctl.sim.vl6180x.model import SimVL6180X

from .thirdparty_reader import ThirdPartyVL6180X, TinyI2CDevice


def reader(bus: SimI2CBus, clock: SimClock) -> ThirdPartyVL6180X:
    return ThirdPartyVL6180X(TinyI2CDevice(bus), clock.sleep)


@pytest.mark.parametrize("distance", [10.0, 35.0, 80.0, 120.0, 180.0])
def test_reads_true_distance(clock, bus, model, distance):
    r = reader(bus, clock)
    model.distance_mm = distance
    values = [r.range for _ in range(20)]
    assert r.range_status == 0
    mean = sum(values) / len(values)
    assert abs(mean - distance) < 1.5  # 1 mm noise, 20 samples
    assert max(values) - min(values) <= 8


def test_no_target_reads_255_with_code_7_after_about_57_ms(clock, bus, model):
    r = reader(bus, clock)
    model.distance_mm = None
    r.write8(0x018, 0x01)
    t0 = clock.now()
    while not r.read8(0x04F) & 0x04:
        clock.sleep(0.0001)
    assert 0.055 < clock.now() - t0 < 0.060
    assert r.read8(0x062) == 255
    assert r.range_status == 7


def test_measurement_with_target_takes_about_8_to_12_ms(clock, bus, model):
    r = reader(bus, clock)
    for d in (30.0, 100.0):
        model.distance_mm = d
        r.write8(0x018, 0x01)
        t0 = clock.now()
        while not r.read8(0x04F) & 0x04:
            clock.sleep(0.0001)
        assert 0.0075 <= clock.now() - t0 <= 0.012  # 3.2 ms + convergence + 4.4 ms
        r.write8(0x015, 0x07)


def test_continuous_mode_follows_the_period_and_a_moving_target(clock, bus, model):
    r = reader(bus, clock)
    r.start_continuous(50)
    assert r.continuous_mode_enabled
    seen, times = [], []
    for d in (40.0, 60.0, 90.0):
        model.distance_mm = d
        clock.sleep(0.05)
        r.read_continuous()  # the sample that started before the move
        seen.append(r.read_continuous())
        times.append(clock.now())
    assert [abs(s - d) <= 4 for s, d in zip(seen, (40, 60, 90), strict=True)] == [True] * 3
    r.write8(0x018, 0x01)
    assert not r.continuous_mode_enabled


def _code_after(r: ThirdPartyVL6180X) -> tuple[int, int]:
    value = r.range
    return value, r.range_status


@pytest.mark.parametrize("code", [1, 2, 3, 4, 5])
def test_system_errors(clock, bus, model, code):
    r = reader(bus, clock)
    model.inject_fault(code)
    value, status = _code_after(r)
    assert (value, status) == (255, code)
    model.inject_fault(None)
    assert _code_after(r)[1] == 0


def test_scene_error_codes(clock, bus):
    cases = {}
    # each case: model settings, extra register writes -> expected (code, value)
    def run(name, writes=(), **kw):
        m = SimVL6180X(clock, seed=3, **kw)
        b = SimI2CBus(clock=clock)
        b.attach(m)
        r = ThirdPartyVL6180X(TinyI2CDevice(b), clock.sleep)
        for reg, val in writes:
            r.write8(reg, val)
        cases[name] = _code_after(r)

    run("early", [(0x022, 0x01), (0x023, 0x00)], distance_mm=150.0, reflectance=0.05)  # estimate < 2 Mcps
    run("no_target", distance_mm=None)
    run("ignore", [(0x02D, 0x13), (0x026, 0x10), (0x027, 0x00)], distance_mm=120.0)  # ignore < 32 Mcps
    run("snr", distance_mm=150.0, ambient_mcps=5.0)
    run("raw_underflow", distance_mm=0.0, bias_mm=-6.0, noise_mm=0.0)
    run("raw_overflow", distance_mm=300.0, reflectance=0.9, noise_mm=0.0)
    run("range_underflow", [(0x024, 0xEC)], distance_mm=5.0, noise_mm=0.0)  # offset -20
    run("range_overflow", [(0x024, 0x14)], distance_mm=190.0, reflectance=0.9, noise_mm=0.0)  # offset +20
    assert cases == {
        "early": (255, 6), "no_target": (255, 7), "ignore": (255, 8), "snr": (255, 11),
        "raw_underflow": (0, 12), "raw_overflow": (255, 13), "range_underflow": (0, 14), "range_overflow": (255, 15),
    }


def test_fresh_out_of_reset_and_ce(clock, bus, model):
    r = reader(bus, clock)
    assert r.read8(0x016) == 0
    assert model.private_settings_mismatch() == []
    model.set_ce(False)
    with pytest.raises(OSError) as err:
        r.read8(0x000)
    assert err.value.errno == 121
    model.set_ce(True)
    with pytest.raises(OSError):  # still booting
        r.read8(0x000)
    clock.sleep(0.0011)
    assert r.read8(0x016) == 1  # registers lost: fresh again, at 0x29
    assert model.private_settings_mismatch() != []


def test_address_change_takes_effect_on_the_next_transaction(clock, bus, model):
    r = reader(bus, clock)
    r.write8(0x212, 0x42)
    with pytest.raises(OSError):
        r.read8(0x000)
    r.dev.address = 0x42
    assert r.read8(0x000) == 0xB4
    assert r.range > 0


def test_history_buffer_newest_first(clock, bus, model):
    r = reader(bus, clock)
    r.write8(0x012, 0x01)
    got = []
    for d in (20.0, 40.0, 60.0):
        model.distance_mm = d
        got.append(r.range)
    assert [r.read8(0x052 + i) for i in range(3)] == got[::-1]
    r.write8(0x012, 0x05)  # clear
    assert r.read8(0x052) == 0


def test_result_not_refreshed_until_interrupt_cleared(clock, bus, model):
    r = reader(bus, clock)
    model.distance_mm = 50.0
    r.start_continuous(20)
    while not r.read8(0x04F) & 0x04:
        clock.sleep(0.001)
    first = r.read8(0x062)
    model.distance_mm = 150.0
    clock.sleep(0.1)  # five more measurements, none cleared
    assert r.read8(0x062) == first
    assert model.dropped >= 4
    r.write8(0x015, 0x07)
    assert abs(r.read_continuous() - 150) <= 4


def test_gpio1_interrupt_output_active_low(clock, bus, model):
    r = reader(bus, clock)  # the settings put GPIO1 in interrupt mode, active low
    assert model.gpio1_high
    r.write8(0x018, 0x01)
    clock.sleep(0.02)
    assert not model.gpio1_high
    r.write8(0x015, 0x07)
    assert model.gpio1_high


def test_threshold_interrupt_level_low(clock, bus, model):
    r = reader(bus, clock)
    r.write8(0x014, 0x01)  # level low
    r.write8(0x01A, 50)
    model.distance_mm = 100.0
    r.write8(0x018, 0x01)
    clock.sleep(0.02)
    assert r.read8(0x04F) & 0x07 == 0  # 100 mm is not below 50
    model.distance_mm = 30.0
    r.write8(0x018, 0x01)
    clock.sleep(0.02)
    assert r.read8(0x04F) & 0x07 == 1


def test_scaling_register(clock, bus, model):
    r = reader(bus, clock)
    model.distance_mm = 300.0
    model.reflectance = 0.9
    r.write8(0x096, 0x00)
    r.write8(0x097, 127)  # 2x
    value = r.range
    assert r.range_status == 0 and abs(value * 2 - 300) <= 4


@pytest.mark.parametrize("lux,gain_code", [(100.0, 0x06), (30.0, 0x01), (2000.0, 0x06)])
def test_ambient_light_single_shot(clock, bus, model, lux, gain_code):
    r = reader(bus, clock)
    model.ambient_lux = lux
    t0 = clock.now()
    got = r.read_lux(gain_code)
    assert abs(got - lux) <= max(0.02 * lux, 0.5)
    assert clock.now() - t0 >= 0.101  # integration period (100 + 1) ms


def test_dropped_sample_keeps_the_latched_error_code(clock, bus, model):
    """A result not latched (interrupt still pending) must not rewrite the status of the
    one that is: a no-target 255 would otherwise read as a valid 255 mm range."""
    r = reader(bus, clock)
    model.distance_mm = None
    r.start_continuous(100)
    while not r.read8(0x04F) & 0x04:
        clock.sleep(0.001)
    assert r.range_status == 7
    clock.sleep(0.3)  # three more measurements, none cleared
    assert r.read8(0x062) == 255
    assert r.range_status == 7
    assert model.dropped >= 2  # (the model counts lazily, on the reads above)
