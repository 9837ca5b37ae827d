"""Bus cost of the VL6180X driver, measured on the simulated I2C bus.

The real :class:`~handctl.drivers.vl6180x.VL6180XArray` runs on a
:class:`~handctl.sim.i2c.SimI2CBus` of register models; the figures come from the bus's
transaction log. ``handctl bench proximity`` reports :func:`measure_wire_cost`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["measure_wire_cost", "wire_bench_figures", "build_sim_array"]


def build_sim_array(sensors: int = 16, *, seed: int = 0, bus_hz: float = 400_000.0, mux: bool = False,
                    readout: str = "split", period_ms: int = 20, irq: bool = False) -> tuple[Any, Any, list[Any], Any]:
    """A VL6180X array on a simulated bus: ``(array, bus, models, clock)``, unopened.

    Targets sit at seeded distances of 30..150 mm (grey, 17 %). With ``mux`` the sensors
    are at 0x29 behind TCA9548As (8 per multiplexer); otherwise on CE pins at 0x30 + i.
    With ``irq`` each sensor's GPIO1 interrupt line is wired to the driver.
    """
    from handctl.clock import SimClock
    from handctl.drivers.vl6180x import VL6180XArray, VL6180XLayout
    from handctl.sim.i2c.bus import SimI2CBus
    from handctl.sim.i2c.tca9548a import SimTCA9548A
    from handctl.sim.vl6180x.model import SimCEPin, SimInterruptPin, SimVL6180X

    clock = SimClock()
    bus = SimI2CBus(bus_hz, clock=clock)
    rng = np.random.default_rng(seed)
    distances = rng.uniform(30.0, 150.0, sensors)
    models = [SimVL6180X(clock, seed=seed * 1000 + i, distance_mm=float(distances[i])) for i in range(sensors)]
    irq_pins = [SimInterruptPin(m) for m in models] if irq else None
    if mux:
        muxes = tuple(0x70 + j for j in range((sensors + 7) // 8))
        chips = [bus.attach_device(SimTCA9548A(a)) for a in muxes]
        for i, m in enumerate(models):
            chips[i // 8].attach(i % 8, m)  # type: ignore[attr-defined]
        array = VL6180XArray(bus=bus, clock=clock, layout=VL6180XLayout.behind_muxes(sensors, muxes),
                             irq_pins=irq_pins, readout=readout, period_ms=period_ms)
    else:
        for m in models:
            bus.attach(m)
        array = VL6180XArray(bus=bus, clock=clock, pins=[SimCEPin(m) for m in models],
                             layout=VL6180XLayout.addressed(sensors), irq_pins=irq_pins, readout=readout,
                             period_ms=period_ms)
    return array, bus, models, clock


def _continuous(frames: int, **kw: Any) -> dict[str, float]:
    array, bus, _, clock = build_sim_array(**kw)
    with array:
        for _ in range(3):  # warm-up: let every sensor deliver its first sample
            array.read()
        start, t0 = len(bus.log), clock.now()
        valid = 0
        for _ in range(frames):
            valid += int(array.read().valid.sum())
        n = len(bus.log) - start
        return {"wire_us": bus.wire_us(start) / frames, "transactions": n / frames,
                "frame_period_ms": (clock.now() - t0) / frames * 1e3, "valid_fraction": valid / (frames * len(array.info.channels))}


def _single_shot(frames: int, **kw: Any) -> dict[str, float]:
    array, bus, _, clock = build_sim_array(**kw)
    with array:
        drivers = [slot.driver for slot in array._slots]
        for d in drivers:
            d.stop_continuous()
        start, t0 = len(bus.log), clock.now()
        for _ in range(frames):
            for d in drivers:  # one sensor after another, as a single-shot driver must
                d.range_single(timeout=0.2)
        n = len(bus.log) - start
        return {"wire_us": bus.wire_us(start) / frames, "transactions": n / frames,
                "frame_period_ms": (clock.now() - t0) / frames * 1e3}


def measure_wire_cost(seed: int = 0, sensors: int = 16, bus_hz: float = 400_000.0, frames: int = 20) -> dict[str, Any]:
    """Transactions and wire time per frame of ``sensors`` VL6180X at ``bus_hz``.

    :returns: ``wire_us_per_frame`` (continuous, CE addressing, handctl's split readout),
        ``wire_us_per_frame_single_shot`` (same sensors one single shot at a time),
        ``transactions_per_frame``, plus the single-shot transactions, the simulated frame
        periods, the block-readout and multiplexer variants, and the analytic floors.
    """
    from handctl.drivers.vl6180x.buscost import PATTERNS, frame_cost

    common = {"seed": seed, "sensors": sensors, "bus_hz": bus_hz}
    cont = _continuous(frames, **common)
    single = _single_shot(max(2, frames // 4), **common)
    block = _continuous(frames, readout="block", **common)
    muxed = _continuous(frames, mux=True, **common)
    lean = _continuous(frames, readout="lean", **common)
    irq = _continuous(frames, readout="lean", irq=True, **common)
    return {
        "sensors": sensors, "bus_hz": bus_hz, "frames": frames,
        "wire_us_per_frame": cont["wire_us"],
        "transactions_per_frame": cont["transactions"],
        "frame_period_ms": cont["frame_period_ms"],
        "valid_fraction": cont["valid_fraction"],
        "wire_us_per_frame_single_shot": single["wire_us"],
        "transactions_per_frame_single_shot": single["transactions"],
        "frame_period_ms_single_shot": single["frame_period_ms"],
        "wire_us_per_frame_block_readout": block["wire_us"],
        "transactions_per_frame_block_readout": block["transactions"],
        "wire_us_per_frame_mux": muxed["wire_us"],
        "transactions_per_frame_mux": muxed["transactions"],
        "wire_us_per_frame_lean": lean["wire_us"],
        "transactions_per_frame_lean": lean["transactions"],
        "wire_us_per_frame_irq_lean": irq["wire_us"],
        "transactions_per_frame_irq_lean": irq["transactions"],
        "floor_wire_us_per_frame": {name: frame_cost(name, sensors, bus_hz)["wire_us"] for name in PATTERNS},
    }


def wire_bench_figures(seed: int = 0) -> dict[str, float]:
    """The ``handctl bench proximity`` keys for the driver: 16 sensors at 400 kHz.

    Merge into the bench's result with ``result.update(wire_bench_figures(seed))``; every
    key is distinct from the scene's (``sensors``, ``frames`` are not repeated).

    :returns: ``wire_us_per_frame``, ``wire_us_per_frame_single_shot``,
        ``transactions_per_frame``, ``transactions_per_frame_single_shot``,
        ``wire_frame_period_ms``, ``wire_frame_period_ms_single_shot``,
        ``wire_us_per_frame_mux``, ``wire_us_per_frame_irq_lean`` (GPIO1 lines + lean
        readout), ``transactions_per_frame_irq_lean``, ``wire_us_per_frame_floor_adafruit``,
        ``wire_bus_hz``.
    """
    r = measure_wire_cost(seed=seed, sensors=16, bus_hz=400_000.0)
    return {
        "wire_us_per_frame": r["wire_us_per_frame"],
        "wire_us_per_frame_single_shot": r["wire_us_per_frame_single_shot"],
        "transactions_per_frame": r["transactions_per_frame"],
        "transactions_per_frame_single_shot": r["transactions_per_frame_single_shot"],
        "wire_frame_period_ms": r["frame_period_ms"],
        "wire_frame_period_ms_single_shot": r["frame_period_ms_single_shot"],
        "wire_us_per_frame_mux": r["wire_us_per_frame_mux"],
        "wire_us_per_frame_irq_lean": r["wire_us_per_frame_irq_lean"],
        "transactions_per_frame_irq_lean": r["transactions_per_frame_irq_lean"],
        "wire_us_per_frame_floor_adafruit": r["floor_wire_us_per_frame"]["adafruit_single_shot"],
        "wire_bus_hz": r["bus_hz"],
    }
