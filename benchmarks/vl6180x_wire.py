"""Bus cost of reading 16 VL6180X sensors at 400 kHz, measured on the simulated bus.

    python benchmarks/vl6180x_wire.py [--sensors 16] [--bus-hz 400000] [--frames 20] [--json]

The real driver (handctl.drivers.vl6180x) runs on SimI2CBus over register models; the
figures come from the bus's transaction log (START/Sr/STOP one clock, a byte nine).
``handctl bench proximity`` reports the 16-sensor figures of the same function.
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
        ("continuous, polled (0x04F, range, clear)", ""),
        ("continuous, GPIO1 interrupt readiness", "_irq"),
        ("previous procedure (0x04D..F, re-poll)", "_old"),
        ("single shot, one sensor after another", "_single_shot"),
        ("behind TCA9548As, polled", "_mux"),
        ("behind TCA9548As, GPIO1", "_mux_irq"),
        ("behind TCA9548As, previous procedure", "_mux_old"),
        ("continuous, block readout 0x04D..0x062", "_block_readout"),
    ]
    print(f"{'approach':<44} {'wire ms':>8} {'transactions':>13} {'frame period ms':>16}")
    for name, k in rows:
        us, n, period = r[f"wire_us_per_frame{k}"], r[f"transactions_per_frame{k}"], r[f"frame_period_ms{k}"]
        print(f"{name:<44} {us / 1e3:>8.2f} {n:>13.0f} {period:>16.1f}")
    print("analytic floors (protocol notes: 10.9 / 5.4 / 3.4 ms):")
    for name, us in r["floor_wire_us_per_frame"].items():
        print(f"  {name:<40} {us / 1e3:>8.2f} ms")


if __name__ == "__main__":
    main()
