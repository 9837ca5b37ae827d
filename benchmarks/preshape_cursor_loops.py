"""Real-time factor (CPU time) of ``demo preshape`` and ``cursor evaluate``'s loops (issue 16 part 6).

Times, with ``time.process_time()`` after one warm-up run in the same process (best of
``--repeats``), ``handctl demo preshape --seed N --rounds 1`` and ``handctl cursor evaluate
--seed N --targets 1 --grasps 1``, and prints simulated seconds (the sum over every
``SimClock`` the run made) over CPU seconds. For the demo it also meters the scene's
rendering and the cascade's decoding, counts the frames the cascade's gate stopped, and, when
the cascade has a gate, runs the demo again with ``CascadeDecoder(gate=False)`` in the same
process as the baseline. Last, the floor no change to the session can go below: drawing one
640 x 480 frame's sensor noise (the scene's single ``standard_normal`` call, per frame, on the
camera's counter-based Philox stream). It imports only what main has too, so the same file
measures both trees in the same conditions::

    PYTHONPATH=/path/to/main python benchmarks/preshape_cursor_loops.py --seed 5
    PYTHONPATH=. python benchmarks/preshape_cursor_loops.py --seed 5 --json

The loops' outputs are compared byte for byte by the tests and by ``--json`` runs of the
commands; nothing here is tuned.
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import time
from collections.abc import Callable
from typing import Any


class _SimTime:
    """Every SimClock made while installed, so a run's simulated seconds can be summed."""

    def __init__(self) -> None:
        from handctl.clock import SimClock

        self.cls, self.original, self.clocks = SimClock, SimClock.__init__, []
        meter = self

        def init(clock: Any, *args: Any, **kwargs: Any) -> None:
            meter.original(clock, *args, **kwargs)
            meter.clocks.append(clock)

        self.cls.__init__ = init  # type: ignore[method-assign]

    def seconds(self) -> float:
        return sum(c.now() for c in self.clocks)

    def close(self) -> None:
        self.cls.__init__ = self.original  # type: ignore[method-assign]


class _Meter:
    """CPU seconds inside ``owner.name`` while installed (and, for the cascade, gated frames)."""

    def __init__(self, owner: Any, name: str) -> None:
        self.owner, self.name, self.original = owner, name, getattr(owner, name)
        self.seconds, self.calls, self.gated = 0.0, 0, 0
        meter = self

        def timed(obj: Any, *args: Any, **kwargs: Any) -> Any:
            t = time.process_time()
            try:
                return meter.original(obj, *args, **kwargs)
            finally:
                meter.seconds += time.process_time() - t
                meter.calls += 1
                meter.gated += bool(getattr(obj, "last_gated", False))

        setattr(owner, name, timed)

    def close(self) -> None:
        setattr(self.owner, self.name, self.original)


def _timed(run: Callable[[], Any], repeats: int) -> tuple[float, float, dict[str, Any]]:
    """(CPU s, simulated s, meters) of the fastest of ``repeats`` runs after one warm-up."""
    from handctl.sim.qr_scene import QRScene
    from handctl.vision.decoders import CascadeDecoder

    run()
    best: tuple[float, float, dict[str, Any]] | None = None
    for _ in range(repeats):
        sim, render, decode = _SimTime(), _Meter(QRScene, "__call__"), _Meter(CascadeDecoder, "decode")
        try:
            t = time.process_time()
            run()
            cpu = time.process_time() - t
        finally:
            for m in (sim, render, decode):
                m.close()
        meters = {"render_cpu_s": render.seconds, "decode_cpu_s": decode.seconds, "frames": decode.calls,
                  "gated_frames": decode.gated}
        if best is None or cpu < best[0]:
            best = (cpu, sim.seconds(), meters)
    assert best is not None
    return best


def _noise_floor_ms(repeats: int = 200) -> float:
    import numpy as np

    from handctl.sim.fakes.base import counter_rng

    best = float("inf")
    for k in range(repeats):
        rng = counter_rng(12345, k)
        t = time.process_time()
        rng.standard_normal((480, 640), dtype=np.float32)
        best = min(best, time.process_time() - t)
    return 1e3 * best


def run(seed: int, repeats: int) -> dict[str, Any]:
    from handctl.cli.cursor import evaluate
    from handctl.cli.demo_preshape import run_demo
    from handctl.vision import decoders

    out: dict[str, Any] = {"seed": seed, "load_average_1min": os.getloadavg()[0]}
    cpu, sim, meters = _timed(lambda: run_demo(seed), repeats)
    out["demo_preshape"] = {"cpu_s": cpu, "sim_s": sim, "realtime_factor": sim / cpu, **meters}
    if "gate" in inspect.signature(decoders.CascadeDecoder).parameters:
        factories = decoders._FACTORIES
        original = factories["cascade"]
        factories["cascade"] = lambda: decoders.CascadeDecoder(gate=False)  # type: ignore[call-arg]
        try:
            cpu0, sim0, meters0 = _timed(lambda: run_demo(seed), repeats)
        finally:
            factories["cascade"] = original
        out["demo_preshape_without_gate"] = {"cpu_s": cpu0, "sim_s": sim0, "realtime_factor": sim0 / cpu0, **meters0}
        out["gate_speedup"] = cpu0 / cpu
    cpu, sim, _ = _timed(lambda: evaluate(seed, targets=1, grasps=1), repeats)
    out["cursor_evaluate"] = {"cpu_s": cpu, "sim_s": sim, "realtime_factor": sim / cpu}
    floor = _noise_floor_ms()
    frames = out["demo_preshape"]["frames"]
    out["noise_draw_ms_per_frame"] = floor
    out["demo_preshape_bound_from_noise_alone"] = out["demo_preshape"]["sim_s"] / (frames * floor / 1e3)
    out["load_average_1min_after"] = os.getloadavg()[0]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=2, help="timed runs after the warm-up; the fastest counts")
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout")
    args = ap.parse_args()
    r = run(args.seed, args.repeats)
    if args.json:
        print(json.dumps(r, sort_keys=True))
        return
    d = r["demo_preshape"]
    print(f"seed {r['seed']}, load average {r['load_average_1min']:.1f} -> {r['load_average_1min_after']:.1f}")
    print(f"demo preshape: {d['sim_s']:.1f} sim s / {d['cpu_s']:.2f} CPU s = {d['realtime_factor']:.1f}x "
          f"(render {d['render_cpu_s']:.2f} s, decode {d['decode_cpu_s']:.2f} s, {d['frames']} frames, "
          f"{d['gated_frames']} gated)")
    if "demo_preshape_without_gate" in r:
        b = r["demo_preshape_without_gate"]
        print(f"  baseline, same run, gate off: {b['cpu_s']:.2f} CPU s = {b['realtime_factor']:.1f}x "
              f"(decode {b['decode_cpu_s']:.2f} s); the gate: {r['gate_speedup']:.2f}x")
    c = r["cursor_evaluate"]
    print(f"cursor evaluate: {c['sim_s']:.1f} sim s / {c['cpu_s']:.3f} CPU s = {c['realtime_factor']:.0f}x")
    print(f"floor: one frame's noise draw {r['noise_draw_ms_per_frame']:.2f} ms CPU; with nothing else, the demo's "
          f"frames would run at most {r['demo_preshape_bound_from_noise_alone']:.0f}x")


if __name__ == "__main__":
    main()
