"""``handctl cursor evaluate``: seed 002's single-site sEMG cursor on a simulated subject.

Per grasp (the seed's Table I columns) the time, inputs, time-outs and mistaken
selections, with success; then cued target trials for the selection time and accuracy per
target (the seed's comparison of its 2-D paradigm with the 1-D scanning one). The seed's
figures are printed next to ours. The logic lives in
:mod:`handctl.cli.experiments.cursor_trials`.
"""

from __future__ import annotations

import argparse
from typing import Any

from .common import add_common, emit, positive_int, progress

__all__ = ["register", "evaluate"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    parser = sub.add_parser("cursor", help="single-site sEMG band-power cursor and its grasp pipeline (seed 002)")
    inner = parser.add_subparsers(dest="cursor", metavar="ACTION", required=True)
    p = inner.add_parser("evaluate", help="Table I grasps and per-target selection on a simulated subject")
    add_common(p)
    p.add_argument("--paradigm", choices=["four-target", "scanning"], default="four-target")
    p.add_argument("--grasps", type=positive_int, default=3, help="grasp attempts, cycling the seed's three (default 3)")
    p.add_argument("--targets", type=positive_int, default=6, help="cued trials per target (default 6)")
    p.add_argument("--mains", type=float, choices=[50.0, 60.0], default=60.0, help="mains frequency, Hz (default 60)")
    p.add_argument("--skill", type=float, default=1.0, help="simulated user skill (default 1; higher is better)")
    p.set_defaults(func=_main)


def evaluate(seed: int, paradigm: str = "four-target", grasps: int = 3, targets: int = 6, *, mains_hz: float = 60.0,
             skill: float = 1.0, show_progress: bool = False) -> dict[str, Any]:
    """Run the evaluation; returns the JSON-ready result."""
    import numpy as np

    import handctl

    from .experiments.cursor_trials import SEED_PRIOR_WORK, SEED_TABLE_I, TASKS, build_session, run_grasp, run_targets
    from .experiments.cursor_user import UserSkill

    user = UserSkill(skill=skill)
    session = build_session(seed, paradigm, skill=user, mains_hz=mains_hz)
    rows = []
    with handctl.open_hand("sim://hand", world=session.world) as hand:
        for i in progress(range(grasps), grasps, "grasps", enabled=show_progress):
            rows.append(run_grasp(session, TASKS[i % len(TASKS)], hand=hand))
    target_session = build_session(seed + 1_000_003, paradigm, skill=user, mains_hz=mains_hz)
    tgt = run_targets(target_session, targets)
    times = [r["time_s"] for r in rows]
    return {
        "paradigm": paradigm, "seed": seed, "mains_hz": mains_hz,
        "gains_v2": [session.gains.g1_v2, session.gains.g2_v2],
        "grasps": rows,
        "summary": {"mean_time_s": float(np.mean(times)), "inputs": int(sum(r["inputs"] for r in rows)),
                    "timeouts": int(sum(r["timeouts"] for r in rows)),
                    "mistaken_selections": int(sum(r["mistaken_selections"] for r in rows)),
                    "success_rate": float(np.mean([r["success"] for r in rows]))},
        "selection_time_s": tgt["selection_time_s"], "accuracy": tgt["accuracy"],
        "target_trials": {"per_target": targets, "timeouts": tgt["timeouts"]},
        "seed_paper": {"table_i": {k: dict(zip(("time_s", "inputs", "timeouts", "mistaken_selections"), v))
                                   for k, v in SEED_TABLE_I.items()},
                       "mean_time_s": 694.0, "timeouts": 75, "mistaken_selections": 3, "success_rate": 1.0,
                       "prior_work": SEED_PRIOR_WORK},
    }


def _human(r: dict[str, Any]) -> str:
    lines = [f"paradigm {r['paradigm']}, seed {r['seed']}: Table I (ours | seed 002)",
             f"{'grasp':<14}{'time s':>9}{'inputs':>8}{'timeouts':>10}{'mistaken':>10}{'success':>9}   seed: time inputs timeouts mistaken"]
    paper = r["seed_paper"]["table_i"]
    for g in r["grasps"]:
        p = paper.get(g["label"], {})
        lines.append(f"{g['label']:<14}{g['time_s']:>9.1f}{g['inputs']:>8}{g['timeouts']:>10}{g['mistaken_selections']:>10}"
                     f"{str(g['success']):>9}   {p.get('time_s', '-')} {p.get('inputs', '-')} {p.get('timeouts', '-')} "
                     f"{p.get('mistaken_selections', '-')}")
    s = r["summary"]
    lines.append(f"mean time {s['mean_time_s']:.1f} s (seed 694 s incl. ~60 s vision; ours includes 60 s), timeouts "
                 f"{s['timeouts']} (seed 75), mistaken {s['mistaken_selections']} (seed 3), success {s['success_rate']:.0%} "
                 "(seed 100 %)")
    lines.append("per target: selection time s | accuracy  (seed prior work: scanning ~8 s to the 4th at 100 %; "
                 "2-D < 5 s, worst ~75 %)")
    for k in sorted(r["accuracy"]):
        t = r["selection_time_s"][k]
        lines.append(f"  input {k}: {t if t is None else round(t, 2)} s | {r['accuracy'][k]:.0%}")
    return "\n".join(lines)


def _main(args: argparse.Namespace) -> int:
    result = evaluate(args.seed, args.paradigm, args.grasps, args.targets, mains_hz=args.mains, skill=args.skill,
                      show_progress=not args.json)
    emit(args, result, _human)
    return 0
