"""Emulation profiles: each error source of the ``thesis`` profile is present at its
documented magnitude (docs/listener.md, ``handctl.sim.robolimb.profile``), and ``ideal``
reproduces the figures the emulator gave before profiles existed."""

from __future__ import annotations

import numpy as np
import pytest

from handctl.cli.experiments.robolimb_listener import preshape_plan, run_listener_experiment
from handctl.clock import SimClock
from handctl.drivers.robolimb import codec
from handctl.errors import ConfigError, HandctlError
from handctl.sim.robolimb import Obstacle, RoboLimbFirmware
from handctl.sim.robolimb.profile import PROFILES, profile
from handctl.types import DigitMotion

THESIS = PROFILES["thesis"]
INDEX = codec.DIGIT_NUMBERS["index"]


def firmware(start: bool = True, **kwargs: object) -> tuple[RoboLimbFirmware, SimClock, list[tuple[float, int, bytes]]]:
    clock = SimClock()
    frames: list[tuple[float, int, bytes]] = []
    fw = RoboLimbFirmware(clock, lambda i, d: frames.append((clock.now(), i, d)), seed=11, **kwargs)  # type: ignore[arg-type]
    if start:
        fw.start()
    return fw, clock, frames


def closure_after(fw: RoboLimbFirmware, clock: SimClock, digit: str, seconds: float) -> float:
    """Close ``digit`` from open for ``seconds`` at velocity 297, return the closure gained."""
    fw.set_closure(digit, 0.0)
    fw.receive(*codec.encode_digit_command(codec.DIGIT_NUMBERS[digit], DigitMotion.CLOSE, 297))
    clock.advance(seconds)
    gained = fw.closure(digit)
    fw.receive(*codec.encode_digit_command(codec.DIGIT_NUMBERS[digit], DigitMotion.STOP, codec.STOP_VELOCITY))
    clock.advance(0.1)
    return gained


def test_unknown_profile_is_a_config_error() -> None:
    with pytest.raises(ConfigError) as info:
        profile("kind")
    assert isinstance(info.value, HandctlError) and "thesis" in str(info.value)


def test_speed_varies_between_motions_by_the_documented_five_percent() -> None:
    fw, clock, _ = firmware(speed_jitter=THESIS.speed_jitter)
    gains = np.array([closure_after(fw, clock, "index", 0.3) for _ in range(300)])
    assert gains.std() / gains.mean() == pytest.approx(0.05, rel=0.2)
    ideal, clock2, _ = firmware(speed_jitter=PROFILES["ideal"].speed_jitter)
    gains2 = np.array([closure_after(ideal, clock2, "index", 0.3) for _ in range(300)])
    assert gains2.std() / gains2.mean() == pytest.approx(0.02, rel=0.2)


def test_battery_takes_eight_percent_off_the_speed_per_hour() -> None:
    fw, clock, _ = firmware(start=False, battery_droop_per_h=THESIS.battery_droop_per_h)  # no feedback needed
    fresh = closure_after(fw, clock, "index", 0.3)
    clock.advance(3600.0 - clock.now())
    assert closure_after(fw, clock, "index", 0.3) / fresh == pytest.approx(0.92, abs=0.005)


def test_each_digit_already_moving_slows_a_new_motion_by_the_load_figure() -> None:
    fw, clock, _ = firmware(load_slowdown=THESIS.load_slowdown)
    alone = closure_after(fw, clock, "index", 0.3)
    for d in ("ring", "little"):
        fw.receive(*codec.encode_digit_command(codec.DIGIT_NUMBERS[d], DigitMotion.CLOSE, 297))
    loaded = closure_after(fw, clock, "index", 0.3)
    assert loaded / alone == pytest.approx(1 - 2 * 0.015, abs=0.002)


def test_a_stopped_digit_coasts_with_its_current_already_cut() -> None:
    fw, clock, frames = firmware(coast_s=THESIS.coast_s)
    fw.receive(*codec.encode_digit_command(INDEX, DigitMotion.CLOSE, 297))
    clock.advance(0.4)
    fw.receive(*codec.encode_digit_command(INDEX, DigitMotion.STOP, codec.STOP_VELOCITY))
    at_stop = fw.closure("index")
    frames.clear()
    clock.advance(0.1)
    # 20 ms at full speed: 0.02 s / 1.02 s of Table 3.2's index close time (3 % unit variation aside)
    assert fw.closure("index") - at_stop == pytest.approx(0.02 / 1.02, rel=0.1)
    index_frames = [codec.decode_feedback(i, d) for _, i, d in frames if i == codec.FEEDBACK_BASE_ID + INDEX]
    assert index_frames and all(f.current_a == 0 and int(f.status) == 0 for f in index_frames)


def test_feedback_arrives_up_to_eight_ms_late_and_one_percent_is_lost() -> None:
    fw, clock, frames = firmware()
    fw.faults.delay_jitter_s, fw.faults.drop_rate = THESIS.feedback_lag_s, THESIS.drop_rate
    clock.advance(100.0)
    lag = np.array([t % 0.02 for t, _, _ in frames])
    lag = np.where(lag > 0.019, lag - 0.02, lag)  # a frame exactly on its tick
    assert lag.min() >= -1e-9 and lag.max() <= 0.008 + 1e-9 and lag.mean() == pytest.approx(0.004, abs=0.0005)
    sent = 6 * round(100.0 / 0.02)
    assert 1 - len(frames) / sent == pytest.approx(0.01, abs=0.003)


def test_a_soft_object_keeps_moving_while_the_current_reads_blocked() -> None:
    fw, clock, frames = firmware()
    fw.set_obstacle("index", Obstacle(0.4, give=0.2, give_rate=THESIS.soft_give_rate))
    fw.receive(*codec.encode_digit_command(INDEX, DigitMotion.CLOSE, 297))
    clock.advance(0.6)  # contact at ~0.41 s
    frames.clear()
    before = fw.closure("index")
    clock.advance(0.3)
    currents = [codec.decode_feedback(i, d).current_a for _, i, d in frames if i == codec.FEEDBACK_BASE_ID + INDEX]
    assert min(currents) > 0.11  # above the listener's contact threshold: counted as blocked
    assert fw.closure("index") - before == pytest.approx(0.3 * 0.3 / 1.02, rel=0.1)


def test_thesis_trials_are_the_nine_table_3_1_preshapes_with_thumb_bursts() -> None:
    names = [name for name, _ in preshape_plan()]
    assert len(names) == 9 and "cylindrical" in names and "index_point" in names
    r = run_listener_experiment(40, seed=5, emulation="thesis", calibration_repeats=1)
    assert r["profile"] == "thesis" and r["spurious"] == ["thumb"]
    assert set(r["preshapes"]) <= set(names) and sum(r["preshapes"].values()) == 40


def test_tracker_error_adds_to_the_scored_error() -> None:
    base = PROFILES["ideal"]
    from dataclasses import replace

    noisy = replace(base, name="noisy", truth_noise_deg=2.0)
    clean = run_listener_experiment(60, seed=7, calibration_repeats=1, emulation=base)
    dirty = run_listener_experiment(60, seed=7, calibration_repeats=1, emulation=noisy)
    # |e + n| with n ~ N(0, 2 deg) and e well under a degree: about E|n| = 1.6 deg
    assert dirty["digits"]["index"]["mae_deg"] - clean["digits"]["index"]["mae_deg"] == pytest.approx(1.4, abs=0.5)


def test_ideal_reproduces_the_figures_from_before_profiles() -> None:
    # measured on main before this profile existed: seed 0, 450 trials, docs/listener.md table
    r = run_listener_experiment(450, seed=0, emulation="ideal")
    assert r["digits"]["thumb"]["within_5deg"] == pytest.approx(0.997, abs=0.001)
    assert r["digits"]["index"]["within_5deg"] == 1.0
    assert r["digits"]["index"]["mae_deg"] == pytest.approx(0.43, abs=0.005)
