"""T265 backend against a fake pyrealsense2 on a SimClock (the real library cannot simulate
time); ``test_real_pyrealsense2.py`` runs the backend on the real library."""

from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import handctl
from handctl.clock import SimClock
from handctl.drivers.t265.driver import T265_TO_WORLD, T265Fault, T265PoseTracker, t265_to_world
from handctl.errors import BackendUnavailableError, DeviceNotFoundError, DeviceTimeoutError
from handctl.interfaces import PoseTracker

from .fake_rs import pose, quaternion, vector


def walk_forward(t):
    """The wearer walks forward (T265 -Z) at 0.5 m/s, turning left (about +Y) slowly;
    confidence drops to low after 0.05 s."""
    yaw = 0.2 * t
    q = Rotation.from_rotvec([0, yaw, 0]).as_quat()
    return pose(vector(0.0, 0.0, -0.5 * t), vector(0.0, 0.0, -0.5), vector(), quaternion(*q),
                vector(0.0, 0.2, 0.0), vector(), 3 if t < 0.05 else 1, 2)


@pytest.fixture
def fake(monkeypatch):
    from .fake_rs import make_fake_rs

    clock = SimClock()

    def install(**kw):
        rs = make_fake_rs(clock, kw.pop("trajectory", walk_forward), **kw)
        monkeypatch.setitem(sys.modules, "pyrealsense2", rs)
        return rs

    return clock, install


def test_poses_in_handctl_frame_with_confidence_flags(fake):
    clock, install = fake
    install()
    with T265PoseTracker(clock=clock, min_confidence=2) as tracker:
        assert isinstance(tracker, PoseTracker)
        assert tracker.info.serial_number == "905312110116"
        poses = [tracker.read() for _ in range(20)]
    p = poses[-1]
    t = p.timestamp
    assert np.allclose(p.position_m, [0.5 * t, 0.0, 0.0])  # forward is +x
    assert np.allclose(p.velocity_m_s, [0.5, 0.0, 0.0])
    assert np.allclose(p.angular_velocity_rad_s, [0.0, 0.0, 0.2])  # turning left is +z
    assert np.allclose(Rotation.from_quat(p.orientation_xyzw).as_rotvec(), [0, 0, 0.2 * t])
    assert [q.confident for q in poses] == [q.tracker_confidence >= 2 for q in poses]
    assert poses[0].confident and not p.confident and p.mapper_confidence == 2
    assert np.allclose(np.diff([q.timestamp for q in poses]), 0.005)


def test_serial_selection_and_missing_device(fake):
    clock, install = fake
    rs = install(devices=(("Intel RealSense D435", "111"), ("Intel RealSense T265", "222")))
    with handctl.open_pose("t265://222?min_confidence=3", clock=clock) as tracker:
        assert tracker.info.serial_number == "222" and tracker.info.backend == "t265://222"
        tracker.read()
    assert rs.stopped == ["222"]
    with pytest.raises(DeviceNotFoundError, match="D435"):
        handctl.open_pose("t265://333", clock=clock)
    install(devices=(("Intel RealSense D435", "111"),))
    with pytest.raises(DeviceNotFoundError, match="no T265"):
        T265PoseTracker(clock=clock).open()


def test_too_new_pyrealsense2_names_the_version_to_install(fake):
    clock, install = fake
    install(version="2.54.2")
    with pytest.raises(BackendUnavailableError, match=r"2\.53\.1") as err:
        T265PoseTracker(clock=clock).open()
    assert err.value.extra == "realsense"
    assert "2.54.2" in str(err.value)


def test_library_without_the_t265_extension_is_refused(fake):
    """A build whose version cannot be read is judged by what it contains: 2.54 removed rs.tm2."""
    clock, install = fake
    install(version="", has_tm2=False)
    with pytest.raises(BackendUnavailableError, match=r"rs\.tm2.*2\.53\.1"):
        T265PoseTracker(clock=clock).open()


def test_recovery_mode_t265_is_named(fake):
    clock, install = fake
    install(devices=(("Intel RealSense T265", None),))
    with pytest.raises(DeviceNotFoundError, match="recovery or firmware-update mode"):
        T265PoseTracker(clock=clock).open()


def test_missing_pyrealsense2(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)  # import now raises ImportError
    with pytest.raises(BackendUnavailableError, match=r"2\.53\.1") as err:
        T265PoseTracker().open()
    assert err.value.extra == "realsense"


def test_a_pyrealsense2_without_libusb_says_so(monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_libusb(name, *args, **kwargs):
        if name == "pyrealsense2":  # the message CPython gives when the .so's dependency is absent
            raise ImportError("libusb-1.0.so.0: cannot open shared object file: No such file or directory")
        return real_import(name, *args, **kwargs)

    monkeypatch.delitem(sys.modules, "pyrealsense2", raising=False)
    monkeypatch.setattr(builtins, "__import__", no_libusb)
    with pytest.raises(BackendUnavailableError, match="apt-get install libusb-1.0-0"):
        T265PoseTracker().open()


@pytest.mark.skipif(importlib.util.find_spec("pyrealsense2") is not None, reason="pyrealsense2 is installed")
def test_registry_reports_the_missing_extra():
    with pytest.raises(BackendUnavailableError, match="realsense"):
        handctl.open_pose("t265://")


@pytest.mark.parametrize("python, advice, not_advised", [
    ((3, 10, 13, "final", 0), "pip install 'handctl[realsense]'", "installs nothing"),
    ((3, 13, 0, "final", 0), "has no release for Python 3.13, so 'handctl[realsense]' installs nothing here; "
                             "use a Python <= 3.10 environment", "pip install 'handctl[realsense]'"),
])
def test_install_advice_fits_the_running_python(monkeypatch, python, advice, not_advised):
    """The realsense extra is empty on 3.11+ (pyrealsense2 <= 2.53.1 has no wheels there):
    advising it would install nothing."""
    from handctl.registry import find_backend, parse_url

    monkeypatch.setattr(sys, "version_info", python)
    hint = find_backend(parse_url("t265://")).install_hint()
    assert advice in hint and not_advised not in hint


@pytest.mark.skipif(importlib.util.find_spec("pyrealsense2") is not None, reason="pyrealsense2 is installed")
def test_cli_without_pyrealsense2_says_what_works_on_this_python(capsys):
    from handctl.cli import main

    assert main(["info", "t265://"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "pyrealsense2" in err
    assert main(["devices"]) == 0
    row = next(line for line in capsys.readouterr().out.splitlines() if "t265://" in line)
    if sys.version_info[:2] > (3, 10):
        assert "Python <= 3.10" in err and "installs nothing" in err
        assert "pip install 'handctl[realsense]'" not in row and "installs nothing" in row
    else:
        assert "pip install 'handctl[realsense]'" in row


def test_timeout(fake):
    clock, install = fake
    install(stall=True)
    with T265PoseTracker(clock=clock, stall_timeout_s=2.0) as tracker:
        with pytest.raises(DeviceTimeoutError, match="no pose within 0.05 s"):
            tracker.read(timeout=0.05)
        assert tracker.fault is None  # a short timeout is not a stall
        t0 = clock.now()
        with pytest.raises(DeviceTimeoutError, match="stalled") as err:
            tracker.read()  # timeout=None: bounded by stall_timeout_s, not for ever
        assert tracker.fault is T265Fault.STALLED and "6362" in str(err.value)
        assert 2.0 <= clock.now() - t0 <= 2.0 + tracker.config.frame_timeout_s


def test_timestamps_are_the_cameras_own_mapped_to_the_clock(fake):
    """Poses captured every 5 ms arrive with USB/scheduling jitter: the stamps keep the
    camera's 5 ms spacing, never lie after the arrival, and sit on the backend clock."""
    clock, install = fake
    jitter_ms = [0.4, 2.9, 1.1, 3.7, 0.8, 2.2, 1.5, 0.9]  # first one is the least delay
    install(latency_s=lambda k: jitter_ms[k % len(jitter_ms)] / 1000)
    with T265PoseTracker(clock=clock, min_confidence=0) as tracker:
        stamps, arrivals = [], []
        for _ in range(8):
            stamps.append(tracker.read().timestamp)
            arrivals.append(clock.now())
    assert np.allclose(np.diff(stamps), 0.005, atol=1e-9)
    assert not np.allclose(np.diff(arrivals), 0.005, atol=1e-4)  # the arrivals do jitter
    assert all(s <= a + 1e-12 for s, a in zip(stamps, arrivals))
    assert stamps[0] == pytest.approx(arrivals[0])  # the least-delayed frame fixes the mapping


def test_frames_missed_counted_from_frame_numbers(fake):
    clock, install = fake
    rs = install(drop=lambda k: k in (3, 4, 9))
    with T265PoseTracker(clock=clock, min_confidence=0) as tracker:
        poses = [tracker.read() for _ in range(8)]
        assert tracker.frames_missed == 3 and tracker.frames_read == 8
    assert [p.origin_reset for p in poses] == [True] + [False] * 7
    assert np.allclose(np.diff([p.timestamp for p in poses]), [0.005, 0.005, 0.015, 0.005, 0.005, 0.005, 0.01])
    assert rs.stopped == ["905312110116"]


def test_close_is_idempotent(fake):
    clock, install = fake
    rs = install()
    tracker = T265PoseTracker(clock=clock)
    tracker.open()
    tracker.close()
    tracker.close()
    assert rs.stopped == ["905312110116"]


unit_quats = st.lists(st.floats(-1, 1, allow_nan=False), min_size=4, max_size=4).filter(
    lambda q: np.linalg.norm(q) > 0.1)
vectors = st.lists(st.floats(-10, 10, allow_nan=False), min_size=3, max_size=3)


@given(unit_quats, vectors, vectors)
def test_conversion_commutes_with_rotation(q, v, p):
    """A body-fixed direction v (T265 axes) seen in the world: converting the pose and the
    direction gives the same world vector as rotating in T265 axes and then converting."""
    pos, qw, vel, _ = t265_to_world(p, q, v)
    c = T265_TO_WORLD
    expected = c @ Rotation.from_quat(q).apply(v)
    assert np.allclose(Rotation.from_quat(qw).apply(c @ np.asarray(v)), expected, atol=1e-9)
    assert np.allclose(pos, c @ np.asarray(p)) and np.allclose(vel, c @ np.asarray(v))
    assert qw[3] >= 0 and np.isclose(np.linalg.norm(qw), 1.0)


def test_axes():
    c = T265_TO_WORLD
    assert np.allclose(c @ [0, 0, -1], [1, 0, 0])  # T265 forward (-Z) -> world x
    assert np.allclose(c @ [-1, 0, 0], [0, 1, 0])  # T265 left (-X) -> world y
    assert np.allclose(c @ [0, 1, 0], [0, 0, 1])  # T265 up (Y) -> world z
    assert np.isclose(np.linalg.det(c), 1.0)


def test_mount_extrinsic_reports_the_palm(fake):
    clock, install = fake
    install()
    # palm 0.1 m below the device (world -z when the device is level)
    with handctl.open_pose("t265://?mount_position_m=0,0,-0.1&min_confidence=0", clock=clock) as tracker:
        p = tracker.read()
    t = p.timestamp
    yaw = 0.2 * t
    assert np.allclose(p.position_m, [0.5 * t, 0.0, -0.1])
    assert np.allclose(Rotation.from_quat(p.orientation_xyzw).as_rotvec(), [0, 0, yaw])
    assert np.allclose(p.velocity_m_s, [0.5, 0.0, 0.0])  # yaw about the lever axis adds nothing
    with pytest.raises(handctl.ConfigError, match="mount_position_m"):
        handctl.open_pose("t265://?mount_position_m=1,2", clock=clock)


def test_conformance_kit_on_the_fake_library(monkeypatch):
    from handctl.testing import check_backend

    from .fake_rs import make_fake_rs

    def make(seed):
        clock = SimClock()
        monkeypatch.setitem(sys.modules, "pyrealsense2", make_fake_rs(clock, walk_forward))
        return T265PoseTracker(clock=clock, min_confidence=0)

    report = check_backend(make, reads=3, timeout=0.5)
    assert report.interface == "PoseTracker"
