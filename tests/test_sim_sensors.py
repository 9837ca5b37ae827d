"""The in-process sensor fakes: timing, shared world, determinism."""

import numpy as np
import pytest

import handctl
from handctl.errors import DeviceTimeoutError
from handctl.sim import Contraction, SimSubject, SimWorld
from handctl.types import DigitMotion


def test_emg_chunks_are_contiguous_and_advance_the_clock() -> None:
    world = SimWorld(seed=1)
    emg = handctl.open_emg("sim://emg?channels=2&block_samples=10", world=world)
    a, b = emg.read(), emg.read()
    assert a.n_samples == 10 and b.timestamp == pytest.approx(a.timestamp + 0.01)
    assert world.now() == pytest.approx(0.02)
    world.advance(0.055)  # 5 more complete blocks are waiting
    c = emg.read()
    assert c.n_samples == 50 and c.timestamp == pytest.approx(0.02)


def test_emg_read_times_out_without_losing_samples() -> None:
    world = SimWorld(seed=1)
    emg = handctl.open_emg("sim://emg?block_samples=100", world=world)
    with pytest.raises(DeviceTimeoutError):
        emg.read(timeout=0.05)
    assert world.now() == pytest.approx(0.05)
    chunk = emg.read(timeout=0.2)
    assert chunk.timestamp == 0.0 and chunk.n_samples == 100


def test_emg_amplitude_follows_the_subject() -> None:
    world = SimWorld(seed=2)
    world.subject = SimSubject(world.rng("s"), contractions=[Contraction(1.0, 2.0, 1.0)])
    emg = handctl.open_emg("sim://emg", world=world)
    chunks = [emg.read() for _ in range(150)]  # 3 s
    x = np.concatenate([c.samples_v for c in chunks])[:, 0]
    rest, active = np.sqrt(np.mean(x[200:900] ** 2)), np.sqrt(np.mean(x[1200:1900] ** 2))
    assert active > 20 * rest
    assert active == pytest.approx(5e-4, rel=0.15)


def test_emg_samples_do_not_depend_on_read_pattern() -> None:
    def record(step: float) -> np.ndarray:
        world = SimWorld(seed=5)
        emg = handctl.open_emg("sim://emg", world=world)
        out = []
        while world.now() < 1.0 - 1e-9:
            world.advance(step)
            out.append(emg.read().samples_v)
        return np.concatenate(out)

    np.testing.assert_array_equal(record(0.02), record(0.1))


def test_sensors_sample_and_hold_at_their_period() -> None:
    world = SimWorld(seed=1)
    prox = handctl.open_proximity("sim://proximity?period_s=0.01", world=world)
    first = prox.read()
    assert first.timestamp == pytest.approx(0.01)
    world.advance(0.035)  # three periods pass: the newest sample is returned, older ones dropped
    assert prox.read().timestamp == pytest.approx(0.04)
    with pytest.raises(DeviceTimeoutError):
        prox.read(timeout=0.001)


def test_proximity_sees_the_fake_hand_close() -> None:
    world = SimWorld(seed=1)
    world.object_distance_mm = 80.0
    hand = handctl.open_hand("sim://hand?watchdog_s=5", world=world)
    prox = handctl.open_proximity("sim://proximity?noise_mm=0", world=world)
    open_d = prox.read().distance_mm.copy()
    hand.enable()
    hand.move_digit("index", DigitMotion.CLOSE, 297)
    world.advance(0.51)
    closed = prox.read()
    on_index = np.array([d == "index" for d in prox.sensor_digits])
    np.testing.assert_allclose(open_d, 80.0)
    np.testing.assert_allclose(closed.distance_mm[on_index], 80.0 * (1 - 0.8 * 0.5), rtol=1e-3)
    np.testing.assert_allclose(closed.distance_mm[~on_index], 80.0)


def test_proximity_reports_no_target_beyond_range() -> None:
    world = SimWorld(seed=1)
    world.object_distance_mm = float("inf")
    frame = handctl.open_proximity("sim://proximity", world=world).read()
    assert not frame.valid.any() and np.isnan(frame.distance_mm).all() and (frame.status == 7).all()


def test_fsr_voltage_rises_with_grip_and_excitation() -> None:
    from handctl.sim.forearm import OBJECTS, Forearm, ForearmSubject, TaskScript

    world = SimWorld(seed=4)
    subject, obj = ForearmSubject(), OBJECTS["3.4kg"]
    script = TaskScript().hold(0.5).move(obj.closure, 0.4).grasp(obj, subject.grip_effort(obj.mass_kg), 0.5).hold(5.0)
    world.extensions["forearm"] = Forearm(subject, script, world.rng("donning"))
    fsr = handctl.open_fsr("sim://fsr?excitation_v=0.05", world=world)
    rest = fsr.read().voltage_v.mean(axis=0)
    world.advance(1.5)  # the isometric grip presses on every sensor of both bands
    active = fsr.read().voltage_v[-10:].mean(axis=0)  # the newest block: everything since, in one read
    assert np.all(active > rest)
    fsr.set_excitation("SBe", 0.1)
    doubled = fsr.read()
    n_e = sum(1 for c in fsr.info.channels if c.startswith("SBe"))
    assert np.all(doubled.excitation_v[:n_e] == 0.1) and np.all(doubled.excitation_v[n_e:] == 0.05)
    volts = doubled.voltage_v.mean(axis=0)
    assert np.all(volts[:n_e] >= np.minimum(1.8 * active[:n_e], 4.99))  # until the ADC saturates


def test_pose_follows_the_wrist_path_with_small_error() -> None:
    world = SimWorld(seed=1)
    pose = handctl.open_pose("sim://pose", world=world)
    errors = []
    for _ in range(800):  # one 4 s reach cycle at 200 Hz
        p = pose.read()
        truth, _ = world.wrist_path(p.timestamp)
        errors.append(np.linalg.norm(p.position_m - truth))
    assert max(errors) < 0.01 and np.mean(errors) > 0  # mm-level noise and drift, never exact


def test_camera_renders_an_attached_scene() -> None:
    world = SimWorld(seed=1)
    world.extensions["camera_scene"] = lambda t, rng, w, h: np.full((h, w, 3), 200, dtype=np.uint8)
    cam = handctl.open_camera("sim://camera?width=32&height=16", world=world)
    frame = cam.read()
    assert frame.shape == (16, 32, 3) and int(frame.image.min()) == 200


def test_device_streams_are_independent_of_each_other() -> None:
    """Opening another device does not change what an existing one produces."""
    def emg_only(extra: bool) -> np.ndarray:
        world = SimWorld(seed=9)
        emg = handctl.open_emg("sim://emg", world=world)
        if extra:
            handctl.open_fsr("sim://fsr", world=world).read()
        return np.concatenate([emg.read().samples_v for _ in range(10)])

    np.testing.assert_array_equal(emg_only(False), emg_only(True))


def test_counter_rng_streams_of_neighbouring_counters_do_not_overlap() -> None:
    # Philox 4x64 yields four 64-bit words per counter step: with the index in the bottom
    # word, stream k + 1 was stream k shifted by four values, so neighbouring blocks of a
    # fake shared most of their noise. Look for any shared value across 64 neighbours.
    from handctl.sim.fakes.base import counter_rng

    draws = [counter_rng(1234, k).integers(0, 2**63, 256) for k in range(64)]
    seen: set[int] = set()
    for d in draws:
        values = set(d.tolist())
        assert not values & seen
        seen |= values
