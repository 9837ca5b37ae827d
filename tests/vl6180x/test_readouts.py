"""The three readouts (split, block, lean) and GPIO1 interrupt lines agree on values and
every error code; they differ only in what they cost on the wire."""

from __future__ import annotations

import pytest

from handctl.cli.experiments.vl6180x_wire import build_sim_array
from handctl.clock import SimClock
from handctl.drivers.vl6180x import VL6180XArray, VL6180XLayout
from handctl.drivers.vl6180x.layout import SensorSlot
from handctl.errors import ConfigError
from handctl.sim.i2c import SimI2CBus
from handctl.sim.vl6180x.model import SimInterruptPin, SimVL6180X

SCENARIOS = {  # name -> (model options, fault, expected status)
    "valid": ({"distance_mm": 90.0}, None, 0),
    "valid_195": ({"distance_mm": 195.0, "reflectance": 0.9, "noise_mm": 0.0}, None, 0),
    "pll": ({"distance_mm": 90.0}, 4, 4),
    "vcsel": ({"distance_mm": 90.0}, 1, 1),
    "no_target": ({"distance_mm": None}, None, 7),
    "raw_underflow": ({"distance_mm": 0.0, "bias_mm": -6.0, "noise_mm": 0.0}, None, 12),
    "raw_overflow": ({"distance_mm": 300.0, "reflectance": 0.9, "noise_mm": 0.0}, None, 13),
    "range_underflow": ({"distance_mm": 5.0, "noise_mm": 0.0, "nvm_offset": -20}, None, 14),
    # AN4545 Table 1: valid results are 0-200 mm; past that, overflow (13 raw, 15 after the offset)
    "range_overflow": ({"distance_mm": 190.0, "reflectance": 0.9, "noise_mm": 0.0, "nvm_offset": 20}, None, 15),
}


@pytest.mark.parametrize("irq", [False, True])
@pytest.mark.parametrize("readout", ["split", "block", "lean"])
@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_every_readout_reports_the_same_status(readout, irq, scenario):
    options, fault, want = SCENARIOS[scenario]
    clock = SimClock()
    bus = SimI2CBus(clock=clock)
    model = bus.attach(SimVL6180X(clock, seed=2, **options))
    model.inject_fault(fault)
    pins = [SimInterruptPin(model)] if irq else None
    with VL6180XArray(bus=bus, clock=clock, readout=readout, irq_pins=pins, period_ms=60) as arr:
        for _ in range(4):
            f = arr.read()
    assert int(f.status[0]) == want
    assert bool(f.valid[0]) == (want == 0)
    if want == 0:
        assert abs(f.distance_mm[0] - options["distance_mm"]) < 5


@pytest.mark.parametrize("readout,irq,transactions", [("split", False, 48), ("lean", False, 48), ("lean", True, 32),
                                                       ("split", True, 48)])
def test_transactions_per_frame_by_readout(readout, irq, transactions):
    array, bus, models, clock = build_sim_array(16, seed=3, readout=readout, irq=irq)
    with array:
        for _ in range(3):
            array.read()
        n = len(bus.log)
        d0 = sum(m.dropped for m in models)
        for _ in range(20):
            f = array.read()
        assert (len(bus.log) - n) / 20 == pytest.approx(transactions, abs=1.5)
        assert sum(m.dropped for m in models) == d0
    assert f.valid.all()


@pytest.mark.parametrize("irq", [False, True])
def test_idle_interrupt_line_costs_no_transaction(irq):
    """No target: a sample every ~60 ms, frames every 20 ms. With the GPIO1 lines only the
    frames with a sample cost anything (range, error code, clear)."""
    array, bus, models, clock = build_sim_array(4, seed=1, readout="lean", irq=irq)
    for m in models:
        m.distance_mm = None
    with array:
        for _ in range(6):
            array.read()
        n, k0 = len(bus.log), sum(m.measurements for m in models)
        for _ in range(30):
            f = array.read()
        samples = sum(m.measurements for m in models) - k0
        used = len(bus.log) - n
    assert list(f.status) == [7, 7, 7, 7]
    if irq:
        assert used == 3 * samples
    else:
        assert used == 3 * samples + 4 * 30  # every frame polls every sensor once (0x04F)


def test_irq_pins_must_match_the_layout(clock, bus):
    layout = VL6180XLayout(sensors=[SensorSlot(name="a"), SensorSlot(name="b", address=0x30)])
    with pytest.raises(ConfigError, match="irq_pins"):
        VL6180XArray(bus=bus, clock=clock, layout=layout, irq_pins=[SimInterruptPin(SimVL6180X(clock))])


class _FlakyInterruptPin(SimInterruptPin):
    """An interrupt pin whose GPIO library fails for a while (as RPi.GPIO raises RuntimeError)."""

    failing = False

    def is_high(self) -> bool:
        if self.failing:
            raise RuntimeError("GPIO channel is not set up")
        return super().is_high()


def test_a_failing_gpio_pin_marks_only_its_sensor_invalid():
    array, bus, models, clock = build_sim_array(4, seed=5, readout="lean", irq=True)
    flaky = _FlakyInterruptPin(models[0])
    array._irq_for[0] = flaky  # wire sensor 0's GPIO1 through the flaky GPIO library
    with array:
        for _ in range(3):
            array.read()
        flaky.failing = True
        frame = array.read()  # must not raise
        assert not frame.valid[0] and frame.valid[1:].all()
        flaky.failing = False
        for _ in range(20):
            frame = array.read()
        assert frame.valid.all()  # the sensor is retried and comes back
