"""The T265 backend on the real pyrealsense2 (2.53.1, Python <= 3.10).

A software T265 (``rs.software_device`` with a pose stream) on a real ``rs.context``, poses
pushed with ``rs.software_pose_frame`` into a real ``rs.syncer``; the backend reaches them
through its context / pipeline factories (the real ``rs.pipeline`` cannot see a software
device). Each numbered item of issue 19 has a test here that fails on the backend before it.
"""

from __future__ import annotations

import importlib.metadata
import inspect
import logging
import os
import re
import sys
import threading
import time
import types

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from handctl.clock import SimClock
from handctl.drivers.t265.driver import T265Fault, T265PoseTracker, check_pyrealsense2_version
from handctl.drivers.t265.library import PipelineStream
from handctl.errors import BackendUnavailableError, DeviceError, DeviceNotFoundError, DeviceTimeoutError

if os.environ.get("HANDCTL_REQUIRE_PYREALSENSE2"):  # CI's Python 3.10 run: a skip here would hide a broken install
    import pyrealsense2 as rs
else:
    rs = pytest.importorskip(
        "pyrealsense2", reason="pyrealsense2 <= 2.53.1 (the last with the T265) has wheels only for Python <= 3.10; "
                               "on 3.10: pip install 'handctl[realsense]' (and libusb-1.0-0 on Linux)")

from .real_rs import SyncerStream, add_software_t265, make_pose, push

SERIAL = "905312110116"
EPOCH_MS = 1_765_000_000_000.0


@pytest.fixture
def cam():
    """A context holding a software T265; ``cam.streams`` are the streams the backend made."""
    ctx = rs.context()
    cam = add_software_t265(rs, ctx, SERIAL)
    cam.context, cam.streams, cam.contexts_made = ctx, [], 0

    def context_factory():
        cam.contexts_made += 1
        return ctx

    def pipeline_factory(context, serial):
        assert context is ctx  # the stream starts on the context the device was listed on
        stream = SyncerStream(cam, serial)
        cam.streams.append(stream)
        return stream

    cam.factories = {"context_factory": context_factory, "pipeline_factory": pipeline_factory}
    yield cam
    for s in cam.streams:
        if s.started:
            s.stop()


def tracker(cam, clock=None, **options):
    return T265PoseTracker(clock=clock, **cam.factories, **options)


# -- 1. version check -------------------------------------------------------------------------

def test_version_comes_from_the_loaded_binary_not_package_metadata(monkeypatch):
    """The 2.53.1 wheel has no rs.__version__; a source build has no package metadata."""
    assert not hasattr(rs, "__version__") and rs.pyrealsense2.__version__ == "2.53.1"

    def no_metadata(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", no_metadata)
    assert check_pyrealsense2_version(rs) == "2.53.1"


def test_a_2_54_binary_is_refused_whatever_the_metadata_says(monkeypatch):
    """A 2.54 build installed under a 2.53.1 package name: the binary's version and the missing
    rs.tm2 (both as in the real 2.54.2 wheel) decide, not the metadata."""
    monkeypatch.setattr(importlib.metadata, "version", lambda name: "2.53.1.4623")
    too_new = types.SimpleNamespace(pyrealsense2=types.SimpleNamespace(__version__="2.54.2"),
                                    **{k: getattr(rs, k) for k in ("context", "pipeline", "config")})
    with pytest.raises(BackendUnavailableError, match=r"2\.54\.2 has no T265 support.*2\.53\.1"):
        check_pyrealsense2_version(too_new)
    assert hasattr(rs, "tm2")  # what the unknown-version check relies on


# -- 2. discovery -------------------------------------------------------------------------------

def test_a_device_without_serial_number_is_skipped_not_fatal(cam):
    """A camera in recovery mode lists without a serial; asking it for one raises in the real library."""
    recovering = add_software_t265(rs, cam.context, serial=None, name="Intel RealSense D435")
    # the real library really refuses: the old discovery died on exactly this call
    with pytest.raises(RuntimeError, match="Serial Number"):
        recovering.device.get_info(rs.camera_info.serial_number)
    # asked for another serial, discovery visits every device, the serial-less one included
    with pytest.raises(DeviceNotFoundError) as err:  # (a context lists its devices in no fixed order)
        tracker(cam, serial="111").open()
    assert "D435 without a serial number" in str(err.value) and "T265 (905312110116)" in str(err.value)
    ctx = rs.context()
    first = add_software_t265(rs, ctx, serial=None, name="Intel RealSense T265")
    cam2 = add_software_t265(rs, ctx, SERIAL)
    stream = []

    def pipeline_factory(context, serial):
        stream.append(SyncerStream(cam2, serial))
        return stream[-1]

    t = T265PoseTracker(context_factory=lambda: ctx, pipeline_factory=pipeline_factory, min_confidence=0)
    with t:
        assert t.info.serial_number == SERIAL
        push(cam2, make_pose(rs), 1, EPOCH_MS)
        assert t.read(timeout=1.0).tracker_confidence == 3
    assert first.device is not None


def test_only_a_serial_less_t265_gives_a_typed_error_naming_recovery_mode():
    ctx = rs.context()
    keep = add_software_t265(rs, ctx, serial=None)  # noqa: F841 (the context lists it while it lives)
    with pytest.raises(DeviceNotFoundError, match="recovery or firmware-update mode") as err:
        T265PoseTracker(context_factory=lambda: ctx, pipeline_factory=lambda c, s: None).open()
    assert "T265 without a serial number" in str(err.value)


def test_library_errors_while_listing_are_wrapped():
    real_error = None
    try:
        rs.pipeline(rs.context()).wait_for_frames(1)  # a genuine librealsense RuntimeError
    except RuntimeError as exc:
        real_error = exc
    assert real_error is not None

    class FailingContext:
        def query_devices(self):
            raise real_error

    with pytest.raises(DeviceError, match="could not list devices") as err:
        T265PoseTracker(context_factory=FailingContext).open()
    assert err.value.__cause__ is real_error


def test_serial_matches_with_or_without_zero_padding(cam):
    """librealsense #5614: some versions report T265 serials padded with zeros."""
    with tracker(cam, serial="0000" + SERIAL) as t:
        assert t.info.serial_number == SERIAL


# -- 3. one context, bounded retries, an error that says what to do -----------------------------

def test_listing_and_streaming_share_one_context(cam):
    with tracker(cam) as t:
        assert cam.contexts_made == 1 and len(cam.streams) == 1 and cam.streams[0].started
        assert t.info.extra["pyrealsense2"] == "2.53.1"


def test_the_real_pipeline_failing_to_start_is_retried_then_explained(cam):
    """The real rs.pipeline on this context answers "No device connected", the error users
    of #4048/#8232 see: bounded attempts on the same context, then a DeviceError saying what to do."""
    clock = SimClock()
    t = T265PoseTracker(clock=clock, context_factory=lambda: cam.context, start_attempts=3, retry_delay_s=0.5)
    with pytest.raises(DeviceError, match=r"did not start in 3 attempt\(s\) 0\.5 s apart") as err:
        t.open()
    assert isinstance(err.value.__cause__, RuntimeError) and "No device connected" in str(err.value.__cause__)
    assert "close realsense-viewer" in str(err.value) and "#4048" in str(err.value)
    assert clock.now() == pytest.approx(1.0)  # two waits between three attempts
    assert not t.is_open


def test_a_start_that_fails_once_succeeds_on_retry(cam):
    clock = SimClock()
    first = {"done": False}

    def flaky(context, serial):
        stream = SyncerStream(cam, serial)
        cam.streams.append(stream)
        if not first["done"]:
            first["done"] = True

            stream.start = PipelineStream(rs, context, serial).start  # really raises "No device connected"
        return stream

    t = T265PoseTracker(clock=clock, context_factory=lambda: cam.context, pipeline_factory=flaky, retry_delay_s=0.25)
    with t:
        assert len(cam.streams) == 2 and clock.now() == pytest.approx(0.25)
        push(cam, make_pose(rs), 1, EPOCH_MS)
        assert t.read(timeout=1.0).tracker_confidence == 3


# -- 4. restart: re-open delay, bounded start and stop ------------------------------------------

def test_reopen_waits_the_documented_delay_after_a_stop(cam):
    clock = SimClock()
    starts = []
    orig = cam.factories["pipeline_factory"]

    def recording(context, serial):
        stream = orig(context, serial)
        real_start = stream.start

        def start():
            starts.append(clock.now())
            real_start()

        stream.start = start
        return stream

    t = T265PoseTracker(clock=clock, context_factory=cam.factories["context_factory"], pipeline_factory=recording)
    assert t.config.reopen_delay_s == 0.2  # librealsense #4642: ~200 ms between stop and start
    t.open()
    clock.advance(1.0)
    t.close()
    stopped = clock.now()
    t.open()  # the software sensor really stops/closes and re-opens/starts
    push(cam, make_pose(rs), 1, EPOCH_MS)
    assert t.read(timeout=1.0).origin_reset
    t.close()
    assert starts[1] - stopped == pytest.approx(0.2)
    assert [s.stops for s in cam.streams] == [1, 1]


def test_a_hanging_start_raises_instead_of_hanging(cam):
    release = threading.Event()

    def hanging(context, serial):
        stream = SyncerStream(cam, serial)
        stream.start = lambda: release.wait(10)
        return stream

    t = T265PoseTracker(context_factory=lambda: cam.context, pipeline_factory=hanging, start_timeout_s=0.2)
    began = time.monotonic()
    try:
        with pytest.raises(DeviceTimeoutError, match=r"start did not return within 0\.2 s.*#6272"):
            t.open()
        assert time.monotonic() - began < 5
        assert not t.is_open
    finally:
        release.set()


def test_a_hanging_stop_does_not_hang_close(cam, caplog):
    release = threading.Event()
    t = tracker(cam, stop_timeout_s=0.2)
    t.open()
    cam.streams[0].stop = lambda: release.wait(10)
    try:
        with caplog.at_level(logging.WARNING, logger="handctl.drivers.t265.driver"):
            t.close()
        assert not t.is_open and "did not return within 0.2 s" in caplog.text
    finally:
        release.set()


# -- 5. stalls, disconnects, spinning, origin resets --------------------------------------------

@pytest.mark.timeout(20)
def test_a_silent_t265_is_reported_as_a_stall_not_waited_on_for_ever(cam):
    """read(timeout=None) on a stream that sends nothing (#6362): the real syncer times out call
    after call; the backend gives up after stall_timeout_s and says so."""
    with tracker(cam, stall_timeout_s=0.3, frame_timeout_s=0.1, min_confidence=0) as t:
        began = time.monotonic()
        with pytest.raises(DeviceTimeoutError, match="stalled.*#6362"):
            t.read()
        assert 0.25 < time.monotonic() - began < 3
        assert t.fault is T265Fault.STALLED
        push(cam, make_pose(rs), 1, EPOCH_MS)  # the camera comes back
        assert t.read().tracker_confidence == 3 and t.fault is None


@pytest.mark.timeout(20)
def test_a_pipeline_that_dropped_its_state_is_a_disconnect_and_is_not_spun_on(cam):
    """After a failed reconnect the real pipeline is no longer started, and every
    wait_for_frames raises at once: one call, a DeviceError naming the cause, no busy loop."""
    dead = rs.pipeline(cam.context)  # a real pipeline in the state a failed reconnect leaves
    calls = []

    def lost(context, serial):
        stream = SyncerStream(cam, serial)
        cam.streams.append(stream)

        def wait(timeout_ms):
            calls.append(timeout_ms)
            if len(calls) > 1000:
                raise KeyboardInterrupt("read() is spinning on wait_for_frames")
            return dead.wait_for_frames(timeout_ms)

        stream.wait_for_frames = wait
        return stream

    t = T265PoseTracker(context_factory=lambda: cam.context, pipeline_factory=lost)
    with t:
        with pytest.raises(DeviceError, match="disconnected.*cannot be called before start") as err:
            t.read()
        assert not isinstance(err.value, DeviceTimeoutError)  # a disconnect is not a timeout
        assert t.fault is T265Fault.DISCONNECTED and len(calls) == 1
        with pytest.raises(DeviceError, match="disconnected"):
            t.read(timeout=5.0)
        assert len(calls) == 1  # latched: the library is not asked again until open()


def test_a_restarted_stream_flags_the_new_origin(cam):
    """A successful reconnect restarts tracking: frame numbers start again and positions are
    relative to a new origin; the pose stream says so."""
    with tracker(cam, min_confidence=0) as t:
        for n in (1, 2, 3):
            push(cam, make_pose(rs, translation=(0.0, 0.0, -0.1 * n)), n, EPOCH_MS + 5 * n)
            before = t.read(timeout=1.0)
        stream = cam.streams[0]
        stream.stop()
        stream.start()  # what the pipeline does inside wait_for_frames after a reconnect
        push(cam, make_pose(rs, translation=(0.0, 0.0, 0.0)), 1, EPOCH_MS + 500)
        after = t.read(timeout=1.0)
    assert not before.origin_reset and after.origin_reset
    assert after.timestamp >= before.timestamp


# -- also: camera timestamps, frames missed, zero quaternion ----------------------------------------

def test_pose_timestamps_are_the_cameras_mapped_to_the_clock(cam):
    clock = SimClock(100.0)
    delays_ms = [1.0, 3.5, 2.0, 4.0]  # the first is the least delay
    with tracker(cam, clock=clock, min_confidence=0) as t:
        stamps, arrivals = [], []
        for n, delay in enumerate(delays_ms):
            clock.advance_to(100.0 + 0.005 * n + delay / 1000)
            push(cam, make_pose(rs), n + 1, EPOCH_MS + 5.0 * n)
            stamps.append(t.read(timeout=1.0).timestamp)
            arrivals.append(clock.now())
    assert np.allclose(np.diff(stamps), 0.005, atol=1e-9)  # the camera's 5 ms, not the arrival jitter
    assert all(s <= a + 1e-12 for s, a in zip(stamps, arrivals))
    assert stamps[0] == pytest.approx(100.001)


def test_frames_missed_from_frame_numbers(cam):
    with tracker(cam, min_confidence=0) as t:
        for n in (1, 2, 5):  # 3 and 4 lost on the way
            push(cam, make_pose(rs), n, EPOCH_MS + 5 * n)
            t.read(timeout=1.0)
        assert t.frames_missed == 2
        for n in (6, 7, 8):  # pushed faster than read: the syncer keeps the latest
            push(cam, make_pose(rs), n, EPOCH_MS + 5 * n)
        t.read(timeout=1.0)
        assert t.frames_missed == 4 and t.frames_read == 4


def test_a_zero_quaternion_does_not_raise_out_of_read(cam):
    """rs.pose()'s rotation is (0, 0, 0, 0) until tracking starts."""
    default = rs.pose()
    assert (default.rotation.x, default.rotation.y, default.rotation.z, default.rotation.w) == (0, 0, 0, 0)
    with tracker(cam, min_confidence=0) as t:
        push(cam, default, 1, EPOCH_MS)
        p = t.read(timeout=1.0)
        assert not p.confident and np.allclose(p.orientation_xyzw, [0, 0, 0, 1])
        q = Rotation.from_rotvec([0, 0.3, 0]).as_quat()  # a real rotation afterwards converts as usual
        push(cam, make_pose(rs, rotation_xyzw=tuple(q)), 2, EPOCH_MS + 5)
        p = t.read(timeout=1.0)
        assert p.confident and np.allclose(Rotation.from_quat(p.orientation_xyzw).as_rotvec(), [0, 0, 0.3])


def test_conversion_on_real_pose_frames(cam):
    """Position x=-Z, y=-X, z=Y as the ROS driver does; the palm offset moves with v + w x (R p)."""
    with tracker(cam, min_confidence=0, mount_position_m=(0.1, 0.0, 0.0)) as t:
        push(cam, make_pose(rs, translation=(0.2, 0.3, -0.5), velocity=(0.0, 0.0, -1.0),
                            angular_velocity=(0.0, 1.0, 0.0)), 1, EPOCH_MS)
        p = t.read(timeout=1.0)
    assert np.allclose(p.position_m, [0.5 + 0.1, -0.2, 0.3])
    assert np.allclose(p.angular_velocity_rad_s, [0, 0, 1.0])
    assert np.allclose(p.velocity_m_s, [1.0, 0.1, 0.0])  # v + w x r = (1,0,0) + (0,0,1) x (0.1,0,0)


# -- the fake is checked against the real library ----------------------------------------------------

def test_fake_matches_the_real_library():
    from .fake_rs import make_fake_rs, pose, quaternion, vector

    fake = make_fake_rs(SimClock(), lambda t: pose())
    for path in ("context", "config", "pipeline", "tm2", "stream.pose", "camera_info.name", "camera_info.serial_number",
                 "timestamp_domain.global_time", "pyrealsense2.__version__", "pose", "vector", "quaternion"):
        for module in (rs, fake):
            obj = module
            for part in path.split("."):
                obj = getattr(obj, part)
    for cls, real in ((fake.context, rs.context), (fake.config, rs.config), (fake.pipeline, rs.pipeline)):
        used = [n for n in vars(cls) if not n.startswith("_")]
        assert used and all(hasattr(real, n) for n in used), (cls, used)
    for name in ("supports", "get_info"):
        assert hasattr(rs.device, name)
    for name in ("get_pose_data", "get_frame_number", "get_timestamp", "get_frame_timestamp_domain"):
        assert hasattr(rs.pose_frame, name)
    assert hasattr(rs.composite_frame, "get_pose_frame")
    # defaults: all-zero quaternion and pose, wait_for_frames(timeout_ms=5000)
    rq, fq = rs.quaternion(), quaternion()
    assert (rq.x, rq.y, rq.z, rq.w) == (fq.x, fq.y, fq.z, fq.w) == (0, 0, 0, 0)
    rp, fp = rs.pose(), pose()
    assert (rp.tracker_confidence, rp.mapper_confidence) == (fp.tracker_confidence, fp.mapper_confidence)
    assert (rs.vector().x, vector().x) == (0, 0)
    real_default = re.search(r"timeout_ms: int = (\d+)", rs.pipeline.wait_for_frames.__doc__)
    assert int(real_default.group(1)) == inspect.signature(fake.pipeline.wait_for_frames).parameters["timeout_ms"].default
    assert not hasattr(rs, "__version__") and not hasattr(fake, "__version__")
    # the messages the backend tells apart
    ctx = rs.context()
    for call, expected in ((lambda p: p.wait_for_frames(1), "wait_for_frames cannot be called before start()"),
                           (lambda p: p.stop(), "stop() cannot be called before start()")):
        for pipe in (rs.pipeline(ctx), fake.pipeline()):
            with pytest.raises(RuntimeError, match=re.escape(expected)):
                call(pipe)
    for module, context in ((rs, ctx), (make_fake_rs(SimClock(), lambda t: pose(), devices=()), None)):  # no such device (the real start() waits 15 s to say so)
        with pytest.raises(RuntimeError, match="No device connected"):
            cfg_ = module.config()
            cfg_.enable_device(SERIAL)
            cfg_.enable_stream(module.stream.pose)
            cfg_.resolve(module.pipeline_wrapper(module.pipeline(context)))


def test_info_with_no_t265_says_what_to_check(capsys):
    """`handctl info t265://` on this machine (no camera): one line naming what to check."""
    from handctl.cli import main

    if len(rs.context().query_devices()):
        pytest.skip("a RealSense camera is attached to this machine")
    assert main(["info", "t265://"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "no T265 found" in err and "rs-enumerate-devices" in err and "udev" in err


def test_runs_on_python_3_10_or_older():
    assert sys.version_info[:2] <= (3, 10)
