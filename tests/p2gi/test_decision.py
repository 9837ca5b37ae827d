"""The decision gate (``handctl.p2gi.decision``): no decision without a cloud, the fingers
do not close while undecided, and the optional probability smoothing is an exponential
average (checked against the recurrence written out by hand)."""

from __future__ import annotations

import numpy as np
import pytest

from handctl.errors import ConfigError, HandctlError
from handctl.hands import GraspPosture
from handctl.p2gi import VelocityRamp
from handctl.p2gi.decision import PostureDecision

LATERAL = np.array([0.1, 0.2, 0.7])
PRECISION = np.array([0.1, 0.8, 0.1])


def test_undecided_below_min_points_plans_the_neutral_preshape() -> None:
    d = PostureDecision(3, neutral=GraspPosture.PRECISION)
    assert d.decide(LATERAL, 2) == (GraspPosture.PRECISION, False)
    assert d.decide(LATERAL, 3) == (GraspPosture.LATERAL, True)


def test_assigned_decisions_wait_for_the_cloud_too() -> None:
    d = PostureDecision(3, neutral=GraspPosture.POWER)
    nan = np.full(3, np.nan)
    assert d.decide(nan, 0, GraspPosture.LATERAL) == (GraspPosture.POWER, False)
    assert d.decide(nan, 5, GraspPosture.LATERAL) == (GraspPosture.LATERAL, True)


def test_without_the_gate_an_empty_cloud_is_decided() -> None:
    d = PostureDecision(3, gate=False)
    assert d.decide(LATERAL, 0) == (GraspPosture.LATERAL, True)


def test_no_closing_while_undecided_and_the_ramp_restarts() -> None:
    ramp = VelocityRamp(4)
    for _ in range(6):
        assert PostureDecision.gain(ramp, GraspPosture.POWER, True) <= 1.0
    assert PostureDecision.gain(ramp, GraspPosture.POWER, False) == 0.0
    # the first decision after an undecided step is the ramp's first step: 1/4
    assert PostureDecision.gain(ramp, GraspPosture.POWER, True) == pytest.approx(0.25)


def test_defaults_are_the_documented_ones() -> None:
    d = PostureDecision()
    assert (d.min_points, d.neutral, d.smoothing, d.gate) == (3, GraspPosture.PRECISION, 0.6, True)


def test_smoothing_is_the_exponential_average() -> None:
    a = 0.6
    d = PostureDecision(1, smoothing=a)
    seq = [LATERAL, PRECISION, PRECISION, LATERAL]
    avg = seq[0]
    expected = [GraspPosture.LATERAL]
    for p in seq[1:]:
        avg = a * avg + (1 - a) * p  # 0.6 * old + 0.4 * new
        expected.append((GraspPosture.POWER, GraspPosture.PRECISION, GraspPosture.LATERAL)[int(np.argmax(avg))])
    got = [d.decide(p, 10)[0] for p in seq]
    assert got == expected
    # one precision step does not overturn a held lateral decision: 0.6*0.7+0.4*0.1 = 0.46 > 0.6*0.2+0.4*0.8 = 0.44
    assert got[1] is GraspPosture.LATERAL


def test_losing_the_cloud_forgets_the_average() -> None:
    d = PostureDecision(2, smoothing=0.9)
    d.decide(LATERAL, 5)
    d.decide(LATERAL, 0)
    assert d.decide(PRECISION, 5)[0] is GraspPosture.PRECISION


@pytest.mark.parametrize("kw", [{"min_points": 0}, {"smoothing": 1.0}, {"smoothing": -0.1}])
def test_bad_parameters_are_refused(kw: dict[str, float]) -> None:
    with pytest.raises(ConfigError) as e:
        PostureDecision(**kw)  # type: ignore[arg-type]
    assert isinstance(e.value, HandctlError)


def test_in_closed_loop_the_fingers_close_only_on_a_cloud() -> None:
    from handctl.cli.experiments.p2gi_sim import run_trial
    from handctl.p2gi import load_baseline

    r = run_trial("MC", "lateral", load_baseline(), subject=1, trial=0, seed=31)
    closing_moves = [rec for rec in r.records if rec.moving and rec.closing]
    assert closing_moves, "the hand closed during the trial"
    assert all(rec.n_points >= 3 for rec in closing_moves)
    # before the first decision the closing speed is 0 whatever the EMG says
    assert all(rec.ramp_gain == 0.0 for rec in r.records if rec.n_points < 3)


def test_stage_1b_follows_the_wrong_postures_and_labels_the_intent() -> None:
    from handctl.cli.experiments.p2gi_data import collect
    from handctl.p2gi import Decoders

    executed: list[set[str]] = []
    data = collect([("MC", GraspPosture.LATERAL)], Decoders(None, None), subject=0, trials=[0], seed=31,
                   assigned="wrong", quiet=True,
                   on_trial=lambda r: executed.append({rec.posture.value for rec in r.records if rec.ramp_gain > 0}))
    assert executed == [{"power"}, {"precision"}]
    assert data.yp and set(data.yp) == {"lateral"}
