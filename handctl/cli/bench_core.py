"""``handctl bench core``: how fast the fakes run, against real time in the same run."""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

from .common import add_common, emit, positive_int, progress

__all__ = ["register"]


def register(benches: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = benches.add_parser("core", help="frames per second of every fake and the demo's real-time factor")
    add_common(p)
    p.add_argument("--frames", type=positive_int, default=2000, help="frames read per fake")
    p.add_argument("--repeats", type=positive_int, default=3,
                   help="controller-demo runs on each chain, interleaved; the least CPU is reported (default 3)")
    p.set_defaults(func=_main)


def run_bench(seed: int, frames: int, show_progress: bool = False, repeats: int = 3) -> dict[str, Any]:
    """Every figure ``handctl bench core`` prints (wall and CPU times vary with the machine
    and its load; ``identical_to_baseline`` is the same for a seed).

    :param frames: frames read per fake (>= 1). :param repeats: controller-demo runs per
        chain (>= 1). :param show_progress: progress bars on a terminal.
    """
    import handctl
    from handctl.sim import SimWorld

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
    result["demo_controller"] = _demo_figures(seed, show_progress, repeats=repeats)
    return result


def _demo_figures(seed: int, show_progress: bool, sim_s: float = 20.0, repeats: int = 3) -> dict[str, Any]:
    """The controller demo on the library's classes and on the reference chain
    (:mod:`handctl.cli.experiments.core_reference`), interleaved in this process; the
    best of ``repeats`` runs each (the least disturbed by other jobs on the machine)."""
    from .demo_controller import run_demo

    cpu: dict[bool, list[float]] = {False: [], True: []}
    wall: dict[bool, list[float]] = {False: [], True: []}
    outputs: dict[bool, str] = {}
    runs = [ref for _ in range(repeats) for ref in (False, True)]
    for ref in progress(runs, len(runs), "bench core: controller demo", enabled=show_progress):
        w0, c0 = time.perf_counter(), time.process_time()
        summary = run_demo(seed, sim_s, reference=ref)
        cpu[ref].append(time.process_time() - c0)
        wall[ref].append(time.perf_counter() - w0)
        outputs[ref] = json.dumps(summary, sort_keys=True)
    fast_cpu, ref_cpu = min(cpu[False]), min(cpu[True])
    fast_wall, ref_wall = min(wall[False]), min(wall[True])
    return {
        "sim_s": sim_s,
        "wall_s": fast_wall,
        "realtime_factor": sim_s / fast_wall,
        # baseline: the same demo on the straightforward fakes, envelope and trigger (same run)
        "baseline_realtime_factor": sim_s / ref_wall,
        "baseline": "the same demo on core_reference's EMG fake, hand fake, envelope and trigger",
        "cpu_s": fast_cpu,
        "realtime_factor_cpu": sim_s / fast_cpu,
        "baseline_cpu_s": ref_cpu,
        "baseline_realtime_factor_cpu": sim_s / ref_cpu,
        "speedup_cpu": ref_cpu / fast_cpu,
        "identical_to_baseline": outputs[False] == outputs[True],
        "goal_realtime_factor": 100.0,
        "hardware_realtime_factor": 1.0,
        "repeats": repeats,
    }


def _text(r: dict[str, Any]) -> str:
    lines = [f"{'fake':<18} {'frames/s':>12} {'x real time':>12}"]
    for url, v in r["fakes"].items():
        lines.append(f"{url:<18} {v['frames_per_s']:>12.0f} {v['realtime_factor'] or 0:>12.1f}")
    d = r["demo_controller"]
    lines.append(f"demo controller: {d['sim_s']:g} s simulated in {d['cpu_s']:.3f} s of CPU: "
                 f"{d['realtime_factor_cpu']:.0f}x real time (goal {d['goal_realtime_factor']:.0f}x; wall "
                 f"{d['realtime_factor']:.0f}x)")
    lines.append(f"  baseline, reference chain in the same run: {d['baseline_realtime_factor_cpu']:.0f}x; "
                 f"speed-up {d['speedup_cpu']:.2f}x; outputs identical: {d['identical_to_baseline']}")
    return "\n".join(lines)


def _main(args: argparse.Namespace) -> int:
    emit(args, run_bench(args.seed, args.frames, show_progress=not args.json, repeats=args.repeats), _text)
    return 0
