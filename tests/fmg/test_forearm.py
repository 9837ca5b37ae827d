"""The simulated forearm: MCI force directions, payload, placement, and the sim://fsr fake on it."""

import numpy as np
import pytest

import handctl
from handctl.errors import CommandRangeError, ConfigError
from handctl.sim import SimWorld
from handctl.sim.forearm import CLOSE, GRASP, OBJECTS, OPEN, REST, Forearm, ForearmSubject, TaskScript

SUBJECT = ForearmSubject()  # the nominal subject


def forearm(script: TaskScript, placement: str = "A", seed: int = 0) -> Forearm:
    return Forearm(SUBJECT, script, np.random.default_rng(seed), placement=placement)


def band_change(fa: Forearm, t0: float, t1: float) -> tuple[float, float]:
    """Net force change of (SBe, SBw) between two instants, N."""
    d = fa.force_n([t1])[0] - fa.force_n([t0])[0]
    return float(d[:8].sum()), float(d[8:].sum())


def test_closing_loads_the_elbow_and_unloads_the_wrist_and_opening_reverses_it() -> None:
    script = TaskScript().hold(1.0).move(1.0, 0.6).hold(1.0).move(0.0, 0.6).hold(1.0)
    fa = forearm(script)
    elbow, wrist = band_change(fa, 0.9, 1.7)
    assert elbow > 1.0 and wrist < -0.3
    elbow, wrist = band_change(fa, 2.5, 3.3)
    assert elbow < -1.0 and wrist > 0.3
    assert list(fa.labels([0.5, 1.3, 2.0, 2.9, 3.5])) == [REST, CLOSE, REST, OPEN, REST]


def test_grasp_raises_both_bands_and_more_for_a_heavier_payload() -> None:
    rises = []
    for name in ("1.2kg", "2.3kg", "3.4kg"):
        obj = OBJECTS[name]
        script = TaskScript().hold(1.0).move(obj.closure, 0.5).grasp(obj, SUBJECT.grip_effort(obj.mass_kg), 0.5).hold(1.0)
        fa = forearm(script)
        elbow, wrist = band_change(fa, 1.5, 2.3)
        assert elbow > 0 and wrist > 0
        assert fa.labels([1.7])[0] == GRASP
        assert fa.grasped(2.5) == (True, obj.mass_kg)
        rises.append(elbow)
    assert rises[0] < rises[1] < rises[2]


def test_placement_rotates_which_sensors_respond() -> None:
    script = TaskScript().hold(1.0).move(1.0, 0.6).hold(1.0)
    a, c = forearm(script, "A", seed=1), forearm(script, "C", seed=1)
    assert not np.allclose(a.flex_n, c.flex_n)
    with pytest.raises(ValueError, match="placement"):
        forearm(script, "D")


def test_sim_fsr_samples_do_not_depend_on_how_they_are_read() -> None:
    def sample(skip: bool) -> np.ndarray:
        world = SimWorld(seed=3)
        with handctl.open_fsr("sim://fsr", world=world) as fsr:
            if skip:  # nothing read for 1.2345 s, then everything in 10-sample blocks
                world.advance(1.2345)
                first = fsr.read()
                assert first.timestamp == pytest.approx(0.001) and first.n_samples == 1230
                volts = np.vstack([first.voltage_v, fsr.read().voltage_v])
                return volts[1233]  # sample 1234
            fsr.close()
        with handctl.open_fsr("sim://fsr?block_samples=1", world=SimWorld(seed=3)) as fsr:
            frames = [fsr.read() for _ in range(1234)]  # samples 1..1234, one by one
            return frames[-1].voltage_v[0]

    np.testing.assert_array_equal(sample(True), sample(False))


def test_excitation_changes_what_the_sensors_read() -> None:
    world = SimWorld(seed=2)
    world.extensions["forearm"] = forearm(TaskScript().hold(10.0))
    with handctl.open_fsr("sim://fsr?excitation_v=0.05", world=world) as fsr:
        low = np.vstack([fsr.read().voltage_v for _ in range(20)]).mean(axis=0)  # 200 samples
        fsr.set_excitation("SBe", 0.1)
        frame = fsr.read()
        high = np.vstack([frame.voltage_v] + [fsr.read().voltage_v for _ in range(19)]).mean(axis=0)
        assert np.all(frame.excitation_v[:8] == 0.1) and np.all(frame.excitation_v[8:] == 0.05)
        np.testing.assert_allclose(high[:8], 2 * low[:8], rtol=0.03)  # Vout is proportional to Vin
        np.testing.assert_allclose(high[8:], low[8:], rtol=0.03)
        with pytest.raises(CommandRangeError):
            fsr.set_excitation("SBe", 0.0)


def test_sensor_counts_must_match_the_worlds_forearm() -> None:
    world = SimWorld(seed=2)
    world.extensions["forearm"] = forearm(TaskScript().hold(1.0))
    with pytest.raises(ConfigError, match="wears 8\\+4"):
        handctl.open_fsr("sim://fsr?elbow_sensors=6", world=world)


def test_the_original_url_form_still_opens() -> None:
    url = "sim://fsr?sample_rate_hz=1000&excitation_v=0.1&seed=0"
    with handctl.open_fsr(url, world=SimWorld(seed=0)) as fsr:
        frame = fsr.read()
    assert frame.voltage_v.shape == (10, 12) and np.all(frame.excitation_v == 0.1)


def test_slow_motions_are_missed_more_often_as_the_paper_warns() -> None:
    from dataclasses import replace

    from handctl.fmg import ThresholdClassifier, extract

    def motion_recall(speed: float) -> float:
        world = SimWorld(seed=8)
        subject = replace(SUBJECT, speed=speed)
        script = TaskScript().cue("rest", 7.0, subject, tone=1.0).cue("open", 2.0, subject)
        script.open_close_trials(4, subject, np.random.default_rng(8))
        fa = Forearm(subject, script, np.random.default_rng(8))
        world.extensions["forearm"] = fa
        with handctl.open_fsr("sim://fsr?excitation_v=0.1", world=world) as fsr:
            n = int(script.end_s * 1000) - 10
            blocks = [fsr.read().voltage_v for _ in range(-(-n // 10))]
            volts = np.vstack(blocks)[:n]
        f = extract(volts)
        t = (f.end_sample - 125) / 1000.0
        rest = (f.end_sample > 2000) & (f.end_sample <= 7000)
        clf = ThresholdClassifier().fit(f.slope[rest])
        live = f.end_sample > 7500
        truth, pred = fa.labels(t[live]), clf.predict(f.slope[live])
        moving = truth != REST
        return float(np.mean(pred[moving] == truth[moving]))

    assert motion_recall(0.45) < motion_recall(1.5) - 0.15
