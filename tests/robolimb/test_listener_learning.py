"""The adaptive listener's learning (``CurrentListener.adaptive``): status-gated segmentation,
the joint travel-time / coast filter and the soft-object yield model, each checked against
a hand-built ground truth (runs and episodes whose true times and yields are set here),
and the firmware's current-judged stall status that hides the yield from the status byte."""

from __future__ import annotations

import numpy as np
import pytest

from handctl.clock import SimClock
from handctl.drivers.robolimb import codec
from handctl.listener import CurrentListener, ListenerCalibration, MotionSegmenter
from handctl.robolimb_listener import TravelTimeFilter
from handctl.sim.robolimb import Obstacle, RoboLimbFirmware
from handctl.types import DigitMotion, DigitStatus

from .traces import P, feed_motion


def feed(listener: CurrentListener, t: float, moving: int, stall: int, status: int, stall_status: int,
         digit: str = "index") -> float:
    """``moving`` samples at running current, ``stall`` at blocked current, then 5 at rest."""
    return feed_motion(listener, t, digit, moving, stall, status, stall_status)


def test_current_with_a_stopped_status_neither_starts_nor_prolongs_a_motion() -> None:
    thesis, gated = MotionSegmenter("thumb"), MotionSegmenter("thumb", gate_stopped=True)
    done: dict[str, list] = {"thesis": [], "gated": []}
    # 0.4 s closing, then a 0.2 s burst of running current with status 0 (the thumb's
    # sporadic oscillation at rest), then rest
    samples = [(1, 0.03)] * 20 + [(0, 0.03)] * 10 + [(0, 0.0)] * 10
    for k, (status, current) in enumerate(samples):
        for name, seg in (("thesis", thesis), ("gated", gated)):
            out = seg.update(k * P, status, current)
            if out is not None:
                done[name].append(out)
    assert [round(s.command_s, 6) for s in done["gated"]] == [0.4]
    assert [round(s.command_s, 6) for s in done["thesis"]] == [0.6]  # the thesis's rule counts the burst
    only_burst = MotionSegmenter("thumb", gate_stopped=True)
    assert all(only_burst.update(k * P, 0, 0.05) is None for k in range(30)) and not only_burst.active


def test_filter_recovers_travel_time_and_coast_from_runs_of_different_lengths() -> None:
    true_close, true_coast = 1.05, 0.02
    f = TravelTimeFilter({"index": (1.0, 1.0)}, 0.0, noise=0.01)
    rng = np.random.default_rng(5)
    for _ in range(200):
        m = int(rng.integers(0, 4))  # motions in the run that ended on a stop (the last one stalls)
        run_s = (true_close - m * true_coast) * (1 + 0.005 * rng.standard_normal())
        f.observe("index", True, run_s, m)
    assert f.times("index")[1] == pytest.approx(true_close, abs=0.005)
    assert f.coast_s == pytest.approx(true_coast, abs=0.003)
    assert f.times("index")[0] == pytest.approx(1.0, abs=0.02)  # no opening run seen: near the prior


def test_filter_ignores_a_run_far_from_its_prediction() -> None:
    f = TravelTimeFilter({"index": (1.0, 1.0)})
    assert f.observe("index", True, 0.6, 0) is False  # an obstacle, not a 40 % speed change
    assert f.times("index") == (1.0, 1.0)


def test_adaptive_listener_learns_the_coast_of_partial_closes() -> None:
    cal = ListenerCalibration.nominal()  # index close 1.02 s
    listener = CurrentListener.adaptive(cal)
    t = 0.0
    for k in range(60):
        # from the open stop: one or two partial closes of 0.4 s, each coasting 0.02 s unseen
        # (runs of different lengths tell the coast from the travel time), then the rest of
        # the travel into the closed stop, then a full open (which stalls)
        partial = [20] if k % 2 else [20, 20]
        remaining = round((1.02 - len(partial) * (0.4 + 0.02)) / P)
        for n in partial:
            t = feed(listener, t, n, 0, 1, 1)
        t = feed(listener, t, remaining, 5, 1, 3)
        t = feed(listener, t, 50, 5, 2, 4)
    assert listener.coast_s == pytest.approx(0.02, abs=0.006)
    assert listener.times["index"][1] == pytest.approx(1.02, abs=0.02)


def test_yield_model_is_learned_from_the_opening_that_follows_contact() -> None:
    cal = ListenerCalibration.nominal()  # index open 1.00 s, close 1.02 s
    listener = CurrentListener(cal, learn_yield=True)
    rng = np.random.default_rng(3)
    t = 0.0
    rate, cap = 0.3, 0.1  # the object gives at 30 % of free speed, 0.1 closure at most
    for _ in range(40):
        free = int(rng.integers(15, 30))  # free closing to the object, samples
        pushes = [int(rng.integers(3, 15)) for _ in range(int(rng.integers(1, 4)))]
        t = feed(listener, t, free, pushes[0], 1, 3)  # reaches the object, pushes
        for n in pushes[1:]:
            t = feed(listener, t, 0, n, 1, 3)  # blocked from the start, pushes again
        given = min(cap, rate * sum(pushes) * P / 1.02)
        true_closure = free * P / 1.02 + given
        t = feed(listener, t, round(true_closure * 1.00 / P), 5, 2, 4)  # opens into the stop
    # the learned curve predicts the object's yield over the exposures seen (the rate alone
    # is poorly pinned: most episodes push long enough to reach the cap)
    for exposure in (0.1, 0.2, 0.3, 0.5, 0.8):
        learned = min(listener.yield_cap, listener.yield_rate * exposure)
        assert learned == pytest.approx(min(cap, rate * exposure), abs=0.025)
    # the next contact is credited with the learned yield
    t = feed(listener, t, 20, 10, 1, 3)
    expected = 20 * P / 1.02 + min(cap, rate * 10 * P / 1.02)
    assert listener.closure("index") == pytest.approx(expected, abs=0.025)


def test_a_closing_stall_at_the_closed_stop_adds_no_yield() -> None:
    listener = CurrentListener(ListenerCalibration.nominal(), learn_yield=True, yield_rate=0.5, yield_cap=0.3)
    feed(listener, 0.0, 52, 10, 1, 3)  # 1.04 s of free closing: the closed stop
    assert listener.closure("index") == 1.0


def test_firmware_judging_stalls_by_current_reports_a_stall_while_a_soft_object_gives() -> None:
    clock = SimClock()
    frames: list[tuple[float, int, bytes]] = []
    fw = RoboLimbFirmware(clock, lambda i, d: frames.append((clock.now(), i, d)), seed=2, contact_stall_s=0.02)
    fw.start()
    fw.set_obstacle("index", Obstacle(0.3, give=0.2, give_rate=0.3))
    fw.receive(*codec.encode_digit_command(codec.DIGIT_NUMBERS["index"], DigitMotion.CLOSE, 297))
    clock.advance(0.5)  # contact at ~0.31 s, then yielding at 30 % speed
    yielding = fw.closure("index")
    assert 0.3 < yielding < 0.5
    index_id = codec.FEEDBACK_BASE_ID + codec.DIGIT_NUMBERS["index"]
    last = codec.decode_feedback(index_id, [d for _, i, d in frames if i == index_id][-1])
    assert last.status == DigitStatus.STALLED_CLOSED and last.current_a > 0.11
    clock.advance(0.1)
    assert fw.closure("index") > yielding  # still moving although the status says stalled


@pytest.mark.slow
def test_on_the_thesis_profile_the_yield_oracle_bounds_the_listeners_with_an_obstacle() -> None:
    from handctl.cli.experiments.robolimb_listener import run_listener_experiment

    def index_share(**kwargs: object) -> float:
        r = run_listener_experiment(120, 7, "index", emulation="thesis", **kwargs)  # type: ignore[arg-type]
        return float(r["digits"]["index"]["within_5deg"])

    thesis = index_share(listener="thesis")
    adaptive = index_share(listener="adaptive")
    oracle = index_share(listener="adaptive", listener_options={"learn_yield": False}, yield_oracle=True)
    assert thesis < adaptive <= oracle
    with pytest.raises(Exception, match="oracle"):
        run_listener_experiment(5, 7, None, emulation="thesis", yield_oracle=True)


def test_openings_into_the_stop_correct_a_close_time_no_closed_stop_ever_measures() -> None:
    cal = ListenerCalibration.nominal()
    wrong = cal.model_copy(update={"digits": {**cal.digits, "index": cal.digits["index"].model_copy(update={"close_s": 1.10})}})
    listener = CurrentListener.adaptive(wrong)
    rng = np.random.default_rng(8)
    t = 0.0
    for _ in range(40):
        # partial closes of the true 1.02 s digit that never reach the closed stop, then a
        # full open (open time 1.00 s) that stalls at the open stop
        closes = [int(n) for n in rng.integers(8, 18, size=int(rng.integers(1, 3)))]
        for n in closes:
            t = feed(listener, t, n, 0, 1, 1)
        true_closure = sum(closes) * P / 1.02  # (no coast here: the digit stops with its current)
        t = feed(listener, t, round(true_closure * 1.00 / P), 5, 2, 4)
    assert abs(listener.times["index"][1] - 1.02) < 0.5 * (1.10 - 1.02)
    # what matters is the estimate: a fresh 0.3 s close from the open stop (truth 0.3 / 1.02;
    # with the wrong time it reads 0.3 / 1.10 = 0.273). Runs that never reach the closed stop
    # leave the close time and the coast partly confounded, and this fixes their combination.
    feed(listener, t, 15, 0, 1, 1)
    assert listener.closure("index") == pytest.approx(0.3 / 1.02, abs=0.008)
