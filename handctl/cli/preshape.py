"""``handctl preshape evaluate-transitions``: Experiment III (pre-shape transitions) replayed.

Runs a seeded sequence of transitions between the nine Table 3.1 grips with each
strategy on a fresh hand (``sim://hand`` by default; any velocity-mode hand URL, e.g.
``sim://robolimb``) and reports the mean pre-shape time per strategy, the reductions
between them and the share of transitions that ended within tolerance.
"""

from __future__ import annotations

import argparse
import logging
from typing import Any

from ..errors import ConfigError
from .common import add_common, emit, positive_int, progress_counter
from .experiments.simulated_hands import ground_truth, open_hand_for_experiment, set_obstacles

__all__ = ["register", "evaluate"]

log = logging.getLogger(__name__)
THESIS = {"preprocessed_vs_open_first": 0.5258, "closed_loop_vs_open_first": 0.7164, "closed_loop_vs_preprocessed": 0.402}
#: issue 17's goal for the faster closed loop (``overlapped``) against open first
GOAL = {"overlapped_vs_open_first": 0.75, "correct_fraction": 1.0}


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("preshape", help="grip pre-shape transitions")
    cmds = p.add_subparsers(dest="preshape_command", metavar="COMMAND", required=True)
    e = cmds.add_parser("evaluate-transitions", help="Experiment III: time and accuracy of the three strategies")
    add_common(e, seed=0)
    e.add_argument("--strategy", default="all", choices=["all", "open_first", "preprocessed", "closed_loop", "overlapped"],
                   help="all (default) or one of the four strategies; overlapped is issue 17's faster closed loop")
    e.add_argument("--transitions", type=positive_int, default=900, help="transitions per strategy (default 900)")
    e.add_argument("--tolerance", type=float, default=0.05, help="closure error of a correct transition (default 0.05)")
    e.add_argument("--hand", default="sim://hand", help="hand URL (default sim://hand)")
    e.add_argument("--grasping", action="store_true",
                   help="part II: after each pre-shape close on the object (it blocks the closing digits), "
                        "click for triple-step grips, open again; needs a sim:// hand")
    e.set_defaults(func=_main)


def _stall_ack(hand: Any) -> Any:
    """Every Hand latches a stall and refuses to drive that digit the same way again until
    it is acknowledged (``Hand.clear_faults``); the open-loop strategies drive digits into
    stops they already rest against on purpose, so stalls are acknowledged before each transition."""
    return hand.clear_faults


def _grasp_and_release(hand: Any, clock: Any, world: Any) -> Any:
    """Experiment III part II between transitions: close on the object, click, release."""
    from handctl.grips import GripExecutor
    from handctl.sim.objects import CONTACT

    executor = GripExecutor(hand, clock)

    def between(grip: Any) -> None:
        if grip.category.value == "passive":
            return
        set_obstacles(hand, world, dict(CONTACT.get(grip.object, {})))
        for step in (grip.close, grip.click, grip.open):
            if step is not None:
                executor.run(step)
                clock.sleep(0.5)  # the thesis's spacing between two motions of a digit
                hand.heartbeat()
        set_obstacles(hand, world, None)

    return between


def evaluate(seed: int, transitions: int = 900, strategy: str = "all", tolerance: float = 0.05,
             hand_url: str = "sim://hand", grasping: bool = False, show_progress: bool = False) -> dict[str, Any]:
    """Run the evaluation; returns the JSON-ready result (a progress bar per strategy on a terminal)."""
    from handctl.cli.experiments.transitions import grip_sequence, reductions, run_transitions, travel_bound_s
    from handctl.grips import load_library
    from handctl.grips.transitions import STRATEGIES, make_strategy

    if transitions < 1:
        raise ConfigError("--transitions must be >= 1")
    grips = load_library().with_objects()
    sequence = grip_sequence(grips, transitions, seed)
    names = list(STRATEGIES) if strategy == "all" else [strategy]
    results = {}
    truth_source = "reported"
    for name in names:
        hand, clock, world = open_hand_for_experiment(hand_url, seed)
        try:
            if grasping and world is None:
                raise ConfigError("--grasping needs a sim:// hand (the object is simulated)")
            hand.enable()
            truth = ground_truth(hand)
            truth_source = "simulated truth" if truth is not None else "reported closure"
            with progress_counter(transitions, f"transitions: {name}", enabled=show_progress) as tick:
                results[name] = run_transitions(hand, clock, make_strategy(name, hand.info.travel), sequence,
                                                tolerance=tolerance, truth=truth, prepare=_stall_ack(hand),
                                                between=_grasp_and_release(hand, clock, world) if grasping else None,
                                                on_progress=tick)
        finally:
            hand.close()
        log.info("%s: mean %.3f s", name, results[name].mean_preshape_s)
    return {
        "experiment": "III part II: pre-shape, grasp, release" if grasping else "III part I: transitions, no grasping",
        "grasping": grasping,
        "hand": hand_url, "seed": seed, "transitions": transitions, "tolerance": tolerance,
        "grips": [g.name for g in grips], "judged_on": truth_source,
        "strategies": {n: r.summary() for n, r in results.items()},
        "reduction": reductions(results),
        "travel_bound": _bound(travel_bound_s(sequence), results),
        # the same with every digit allowed to stop ``tolerance`` short (what gaming the tolerance could reach)
        "travel_bound_at_tolerance": _bound(travel_bound_s(sequence, slack=tolerance), results),
        "goal": GOAL,
        "thesis": {"reduction": THESIS, "correct_fraction_closed_loop": 1.0,
                   "correct_fraction_closed_loop_with_grasping": [0.857, 0.9444]},
    }


def _bound(bound_s: float, results: dict[str, Any]) -> dict[str, Any]:
    """The least mean pre-shape time any strategy can reach on the sequence (every digit at
    once, exact distance, full speed, Table 3.2 travel) and the reduction it would give."""
    out: dict[str, Any] = {"mean_preshape_s": bound_s}
    if "open_first" in results:
        out["reduction_vs_open_first"] = 1.0 - bound_s / results["open_first"].mean_preshape_s
    return out


def _text(r: dict[str, Any]) -> str:
    lines = [f"pre-shape transitions on {r['hand']}, {r['transitions']} per strategy, seed {r['seed']}"]
    for name, s in r["strategies"].items():
        lines.append(f"  {name:13s} mean {s['mean_preshape_s']:.3f} s   correct {100 * s['correct_fraction']:.1f} %")
    for k, v in r["reduction"].items():
        ref = r["thesis"]["reduction"].get(k)
        lines.append(f"  reduction {k}: {100 * v:.1f} %" + (f" (thesis {100 * ref:.1f} %)" if ref is not None else
                                                             f" (goal {100 * r['goal'].get(k, float('nan')):.1f} %)"
                                                             if k in r["goal"] else ""))
    b = r["travel_bound"]
    lines.append(f"  travel bound (all digits at once, exact distance): {b['mean_preshape_s']:.3f} s"
                 + (f", {100 * b['reduction_vs_open_first']:.1f} % vs open first" if "reduction_vs_open_first" in b else ""))
    return "\n".join(lines)


def _main(args: argparse.Namespace) -> int:
    emit(args, evaluate(args.seed, args.transitions, args.strategy, args.tolerance, args.hand, args.grasping,
                        show_progress=not args.json), _text)
    return 0
