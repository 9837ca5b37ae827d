"""Experiment III replayed: time and accuracy of pre-shape transitions per strategy.

A seeded random sequence of grips (each equally often, never the same twice in a row, as
the thesis's subjects moved between different objects) is pre-shaped with each strategy
on a fresh hand that starts fully open. For each transition the pre-shape time is from the
first command until the last digit is stopped, and the transition is correct when every
digit ends within ``tolerance`` of its target closure.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...clock import Clock
from ...grips.executor import GripExecutor, MotionPlan, TimedCommand
from ...grips.model import Grip
from ...grips.timing import DIGITS, DigitTravel
from ...grips.transitions import TransitionStrategy, targets_of
from ...interfaces import Hand
from ...types import DigitMotion

__all__ = ["grip_sequence", "TransitionResult", "StrategyResult", "run_transitions", "reductions", "travel_bound_s"]

#: ``hand`` -> true closure per digit now (the fakes know it); ``None``: trust ``read()``
TruthFn = Callable[[], Mapping[str, float]]


def grip_sequence(grips: Sequence[Grip], n: int, seed: int) -> list[Grip]:
    """``n`` grips in a seeded random order, each equally often (blocks of one of each),
    never the same grip twice in a row."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 3]))
    out: list[Grip] = []
    while len(out) < n:
        block = [grips[i] for i in rng.permutation(len(grips))]
        if out and len(block) > 1 and block[0].name == out[-1].name:
            block[0], block[1] = block[1], block[0]
        out.extend(block)
    return out[:n]


@dataclass(frozen=True)
class TransitionResult:
    grip: str
    preshape_s: float
    max_error: float
    correct: bool
    #: largest |reported closure - truth| at the end (nan without a truth source)
    estimate_error: float = float("nan")


@dataclass
class StrategyResult:
    strategy: str
    transitions: list[TransitionResult] = field(default_factory=list)

    @property
    def mean_preshape_s(self) -> float:
        return float(np.mean([t.preshape_s for t in self.transitions])) if self.transitions else float("nan")

    @property
    def correct_fraction(self) -> float:
        return float(np.mean([t.correct for t in self.transitions])) if self.transitions else float("nan")

    def per_grip_s(self) -> dict[str, float]:
        names = dict.fromkeys(t.grip for t in self.transitions)
        return {g: float(np.mean([t.preshape_s for t in self.transitions if t.grip == g])) for g in names}

    def summary(self) -> dict[str, Any]:
        errs = [t.max_error for t in self.transitions]
        est = [t.estimate_error for t in self.transitions if t.estimate_error == t.estimate_error]
        return {"mean_preshape_s": self.mean_preshape_s, "correct_fraction": self.correct_fraction,
                "transitions": len(self.transitions), "max_closure_error": float(np.max(errs)) if errs else None,
                "estimate_error_max": float(np.max(est)) if est else None,
                "estimate_error_mean": float(np.mean(est)) if est else None,
                "per_grip_mean_preshape_s": self.per_grip_s()}


def open_hand_fully(hand: Hand, clock: Clock, travel: DigitTravel | None = None) -> None:
    """Drive every digit to its open stop (a known start for an experiment)."""
    tr = travel or DigitTravel()
    plan = MotionPlan(tuple(TimedCommand(d, DigitMotion.OPEN, tr.v_max, 0.0, 1.3 * tr.full_s(d, DigitMotion.OPEN))
                            for d in DIGITS if d in hand.info.digits))
    GripExecutor(hand, clock).run(plan)


def run_transitions(hand: Hand, clock: Clock, strategy: TransitionStrategy, sequence: Iterable[Grip], *,
                    tolerance: float = 0.05, settle_s: float = 0.5, truth: TruthFn | None = None,
                    between: Callable[[Grip], None] | None = None, prepare: Callable[[], None] | None = None,
                    on_progress: Callable[[int], None] | None = None) -> StrategyResult:
    """Pre-shape ``hand`` through ``sequence`` with ``strategy``.

    :param hand: open and enabled, velocity mode; it is opened fully first.
    :param clock: the clock the hand runs on.
    :param tolerance: largest closure error (0..1) of a correct transition.
    :param settle_s: wait after the last stop before judging and before the next transition,
        s. The default is the thesis's minimum spacing of two motions of one digit (0.5 s):
        the current listener separates motions by the quiet gap between them, so a digit
        driven again sooner can be mis-segmented. (The subjects took longer anyway, moving
        to the next object.) It is not part of the measured pre-shape time.
    :param truth: true closures (fakes); by default the hand's reported closure is judged.
    :param prepare: called before each transition is planned; by default the stalls latched
        by the previous transition are acknowledged (``hand.clear_faults()``), since every Hand
        refuses to drive a digit further into a stop it stalled against.
    :param between: called after each transition is judged (e.g. to grasp and release the
        object, as in Experiment III part II).
    """
    open_hand_fully(hand, clock)
    # a strategy that relies on the hand's stall reports says so (``Overlapped.stop_at_stall``)
    executor = GripExecutor(hand, clock, stop_at_stall=bool(getattr(strategy, "stop_at_stall", False)))
    result = StrategyResult(strategy.name)
    for i, grip in enumerate(sequence):
        if prepare is not None:
            prepare()
        else:  # the strategies drive digits into stops they may already rest against, on purpose
            hand.clear_faults()
        plan = strategy.plan(grip, hand.read())
        report = executor.run(plan)
        clock.sleep(settle_s)
        hand.heartbeat()
        state = hand.read()
        reported = {d: float(state.closure[state.digit(d)]) for d in state.digits}
        actual = dict(truth()) if truth is not None else reported
        targets = targets_of(grip)
        err = max(abs(actual[d] - t) for d, t in targets.items() if d in actual)
        est = max(abs(reported[d] - actual[d]) for d in actual if d in reported) if truth is not None else float("nan")
        result.transitions.append(TransitionResult(grip.name, report.duration_s, err, err <= tolerance, est))
        if between is not None:
            between(grip)
        if on_progress is not None:
            on_progress(i)
    return result


def reductions(results: Mapping[str, StrategyResult]) -> dict[str, float]:
    """Fractional reduction of the mean pre-shape time between the strategies present."""
    out: dict[str, float] = {}
    pairs = (("preprocessed", "open_first"), ("closed_loop", "open_first"), ("closed_loop", "preprocessed"),
             ("overlapped", "open_first"), ("overlapped", "closed_loop"))
    for new, old in pairs:
        if new in results and old in results:
            out[f"{new}_vs_{old}"] = 1.0 - results[new].mean_preshape_s / results[old].mean_preshape_s
    return out


def travel_bound_s(sequence: Sequence[Grip], travel: DigitTravel | None = None, *, slack: float = 0.0) -> float:
    """Mean pre-shape time no strategy can beat on ``sequence``, s: from a fully open hand,
    each transition takes the longest single-digit path at full speed (every digit moving
    at once, exactly its remaining distance, no margin, no ordering between digits).

    :param slack: closure (0..1) each digit may stop short of its target and still count as
        correct (the evaluation's tolerance): the bound of a strategy that games the tolerance.
    """
    tr = travel or DigitTravel()
    prev = dict.fromkeys(DIGITS, 0.0)
    times = []
    for grip in sequence:
        targets = targets_of(grip, tr)
        times.append(max(tr.seconds_for(d, float(np.sign(targets[d] - prev[d])) * max(0.0, abs(targets[d] - prev[d]) - slack))
                         for d in DIGITS))
        prev = targets
    return float(np.mean(times)) if times else float("nan")
