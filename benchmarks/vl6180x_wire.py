"""Bus cost of reading 16 VL6180X sensors at 400 kHz, measured on the simulated bus.

    python benchmarks/vl6180x_wire.py [--sensors 16] [--bus-hz 400000] [--frames 20] [--json]

The real driver (handctl.drivers.vl6180x) runs on SimI2CBus over register models; the
figures come from the bus's transaction log (START/Sr/STOP one clock, a byte nine).
``handctl bench proximity`` reports the same function's three headline keys.
"""

from __future__ import annotations

import argparse
import json

from handctl.cli.experiments.vl6180x_wire import measure_wire_cost


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sensors", type=int, default=16)
    p.add_argument("--bus-hz", type=float, default=400_000.0)
    p.add_argument("--frames", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true")
    a = p.parse_args()
    r = measure_wire_cost(seed=a.seed, sensors=a.sensors, bus_hz=a.bus_hz, frames=a.frames)
    if a.json:
        print(json.dumps(r, sort_keys=True))
        return
    print(f"{a.sensors} VL6180X at {a.bus_hz / 1e3:g} kHz, per frame:")
    rows = [
        ("continuous, CE addressing (split readout)", r["wire_us_per_frame"], r["transactions_per_frame"], r["frame_period_ms"]),
        ("continuous, block readout 0x04D..0x062", r["wire_us_per_frame_block_readout"], r["transactions_per_frame_block_readout"], None),
        ("continuous, behind TCA9548As", r["wire_us_per_frame_mux"], r["transactions_per_frame_mux"], None),
        ("continuous, lean readout", r["wire_us_per_frame_lean"], r["transactions_per_frame_lean"], None),
        ("continuous, lean + GPIO1 interrupt lines", r["wire_us_per_frame_irq_lean"], r["transactions_per_frame_irq_lean"], None),
        ("single shot, one sensor after another", r["wire_us_per_frame_single_shot"], r["transactions_per_frame_single_shot"],
         r["frame_period_ms_single_shot"]),
    ]
    print(f"{'approach':<44} {'wire ms':>8} {'transactions':>13} {'frame period ms':>16}")
    for name, us, n, period in rows:
        print(f"{name:<44} {us / 1e3:>8.2f} {n:>13.0f} {'' if period is None else f'{period:.1f}':>16}")
    print("analytic floors (protocol notes: 10.9 / 5.4 / 3.4 ms):")
    for name, us in r["floor_wire_us_per_frame"].items():
        print(f"  {name:<40} {us / 1e3:>8.2f} ms")


if __name__ == "__main__":
    main()
