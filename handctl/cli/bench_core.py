"""``handctl bench core``: how fast the fakes run, against real time in the same run."""

from __future__ import annotations

import argparse
import time
from typing import Any

from .common import add_common, emit, positive_int, progress

__all__ = ["register"]


def register(benches: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = benches.add_parser("core", help="frames per second of every fake and the demo's real-time factor")
    add_common(p)
    p.add_argument("--frames", type=positive_int, default=2000, help="frames read per fake")
    p.set_defaults(func=_main)


def run_bench(seed: int, frames: int, show_progress: bool = False) -> dict[str, Any]:
    import handctl
    from handctl.sim import SimWorld

    from .demo_controller import run_demo

    result: dict[str, Any] = {"seed": seed, "frames": frames, "fakes": {}}
    urls = ("sim://emg", "sim://fsr", "sim://proximity", "sim://pose", "sim://camera", "sim://hand")
    for url in progress(urls, len(urls), "bench core: fakes", enabled=show_progress):
        world = SimWorld(seed=seed)
        with handctl.open(url, world=world) as dev:
            start = time.perf_counter()
            for _ in range(frames):
                dev.read()
                if url == "sim://hand":
                    world.advance(0.02)
            wall = time.perf_counter() - start
        sim_s = world.now()
        result["fakes"][url] = {"frames_per_s": frames / wall, "realtime_factor": sim_s / wall if wall > 0 else None}
    start = time.perf_counter()
    run_demo(seed, 20.0)
    wall = time.perf_counter() - start
    # Baseline: a controller on real hardware runs at exactly real time (factor 1).
    result["demo_controller"] = {"sim_s": 20.0, "wall_s": wall, "realtime_factor": 20.0 / wall, "baseline_realtime_factor": 1.0}
    return result


def _text(r: dict[str, Any]) -> str:
    lines = [f"{'fake':<18} {'frames/s':>12} {'x real time':>12}"]
    for url, v in r["fakes"].items():
        lines.append(f"{url:<18} {v['frames_per_s']:>12.0f} {v['realtime_factor'] or 0:>12.1f}")
    d = r["demo_controller"]
    lines.append(f"demo controller: 20 s simulated in {d['wall_s']:.3f} s ({d['realtime_factor']:.0f}x real time; hardware: 1x)")
    return "\n".join(lines)


def _main(args: argparse.Namespace) -> int:
    emit(args, run_bench(args.seed, args.frames, show_progress=not args.json), _text)
    return 0
