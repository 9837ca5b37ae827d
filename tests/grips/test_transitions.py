"""The three transition strategies and the Experiment III evaluation."""

from __future__ import annotations

import json

import numpy as np
import pytest

from handctl.cli.experiments.transitions import grip_sequence, open_hand_fully, reductions, run_transitions
from handctl.grips import GripExecutor, load_library, make_strategy
from handctl.grips.transitions import ClosedLoop, OpenFirst, Overlapped, Preprocessed, targets_of, thumb_lead
from handctl.robolimb_table import TRAVEL_S
from handctl.types import DigitMotion

LIB = load_library()


def _state_after(hand, world, grip_name):
    open_hand_fully(hand, world.clock)
    GripExecutor(hand, world.clock).run(LIB[grip_name].preshape)
    return hand.read()


def test_open_first_opens_every_digit_before_the_preshape(hand, world):
    state = _state_after(hand, world, "index_point")
    plan = OpenFirst().plan(LIB["lateral"], state)
    opens = [c for c in plan.commands if c.motion == DigitMotion.OPEN]
    assert {c.digit for c in opens} == set(state.digits) and all(c.start_s == 0 for c in opens)
    later = [c for c in plan.commands if c.motion == DigitMotion.CLOSE]
    assert min(c.start_s for c in later) >= max(c.end_s for c in opens)


def test_preprocessed_reopens_only_intermediate_digits(hand, world):
    state = _state_after(hand, world, "index_point")
    plan = Preprocessed().plan(LIB["lateral"], state)  # index 0.55 is the only intermediate target
    per_digit = {}
    for c in plan.commands:
        per_digit.setdefault(c.digit, []).append(c.motion)
    assert per_digit["index"] == [DigitMotion.OPEN, DigitMotion.CLOSE]
    assert all(len(v) == 1 for d, v in per_digit.items() if d != "index")
    assert per_digit["middle"] == [DigitMotion.CLOSE] and per_digit["thumb"] == [DigitMotion.OPEN]


def test_closed_loop_moves_by_the_difference_only(hand, world):
    state = _state_after(hand, world, "thumb_pinch_opened")  # thumb 0.5, rotator 1
    plan = ClosedLoop().plan(LIB["thumb_pinch_closed"], state)  # thumb 0.5, rotator 1, middle/ring/little 1
    assert {c.digit for c in plan.commands} == {"middle", "ring", "little"}
    state_closed = hand.read()
    again = ClosedLoop().plan(LIB["thumb_pinch_opened"], state_closed)
    assert {c.digit for c in again.commands} == set()  # already there


@pytest.mark.parametrize("strategy", ["open_first", "preprocessed", "closed_loop", "overlapped"])
def test_every_strategy_reaches_every_target_from_every_grip(strategy, hand, world):
    grips = LIB.with_objects()
    seq = [g for a in grips for g in (a, grips[(grips.index(a) + 4) % len(grips)])]
    result = run_transitions(hand, world.clock, make_strategy(strategy), seq, truth=hand.closure)
    assert result.correct_fraction == 1.0
    assert max(t.max_error for t in result.transitions) < 1e-6


def test_closed_loop_judged_on_a_wrong_estimate_is_not_correct(hand, world):
    """Closed loop is only as good as the estimate: a biased estimate misses the target."""

    class BiasedEstimate:
        def __init__(self, h):
            self.h = h

        def __getattr__(self, name):
            return getattr(self.h, name)

        def read(self, timeout=None):
            s = self.h.read(timeout)
            from handctl.types import HandState
            return HandState(s.timestamp, s.digits, s.status, s.current_a, np.clip(s.closure + 0.2, 0, 1), enabled=True,
                             latched=s.latched)

    seq = grip_sequence(LIB.with_objects(), 18, seed=2)
    result = run_transitions(BiasedEstimate(hand), world.clock, ClosedLoop(), seq, truth=hand.closure)
    assert result.correct_fraction < 1.0


def test_strategies_order_and_reductions(hand, world):
    seq = grip_sequence(LIB.with_objects(), 45, seed=3)
    results = {}
    for name in ("open_first", "preprocessed", "closed_loop"):
        results[name] = run_transitions(hand, world.clock, make_strategy(name), seq, truth=hand.closure)
    means = [results[n].mean_preshape_s for n in ("open_first", "preprocessed", "closed_loop")]
    assert means[0] > means[1] > means[2] > 0
    red = reductions(results)
    assert red["closed_loop_vs_open_first"] == pytest.approx(1 - means[2] / means[0])
    assert set(red) == {"preprocessed_vs_open_first", "closed_loop_vs_open_first", "closed_loop_vs_preprocessed"}


def test_sequence_is_balanced_without_repeats():
    grips = LIB.with_objects()
    seq = grip_sequence(grips, 90, seed=5)
    names = [g.name for g in seq]
    assert all(a != b for a, b in zip(names, names[1:], strict=False))
    assert {names.count(g.name) for g in grips} == {10}
    assert names == [g.name for g in grip_sequence(grips, 90, seed=5)]
    assert names != [g.name for g in grip_sequence(grips, 90, seed=6)]


def test_targets_are_the_preshape_from_open():
    t = targets_of(LIB["lateral"])
    assert t["middle"] == 1.0 and t["thumb"] == 0.0 and 0.5 < t["index"] < 0.6


def test_evaluate_transitions_cli_json(capsys):
    from handctl.cli import main

    assert main(["preshape", "evaluate-transitions", "--transitions", "27", "--seed", "4", "--json"]) == 0
    out = capsys.readouterr().out
    data = json.loads(out)
    assert set(data["strategies"]) == {"open_first", "preprocessed", "closed_loop", "overlapped"}
    for s in data["strategies"].values():
        assert 0 < s["mean_preshape_s"] < 5 and s["correct_fraction"] == 1.0
    assert 0 < data["reduction"]["closed_loop_vs_open_first"] < 1
    red = data["reduction"]
    assert red["overlapped_vs_open_first"] > red["closed_loop_vs_open_first"]
    assert red["overlapped_vs_open_first"] == pytest.approx(
        1 - data["strategies"]["overlapped"]["mean_preshape_s"] / data["strategies"]["open_first"]["mean_preshape_s"])
    # no strategy beats the bound of every digit moving at once exactly its distance
    assert data["travel_bound"]["mean_preshape_s"] <= data["strategies"]["overlapped"]["mean_preshape_s"]
    assert data["goal"]["overlapped_vs_open_first"] == 0.75
    assert main(["preshape", "evaluate-transitions", "--transitions", "27", "--seed", "4", "--json"]) == 0
    assert capsys.readouterr().out == out


def test_open_first_is_the_documented_baseline(hand, world):
    """docs/grips.md: open every digit for 1.2x its Table 3.2 open time, wait 0.5 s, then the
    file's closing commands; from any start that is 2 x 1.296 s + 0.5 s for a grip that closes
    the rotator (1.08 s of Table 3.2 travel)."""
    state = _state_after(hand, world, "lateral")
    plan = OpenFirst().plan(LIB["index_point"], state)
    opens = {c.digit: c.duration_s for c in plan.commands if c.motion == DigitMotion.OPEN}
    assert opens == pytest.approx({d: 1.2 * TRAVEL_S[d][0] for d in TRAVEL_S})
    assert plan.duration_s == pytest.approx(1.2 * 1.08 + 0.5 + 1.2 * 1.08, abs=1e-9)


def _trajectory(plan, start, t):
    """Closure of each digit at ``t`` s on an ideal hand (Table 3.2 speed, clamped at the stops):
    an independent replay of the plan, not the strategy's own arithmetic."""
    out = dict(start)
    for c in plan.commands:
        if c.motion == DigitMotion.STOP:
            continue
        ran = min(max(t - c.start_s, 0.0), c.duration_s)
        open_s, close_s = TRAVEL_S[c.digit]
        step = ran / (close_s if c.motion == DigitMotion.CLOSE else open_s)
        out[c.digit] = min(1.0, max(0.0, out[c.digit] + (step if c.motion == DigitMotion.CLOSE else -step)))
    return out


def test_overlapped_never_lets_the_thumb_flex_ahead_of_the_rotator(hand, world):
    """The collision rule: while the rotator swings the thumb across the palm, the thumb's
    share of its flexion never exceeds the rotator's share of its swing, for every pair of
    the nine Table 3.1 grips (the replay is an ideal hand integrating Table 3.2 speeds)."""
    grips = LIB.with_objects()
    checked = 0
    for a in grips:
        state = _state_after(hand, world, a.name)
        start = {d: float(state.closure[state.digit(d)]) for d in state.digits}
        for b in grips:
            if a.name == b.name:
                continue
            plan = Overlapped().plan(b, state)
            assert thumb_lead(plan) <= 1e-9, (a.name, b.name)
            target = targets_of(b)
            d_rot, d_thumb = target["rotator"] - start["rotator"], target["thumb"] - start["thumb"]
            if abs(d_rot) > 0.01 and d_thumb > 0.01:
                checked += 1
                for i in range(201):
                    t = plan.duration_s * i / 200
                    pos = _trajectory(plan, start, t)
                    thumb_share = (pos["thumb"] - start["thumb"]) / d_thumb
                    rot_share = (pos["rotator"] - start["rotator"]) / d_rot
                    assert thumb_share <= rot_share + 1e-9, (a.name, b.name, t)
            end = _trajectory(plan, start, plan.duration_s)
            assert all(abs(end[d] - target[d]) < 1e-6 for d in target), (a.name, b.name)
    assert checked >= 5  # the rule was exercised: transitions that both flex the thumb and swing


def test_overlapped_moves_only_the_remaining_distance(hand, world):
    """From the thumb pinch opened (thumb 0.5, rotator 1) to the thumb pinch closed only the
    middle, ring and little fingers move, each for its Table 3.2 close time plus the 0.05 pad."""
    state = _state_after(hand, world, "thumb_pinch_opened")
    plan = Overlapped().plan(LIB["thumb_pinch_closed"], state)
    assert {c.digit: c.duration_s for c in plan.commands} == pytest.approx(
        {d: 1.05 * TRAVEL_S[d][1] for d in ("middle", "ring", "little")})
    assert all(c.start_s == 0 for c in plan.commands)


def test_overlapped_is_faster_than_closed_loop_and_always_correct(hand, world):
    seq = grip_sequence(LIB.with_objects(), 90, seed=5)
    fast = run_transitions(hand, world.clock, make_strategy("overlapped"), seq, truth=hand.closure)
    slow = run_transitions(hand, world.clock, make_strategy("closed_loop"), seq, truth=hand.closure)
    assert fast.correct_fraction == 1.0
    assert fast.mean_preshape_s < slow.mean_preshape_s


def test_travel_bound_is_the_longest_path_and_slack_shortens_it_by_the_tolerance():
    from handctl.cli.experiments.transitions import travel_bound_s

    grips = {g.name: g for g in load_library().with_objects()}
    # open palm -> cylindrical swings the rotator across its whole range: Table 3.2 gives 1.08 s,
    # longer than any other digit's path in that transition (every finger's full travel is <= 1.04 s)
    sequence = [grips["open_palm"], grips["cylindrical"]]
    assert targets_of(grips["cylindrical"])["rotator"] == pytest.approx(1.0)
    assert travel_bound_s(sequence) == pytest.approx((0.0 + TRAVEL_S["rotator"][1]) / 2, abs=1e-9)
    # stopping 0.05 short of every target (the correctness tolerance) saves 5 % of that swing
    assert travel_bound_s(sequence, slack=0.05) == pytest.approx(0.95 * TRAVEL_S["rotator"][1] / 2, abs=1e-9)
    assert travel_bound_s(sequence, slack=1.0) == 0.0
