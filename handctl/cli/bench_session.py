"""``handctl bench session``: the host-side CPU cost of a whole session.

The drivers run once on the wire-level emulators (the baseline, recorded), then again fed
the recorded wire traffic from memory on a fresh simulated clock, so the figure is what a
real rig's host pays: drivers, features, classifier or controller, per component. CPU is
``time.process_time()`` per second of session time (1.0 = one core); figures vary by
machine and load. Logic: :mod:`handctl.cli.experiments.session_bench`.
"""

from __future__ import annotations

import argparse
from typing import Any

from .common import add_common, emit, positive_float, positive_int

__all__ = ["register"]


def register(benches: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = benches.add_parser("session", help="CPU fraction of one core a whole FMG / proximity session costs the host")
    add_common(p)
    p.add_argument("--seconds", type=positive_float, default=10.0, help="session time measured per session (default 10)")
    p.add_argument("--repeats", type=positive_int, default=3,
                   help="unmetered replays per session, the least CPU reported (default 3)")
    p.set_defaults(func=_main)


def _human(r: dict[str, Any]) -> str:
    lines = []
    for name in ("fmg", "proximity"):
        if f"{name}_session_cpu_fraction" not in r:
            continue
        lines.append(f"{name} session: {100 * r[f'{name}_session_cpu_fraction']:.2f} % of one core "
                     f"(target {100 * r['target_cpu_fraction']:.0f} %); live on the emulators "
                     f"{100 * r[f'{name}_baseline_live_emulated_cpu_fraction']:.2f} % "
                     f"({r[f'{name}_live_over_replay']:.1f}x); replay identical: {r[f'{name}_replay_identical']}")
        for comp, frac in r[f"{name}_session_components"].items():
            lines.append(f"  {comp:28s} {100 * frac:6.2f} %")
        if name == "fmg" and "fmg_band_driver_runs_speedup" in r:
            lines.append(f"  band driver, frames as runs {100 * r['fmg_band_driver_cpu_fraction']:.2f} % vs frame by frame "
                         f"{100 * r['fmg_band_driver_frame_by_frame_cpu_fraction']:.2f} % "
                         f"({r['fmg_band_driver_runs_speedup']:.2f}x); identical: {r['fmg_band_driver_runs_identical']}")
    return "\n".join(lines)


def _main(args: argparse.Namespace) -> int:
    from .experiments.session_bench import run_bench

    emit(args, run_bench(args.seed, args.seconds, repeats=args.repeats, show_progress=not args.json), _human)
    return 0
