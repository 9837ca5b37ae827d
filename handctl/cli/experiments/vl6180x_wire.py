"""Bus cost of the VL6180X driver, measured on the simulated I2C bus.

The real :class:`~handctl.drivers.vl6180x.VL6180XArray` runs on a
:class:`~handctl.sim.i2c.SimI2CBus` of register models; the figures come from the bus's
transaction log. ``handctl bench proximity`` reports :func:`wire_bench_figures`.

Every procedure is measured through calls a user makes, in the same run:

* ``lean`` (the driver's default): ``array.read()``, each sensor visited once per frame
  (RESULT__INTERRUPT_STATUS_GPIO, then range + clear when it has a sample);
* ``irq``: the same with each sensor's GPIO1 interrupt line given as ``irq_pins``;
* ``old``: the procedure the driver used before (three status bytes 0x04D..0x04F per
  sensor, range, clear, and a second status read at the end of the frame for each sensor
  that had nothing new), run with the sensors' public ``poll_status_block()``;
* ``single shot``: ``s.stop_continuous()`` then ``s.range_single()`` for each of
  ``array.sensors`` in turn, as a single-shot user would.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["measure_wire_cost", "wire_bench_figures", "build_sim_array"]


def build_sim_array(sensors: int = 16, *, seed: int = 0, bus_hz: float = 400_000.0, mux: bool = False,
                    readout: str = "lean", period_ms: int = 20, irq: bool = False) -> tuple[Any, Any, list[Any], Any]:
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


def _per_frame(bus: Any, models: list[Any], start: int, t0: float, clock: Any, frames: int,
               dropped0: int) -> dict[str, float]:
    return {"wire_us": bus.wire_us(start) / frames, "transactions": (len(bus.log) - start) / frames,
            "frame_period_ms": (clock.now() - t0) / frames * 1e3,
            "dropped_per_frame": (sum(m.dropped for m in models) - dropped0) / frames}


def _continuous(frames: int, **kw: Any) -> dict[str, float]:
    array, bus, models, clock = build_sim_array(**kw)
    with array:
        for _ in range(3):  # warm-up: let every sensor deliver its first sample
            array.read()
        start, t0, d0 = len(bus.log), clock.now(), sum(m.dropped for m in models)
        valid = 0
        for _ in range(frames):
            valid += int(array.read().valid.sum())
        out = _per_frame(bus, models, start, t0, clock, frames, d0)
        out["valid_fraction"] = valid / (frames * len(array.info.channels))
        return out


def _old_procedure(frames: int, **kw: Any) -> dict[str, float]:
    """The frame procedure before the lean readout, through the sensors' public calls."""
    array, bus, models, clock = build_sim_array(**kw)
    with array:
        sensors = array.sensors
        period = array.period_s
        due = clock.now()

        def frame() -> None:
            nonlocal due
            due += period
            clock.sleep(max(due - clock.now(), 0.0))
            late = [s for s in sensors if s.poll_status_block() is None]
            for s in late:  # asked again at the end of the frame
                s.poll_status_block()

        for _ in range(3):
            frame()
        start, t0, d0 = len(bus.log), clock.now(), sum(m.dropped for m in models)
        for _ in range(frames):
            frame()
        return _per_frame(bus, models, start, t0, clock, frames, d0)


def _single_shot(frames: int, **kw: Any) -> dict[str, float]:
    array, bus, models, clock = build_sim_array(**kw)
    with array:
        sensors = array.sensors
        for s in sensors:
            s.stop_continuous()
        start, t0, d0 = len(bus.log), clock.now(), sum(m.dropped for m in models)
        valid = 0
        for _ in range(frames):
            for s in sensors:  # one sensor after another, as a single-shot driver must
                valid += int(s.range_single(timeout=0.2).valid)
        out = _per_frame(bus, models, start, t0, clock, frames, d0)
        out["valid_fraction"] = valid / (frames * len(sensors))
        return out


def measure_wire_cost(seed: int = 0, sensors: int = 16, bus_hz: float = 400_000.0, frames: int = 20) -> dict[str, Any]:
    """Transactions and wire time per frame of ``sensors`` VL6180X at ``bus_hz``, for each
    procedure (see the module docstring), CE addressing unless the key says ``mux``.

    :returns: for each procedure ``wire_us_per_frame*``, ``transactions_per_frame*``,
        ``frame_period_ms*``, ``dropped_per_frame*`` (samples the chips completed that no
        frame read), plus the multiplexer and block-readout variants and the analytic floors.
    """
    from handctl.drivers.vl6180x.buscost import PATTERNS, frame_cost

    common = {"seed": seed, "sensors": sensors, "bus_hz": bus_hz}
    procedures = {
        "": _continuous(frames, **common),
        "_irq": _continuous(frames, irq=True, **common),
        "_old": _old_procedure(frames, **common),
        "_single_shot": _single_shot(max(2, frames // 4), **common),
        "_mux": _continuous(frames, mux=True, **common),
        "_mux_irq": _continuous(frames, mux=True, irq=True, **common),
        "_mux_old": _old_procedure(frames, mux=True, **common),
        "_block_readout": _continuous(frames, readout="block", **common),
    }
    out: dict[str, Any] = {"sensors": sensors, "bus_hz": bus_hz, "frames": frames}
    for suffix, r in procedures.items():
        out[f"wire_us_per_frame{suffix}"] = r["wire_us"]
        out[f"transactions_per_frame{suffix}"] = r["transactions"]
        out[f"frame_period_ms{suffix}"] = r["frame_period_ms"]
        out[f"dropped_per_frame{suffix}"] = r["dropped_per_frame"]
    out["valid_fraction"] = procedures[""]["valid_fraction"]
    out["floor_wire_us_per_frame"] = {name: frame_cost(name, sensors, bus_hz)["wire_us"] for name in PATTERNS}
    return out


#: the issue-11 targets for 16 sensors at 400 kHz (protocol notes' floors + margin)
TARGET_WIRE_US_POLLED = 5400.0
TARGET_WIRE_US_IRQ = 3700.0


def wire_bench_figures(seed: int = 0) -> dict[str, float]:
    """The ``handctl bench proximity`` keys for the driver: 16 sensors at 400 kHz, CE
    addressing, every figure measured in this call.

    Merge into the bench's result with ``result.update(wire_bench_figures(seed))``; every
    key is distinct from the scene's.

    :returns: ``wire_us_per_frame`` (polled, the default) and ``wire_us_per_frame_irq``
        (GPIO1 readiness) with their targets, ``wire_us_per_frame_old`` (the previous
        procedure) and ``wire_us_per_frame_single_shot``, the ratios of old and single shot
        to the new figures, transactions, simulated frame periods, samples dropped per
        frame, the multiplexer variants, ``wire_us_per_frame_floor_adafruit``, ``wire_bus_hz``.
    """
    r = measure_wire_cost(seed=seed, sensors=16, bus_hz=400_000.0)
    keys = [f"{stem}{suffix}" for suffix in ("", "_irq", "_old", "_single_shot", "_mux", "_mux_irq", "_mux_old")
            for stem in ("wire_us_per_frame", "transactions_per_frame", "dropped_per_frame")]
    out = {k: float(r[k]) for k in keys}
    out.update({
        "wire_frame_period_ms": r["frame_period_ms"],
        "wire_frame_period_ms_single_shot": r["frame_period_ms_single_shot"],
        "wire_target_us_per_frame": TARGET_WIRE_US_POLLED,
        "wire_target_us_per_frame_irq": TARGET_WIRE_US_IRQ,
        "wire_ratio_old_to_new": r["wire_us_per_frame_old"] / r["wire_us_per_frame"],
        "wire_ratio_old_to_irq": r["wire_us_per_frame_old"] / r["wire_us_per_frame_irq"],
        "wire_ratio_single_shot_to_new": r["wire_us_per_frame_single_shot"] / r["wire_us_per_frame"],
        "wire_us_per_frame_floor_adafruit": r["floor_wire_us_per_frame"]["adafruit_single_shot"],
        "wire_bus_hz": r["bus_hz"],
    })
    return out
