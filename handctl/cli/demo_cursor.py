"""``handctl demo cursor``: one grasp through the whole single-site sEMG pipeline, on fakes.

A seeded subject on ``sim://emg?mode=bandpower`` is calibrated, steers the cursor through
the four-target (or scanning) paradigm and the seven stages, and the confirmed grip runs
on ``sim://hand``. Prints the stage timeline and the grasp's Table I row.
"""

from __future__ import annotations

import argparse
from typing import Any

from .common import add_common, emit

__all__ = ["register", "run_demo"]


def register(demos: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = demos.add_parser("cursor", help="single-site sEMG cursor drives the seven-stage grasp pipeline to a grasp")
    add_common(p)
    p.add_argument("--paradigm", choices=["four-target", "scanning"], default="four-target")
    p.add_argument("--task", choices=["detergent_1", "shaving_gel", "detergent_2"], default="detergent_2",
                   help="which of the seed's attempts (default detergent_2: a pre-planned grasp)")
    p.set_defaults(func=_main)


def run_demo(seed: int, paradigm: str = "four-target", task: str = "detergent_2") -> dict[str, Any]:
    import handctl

    from .experiments.cursor_trials import TASKS, build_session, run_grasp

    session = build_session(seed, paradigm)
    chosen = next(t for t in TASKS if t.label == task)
    with handctl.open_hand("sim://hand", world=session.world) as hand:
        row = run_grasp(session, chosen, hand=hand)
        state = hand.read()
        closure = {d: round(float(c), 4) for d, c in zip(state.digits, state.closure)}
    return {"paradigm": paradigm, "seed": seed, "task": task, "grasp": row,
            "timeline": [{"t_s": round(t, 3), "stage": s.lower()} for t, s in session.timeline],
            "hand_closure": closure}


def _human(r: dict[str, Any]) -> str:
    g = r["grasp"]
    lines = [f"demo cursor ({r['paradigm']}, seed {r['seed']}, task {r['task']})"]
    lines += [f"  {e['t_s']:8.2f} s  {e['stage']}" for e in r["timeline"]]
    lines.append(f"grasp: {g['grasp']}; {g['time_s']:.1f} s, {g['inputs']} inputs, {g['timeouts']} time-outs, "
                 f"{g['mistaken_selections']} mistaken, success {g['success']}")
    return "\n".join(lines)


def _main(args: argparse.Namespace) -> int:
    emit(args, run_demo(args.seed, args.paradigm, args.task), _human)
    return 0
