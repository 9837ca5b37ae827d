"""The current listener: segmentation, estimates, calibration file and routine, Experiment I."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import handctl
from handctl.cli.experiments.robolimb_listener import run_listener_experiment
from handctl.errors import DataFileError
from handctl.listener import CurrentListener, ListenerCalibration, MotionSegmenter, calibrate_hand
from handctl.sim import SimWorld
from handctl.types import DigitMotion, DigitStatus, FaultKind

P = 0.02  # feedback period


def feed(seg: MotionSegmenter, samples: list[tuple[int, float]], t0: float = 0.0) -> list[object]:
    out = []
    for k, (status, current) in enumerate(samples):
        done = seg.update(t0 + k * P, status, current)
        if done is not None:
            out.append(done)
    return out


def test_free_motion_is_one_segment_with_no_contact() -> None:
    samples = [(0, 0.0)] * 3 + [(1, 0.08), (1, 0.05)] + [(1, 0.03)] * 20 + [(0, 0.0)] * 5
    (seg,) = feed(MotionSegmenter("index"), samples)
    assert seg.direction == DigitMotion.CLOSE
    assert seg.start_s == pytest.approx(3 * P) and seg.end_s == pytest.approx(25 * P)
    assert seg.contact_s == 0 and seg.unobstructed_s == pytest.approx(22 * P)


def test_contact_time_is_subtracted() -> None:
    # 10 samples moving, then 6 samples pushing against an obstacle (status stalled closed)
    samples = [(0, 0.0)] + [(1, 0.03)] * 10 + [(3, 0.15)] * 6 + [(0, 0.0)] * 4
    (seg,) = feed(MotionSegmenter("index"), samples)
    assert seg.stalled and seg.contact_s == pytest.approx(6 * P)
    assert seg.unobstructed_s == pytest.approx(10 * P)


def test_a_short_dip_does_not_split_a_motion_but_a_rest_does() -> None:
    samples = [(2, 0.03)] * 5 + [(2, 0.0)] + [(2, 0.03)] * 5 + [(0, 0.0)] * 4 + [(1, 0.03)] * 3 + [(0, 0.0)] * 4
    segs = feed(MotionSegmenter("ring", rest_s=0.06), samples)
    assert [s.direction for s in segs] == [DigitMotion.OPEN, DigitMotion.CLOSE]  # type: ignore[attr-defined]
    assert segs[0].command_s == pytest.approx(11 * P)  # type: ignore[attr-defined]


def test_listener_moves_closure_by_unobstructed_time_over_full_time() -> None:
    cal = ListenerCalibration.nominal()
    listener = CurrentListener(cal)
    samples = [(1, 0.03)] * 25 + [(0, 0.0)] * 4  # 0.5 s of closing
    est = None
    for k, (s, c) in enumerate(samples):
        est = listener.update("index", k * P, s, c) or est
    assert est is not None
    assert est.closure == pytest.approx(0.5 / 1.02)
    assert est.angle_deg == pytest.approx(0.5 / 1.02 * 75.0)
    assert est.time_to_close_s + 0.5 * 1.02 / 1.02 == pytest.approx(1.02)  # figure 3.8
    # an opening that ends against the open end stop means fully open
    t0 = 2.0
    for k, (s, c) in enumerate([(2, 0.03)] * 10 + [(4, 0.15)] * 5 + [(0, 0.0)] * 4):
        listener.update("index", t0 + k * P, s, c)
    assert listener.closure("index") == 0.0


def test_live_estimate_during_a_motion() -> None:
    listener = CurrentListener()
    for k in range(11):
        listener.update("thumb", k * P, int(DigitStatus.CLOSING), 0.03)
    assert listener.closure("thumb", t=10 * P) == pytest.approx(10 * P / 0.99)
    assert listener.closure("thumb") == 0.0  # committed estimate waits for the motion to end


def test_calibration_file_round_trip_and_errors(tmp_path: Path) -> None:
    cal = ListenerCalibration.nominal()
    path = cal.save(tmp_path / "cal.json")
    assert ListenerCalibration.load(path) == cal
    data = json.loads(path.read_text())
    data["digits"]["index"]["close_s"] = -1
    (tmp_path / "bad.json").write_text(json.dumps(data))
    with pytest.raises(DataFileError, match=r"bad\.json.*digits\.index\.close_s"):
        ListenerCalibration.load(tmp_path / "bad.json")
    data["schema_name"] = "something-else"
    (tmp_path / "other.json").write_text(json.dumps(data))
    with pytest.raises(DataFileError, match="schema_name"):
        ListenerCalibration.load(tmp_path / "other.json")


def test_calibration_routine_recovers_this_units_travel_times(tmp_path: Path) -> None:
    world = SimWorld(seed=5)
    with handctl.open_hand("sim://robolimb?unit_variation=0.05", world=world) as hand:
        hand.enable()
        cal = calibrate_hand(hand, clock=world.clock, digits=["index", "rotator"])
        truth = hand.emulator.firmware.travel_s  # type: ignore[attr-defined]
    for d in ("index", "rotator"):
        open_s, close_s = truth[d]
        # within two feedback periods of the truth, and closer to it than Table 3.2 is
        assert cal.digits[d].open_s == pytest.approx(open_s, abs=0.04)
        assert cal.digits[d].close_s == pytest.approx(close_s, abs=0.04)
    assert cal.digits["thumb"] == ListenerCalibration.nominal().digits["thumb"]  # not asked for
    # the driver picks a saved calibration up from its URL
    cal.save(tmp_path / "cal.json")
    with handctl.open_hand(f"sim://robolimb?calibration={tmp_path / 'cal.json'}", world=SimWorld()) as hand:
        assert hand.listener.calibration.digits["index"] == cal.digits["index"]  # type: ignore[attr-defined]
        # ...and the algorithms that drive it read those times from the hand
        assert hand.info.travel.open_close_s["index"] == (cal.digits["index"].open_s, cal.digits["index"].close_s)


def test_calibration_runs_after_open_all_as_the_docs_advise() -> None:
    world = SimWorld(seed=5)
    with handctl.open_hand("sim://robolimb?unit_variation=0.05", world=world) as hand:
        hand.enable()
        hand.open_all()  # every digit ends against its open stop: the driver latches those stalls
        for _ in range(100):
            world.advance(0.02)
            hand.heartbeat()
        cal = calibrate_hand(hand, clock=world.clock, digits=["index"])
        truth = hand.emulator.firmware.travel_s  # type: ignore[attr-defined]
        # the other digits' stalls are left alone
        latched = {f.digit for f in hand.read().latched if f.kind == FaultKind.STALL}
        assert latched >= {"thumb", "middle"}
    assert cal.digits["index"].open_s == pytest.approx(truth["index"][0], abs=0.04)
    assert cal.digits["index"].close_s == pytest.approx(truth["index"][1], abs=0.04)


def test_driver_state_carries_the_estimate_through_an_obstacle() -> None:
    world = SimWorld(seed=2)
    world.obstacles["index"] = 0.5
    with handctl.open_hand("sim://robolimb", world=world) as hand:
        hand.enable()
        hand.move_digit("index", DigitMotion.CLOSE, duration_s=1.0)
        for _ in range(60):
            world.advance(0.02)
            hand.heartbeat()
        state = hand.read()
    assert state.closure[1] == pytest.approx(0.5, abs=0.03)


def test_experiment_one_without_and_with_obstacle() -> None:
    free = run_listener_experiment(80, seed=1)
    blocked = run_listener_experiment(80, seed=1, obstacle="index")
    assert free == run_listener_experiment(80, seed=1)  # same seed, same figures
    assert set(free["digits"]) == {"thumb", "index", "middle", "ring", "little", "rotator"}
    for d, v in free["digits"].items():
        assert v["moves"] > 40 and v["within_5deg"] > 0.85 and v["mae_deg"] < 3.0, d
    # the compliant object costs the index accuracy, and only the index
    assert blocked["digits"]["index"]["mae_deg"] > free["digits"]["index"]["mae_deg"]
    assert blocked["obstacle"] == "index" and free["obstacle"] is None


def test_uncalibrated_listener_is_worse_on_a_unit_that_differs_from_table_3_2() -> None:
    cal = run_listener_experiment(60, seed=3, unit_variation=0.08)
    nominal = run_listener_experiment(60, seed=3, unit_variation=0.08, calibrate=False)
    mae = [np.mean([r["digits"][d]["mae_deg"] for d in r["digits"]]) for r in (cal, nominal)]
    assert mae[0] < mae[1]


def test_current_bursts_at_rest_do_not_move_the_estimate() -> None:
    from handctl.clock import SimClock
    from handctl.drivers.robolimb import codec
    from handctl.sim.robolimb.firmware import RoboLimbFirmware

    clock = SimClock()
    listener = CurrentListener()
    seen: list[float] = []

    def transmit(frame_id: int, data: bytes) -> None:
        fb = codec.decode_feedback(frame_id, data)
        if fb.name == "thumb":
            seen.append(fb.current_a)
        listener.update(fb.name, clock.now(), int(fb.status), fb.current_a)

    fw = RoboLimbFirmware(clock, transmit, seed=1)
    fw.faults.spurious_digits.add("thumb")
    fw.faults.spurious_rate_hz = 1.0
    fw.start()
    clock.advance(20.0)
    assert sum(c > 0 for c in seen) > 50  # the bursts were there...
    assert listener.closure("thumb") == 0.0  # ...but status said "stopped", so nothing moved
    assert fw.closure("thumb") == 0.0


def test_experiment_through_the_real_driver_scores_handstate() -> None:
    r = run_listener_experiment(15, seed=2, via_driver=True, calibration_repeats=1, digits=("index", "thumb"))
    assert r["via_driver"] and set(r["digits"]) == {"index", "thumb"}
    for v in r["digits"].values():
        assert v["moves"] + v["refused"] > 5 and v["mae_deg"] < 3.0


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(["thumb", "index", "ring", "rotator"]), st.floats(0.05, 1.5), st.floats(0.05, 1.5),
       st.floats(0.0, 0.019), st.integers(0, 2**16), st.one_of(st.none(), st.floats(0.2, 0.9)))
def test_estimate_within_two_feedback_periods(digit: str, close_s: float, open_s: float, phase: float, seed: int,
                                              obstacle: float | None) -> None:
    """Property: on a hand that matches its calibration, any close-then-open pair, with or
    without a hard obstacle in the way, is estimated to within two feedback periods of
    travel (the 20 ms sampling of start and end) plus the current's rise time at contact."""
    from handctl.clock import SimClock
    from handctl.drivers.robolimb import codec
    from handctl.sim.robolimb.firmware import RoboLimbFirmware

    clock = SimClock()
    listener = CurrentListener()

    def transmit(frame_id: int, data: bytes) -> None:
        fb = codec.decode_feedback(frame_id, data)
        listener.update(fb.name, clock.now(), int(fb.status), fb.current_a)

    fw = RoboLimbFirmware(clock, transmit, seed=seed)
    fw.start()
    fw.set_obstacle(digit, obstacle)
    number = codec.DIGIT_NUMBERS[digit]
    full = max(listener.calibration.digits[digit].open_s, listener.calibration.digits[digit].close_s)
    clock.advance(0.5 + phase)
    for motion, duration in ((DigitMotion.CLOSE, close_s), (DigitMotion.OPEN, open_s)):
        fw.receive(*codec.encode_digit_command(number, motion, 297))
        clock.advance(duration)
        fw.receive(*codec.encode_digit_command(number, DigitMotion.STOP))
        clock.advance(0.6)
        assert abs(listener.closure(digit) - fw.closure(digit)) <= (2 * 0.02 + 0.015) / full


def test_a_reversal_without_rest_is_two_motions() -> None:
    samples = [(1, 0.03)] * 15 + [(2, 0.03)] * 10 + [(0, 0.0)] * 4
    segs = feed(MotionSegmenter("index"), samples)
    assert [(s.direction, round(s.command_s, 6)) for s in segs] == [  # type: ignore[attr-defined]
        (DigitMotion.CLOSE, round(15 * P, 6)), (DigitMotion.OPEN, round(10 * P, 6))]
    listener = CurrentListener()
    for k, (s, c) in enumerate(samples):
        listener.update("index", k * P, s, c)
    assert listener.closure("index") == pytest.approx(15 * P / 1.02 - 10 * P / 1.00)


def test_sim_robolimb_joins_the_world_like_sim_hand() -> None:
    world = SimWorld(seed=0)
    with handctl.open_hand("sim://robolimb", world=world) as hand:
        assert world.hand is hand
        hand.enable()
        hand.move_digit("index", DigitMotion.CLOSE, duration_s=0.3)
        world.advance(0.5)
        assert world.hand.closure()["index"] == pytest.approx(0.3 / 1.02, abs=0.01)
        with pytest.raises(handctl.ConfigError, match="already has a hand"):
            handctl.open_hand("sim://robolimb", world=world)
    assert world.hand is None


# Table 3.2 of the thesis (seed 001, section 3.4.4), typed from the paper: open s, close s, angle deg
THESIS_TABLE_3_2 = {
    "thumb": (0.99, 0.99, 77), "rotator": (1.08, 1.08, 100), "index": (1.0, 1.02, 75),
    "middle": (1.04, 1.02, 76), "ring": (0.9, 0.9, 74), "little": (0.9, 0.92, 70),
}


def test_the_one_table_holds_the_thesis_table_3_2() -> None:
    from handctl import robolimb_table
    from handctl.listener import NOMINAL_TIMING

    assert dict(robolimb_table.TRAVEL_S) == {d: (o, c) for d, (o, c, _) in THESIS_TABLE_3_2.items()}
    assert dict(robolimb_table.RANGE_DEG) == {d: float(r) for d, (_, _, r) in THESIS_TABLE_3_2.items()}
    assert NOMINAL_TIMING == {d: (o, c, float(r)) for d, (o, c, r) in THESIS_TABLE_3_2.items()}


def test_emulated_digits_take_the_thesis_times() -> None:
    """Measured through the emulator (not read from the table): a full close at 297 ends
    in the thesis's time, to within one feedback period."""
    world = SimWorld(seed=0)
    with handctl.open_hand("sim://robolimb?watchdog_s=5", world=world) as hand:
        hand.enable()
        for digit in ("ring", "rotator"):
            hand.move_digit(digit, DigitMotion.CLOSE, 297)
            t0 = world.clock.now()
            while hand.emulator.firmware.closure(digit) < 1.0:  # type: ignore[attr-defined]
                world.advance(0.001)
            assert world.clock.now() - t0 == pytest.approx(THESIS_TABLE_3_2[digit][1], abs=0.002)
