"""Outlets and inlets on the real liblsl, in one process (loopback only, see conftest)."""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np
import pytest

import handctl
from handctl.drivers.lsl import Outlet
from handctl.errors import ConfigError, DeviceError, DeviceTimeoutError, UnsupportedCommandError
from handctl.sim import SimWorld


def _wait_subscribed(out: Outlet) -> None:
    assert out.wait_for_consumers(5.0), "the inlet never connected"


def test_fsr_band_round_trip(pylsl: Any, stream_name: str) -> None:
    world = SimWorld(seed=3)
    with handctl.open_fsr("sim://fsr?sample_rate_hz=100", world=world) as band, Outlet(band, name=stream_name) as out:
        url = f"lsl+fsr://{stream_name}?source_id={out.source_id}"
        sent = [band.read() for _ in range(5)]
        with handctl.open_fsr(url) as mirror:
            _wait_subscribed(out)
            time.sleep(0.1)
            for f in sent:
                out.push(f)
            got = _blocks(mirror, sum(f.n_samples for f in sent))
            assert mirror.info.channels == band.info.channels
            assert mirror.info.extra["source_id"] == out.source_id
            with pytest.raises(UnsupportedCommandError):
                mirror.set_excitation(band.info.extra["bands"][0], 0.1)
    np.testing.assert_array_equal(_samples(sent)[1], _samples(got)[1])
    np.testing.assert_array_equal(_samples(sent)[2], _samples(got)[2])
    # same machine: time_correction is ~0, so the mapped spacing is the device's spacing
    np.testing.assert_allclose(np.diff(_samples(got)[0]), np.diff(_samples(sent)[0]), atol=1e-6)


def _blocks(mirror: Any, n: int, timeout: float = 2.0) -> list[Any]:
    """FSR blocks read from ``mirror`` until they hold ``n`` samples."""
    got = [mirror.read(timeout=timeout)]
    while sum(g.n_samples for g in got) < n:
        got.append(mirror.read(timeout=timeout))
    return got


def _samples(blocks: list[Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every sample of FSR ``blocks``: times, volts, and the excitation each was taken at."""
    return (np.concatenate([b.sample_times() for b in blocks]), np.vstack([b.voltage_v for b in blocks]),
            np.vstack([np.broadcast_to(b.excitation_v, b.voltage_v.shape) for b in blocks]))


def _round_trip(url_scheme: str, device: Any, name: str, n: int = 4) -> tuple[list[Any], list[Any], Any]:
    with Outlet(device, name=name) as out:
        sent = [device.read() for _ in range(n)]
        with handctl.open(f"{url_scheme}://{name}?source_id={out.source_id}") as mirror:
            _wait_subscribed(out)
            for f in sent:
                out.push(f)
            got = [mirror.read(timeout=2.0) for _ in sent]
            info = mirror.info
    return sent, got, info


def test_proximity_round_trip_keeps_invalid_sensors(pylsl: Any, stream_name: str) -> None:
    world = SimWorld(seed=5)
    with handctl.open_proximity("sim://proximity", world=world) as prox:
        sent, got, info = _round_trip("lsl+proximity", prox, stream_name)
    assert info.interface == "ProximityArray" and info.channels == prox.info.channels
    for a, b in zip(sent, got):
        np.testing.assert_array_equal(a.valid, b.valid)
        np.testing.assert_array_equal(a.status, b.status)
        np.testing.assert_array_equal(a.distance_mm[a.valid], b.distance_mm[b.valid])


def test_pose_round_trip(pylsl: Any, stream_name: str) -> None:
    world = SimWorld(seed=6)
    with handctl.open_pose("sim://pose", world=world) as pose:
        sent, got, _ = _round_trip("lsl+pose", pose, stream_name)
    for a, b in zip(sent, got):
        for field in ("position_m", "orientation_xyzw", "velocity_m_s", "angular_velocity_rad_s"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
        assert (a.tracker_confidence, a.mapper_confidence, a.confident) == \
            (b.tracker_confidence, b.mapper_confidence, b.confident)


def test_hand_state_mirror_is_read_only(pylsl: Any, stream_name: str) -> None:
    world = SimWorld(seed=7)
    with handctl.open_hand("sim://hand", world=world) as hand:
        hand.enable()
        hand.close_all()
        world.clock.advance(0.3)
        sent, got, info = _round_trip("lsl+hand", hand, stream_name, n=3)
        with Outlet(hand, name=stream_name + "-b") as out, \
                handctl.open_hand(f"lsl+hand://{stream_name}-b?source_id={out.source_id}") as mirror:
            for command in (mirror.enable, mirror.open_all, mirror.stop, mirror.heartbeat):
                with pytest.raises(UnsupportedCommandError, match="read-only"):
                    command()
            assert not mirror.is_enabled
    assert info.digits == hand.info.digits
    for a, b in zip(sent, got):
        assert a.digits == b.digits and a.enabled == b.enabled
        np.testing.assert_array_equal(a.status, b.status)
        np.testing.assert_array_equal(a.current_a, b.current_a)
        np.testing.assert_array_equal(a.closure, b.closure)


def test_emg_outlet_feeds_the_lsl_emg_inlet(pylsl: Any, stream_name: str) -> None:
    world = SimWorld(seed=8)
    with handctl.open_emg("sim://emg?channels=2&sample_rate_hz=1000", world=world) as emg, \
            Outlet(emg, name=stream_name) as out:
        chunks = [emg.read() for _ in range(5)]
        with handctl.open_emg(f"lsl://{stream_name}?source_id={out.source_id}&channels=2") as inlet:
            _wait_subscribed(out)
            for c in chunks:
                out.push(c)
            want = np.concatenate([c.samples_v for c in chunks])
            got: list[np.ndarray] = []
            while sum(len(g) for g in got) < len(want):
                got.append(inlet.read(timeout=2.0).samples_v)
            assert inlet.info.extra["declared_units"] == ("microvolts", "microvolts")
    np.testing.assert_allclose(np.concatenate(got), want, rtol=1e-12, atol=0)


def test_wrong_channel_count_is_refused_naming_the_stream(pylsl: Any, stream_name: str) -> None:
    world = SimWorld(seed=9)
    with handctl.open_fsr("sim://fsr", world=world) as band, Outlet(band, name=stream_name) as out:
        n = out.layout.channel_count
        with pytest.raises(ConfigError, match=rf"{stream_name}.*has {n} channels but channels= asks for {n + 2}"):
            handctl.open_fsr(f"lsl+fsr://{stream_name}?source_id={out.source_id}&channels={n + 2}")
        # a stream that claims the layout in its metadata but sends fewer channels
        info = pylsl.StreamInfo(stream_name + "-short", "FSR", n - 1, 100.0, pylsl.cf_double64, "short-1")
        from handctl.recording.layout import info_to_json
        own = info.desc().append_child("handctl")
        own.append_child_value("device_info", info_to_json(band.info))
        short = pylsl.StreamOutlet(info)
        with pytest.raises(ConfigError, match=rf"{stream_name}-short.*has {n - 1} channels but its layout has {n}"):
            handctl.open_fsr(f"lsl+fsr://{stream_name}-short")
        del short
    with handctl.open_emg("sim://emg?channels=2", world=world) as emg, Outlet(emg, name=stream_name + "-emg"):
        with pytest.raises(ConfigError, match=r"it has 2 channels, expected 3"):
            handctl.open_emg(f"lsl://{stream_name}-emg?channels=3")


def test_same_name_from_another_source_is_ignored_and_logged(pylsl: Any, stream_name: str,
                                                             caplog: pytest.LogCaptureFixture) -> None:
    world = SimWorld(seed=10)
    with handctl.open_fsr("sim://fsr", world=world) as band, \
            Outlet(band, name=stream_name, source_id="ours") as ours, \
            Outlet(band, name=stream_name, source_id="intruder") as theirs:
        with pytest.raises(ConfigError, match="refusing to guess"):
            handctl.open_fsr(f"lsl+fsr://{stream_name}")
        with caplog.at_level(logging.WARNING), handctl.open_fsr(f"lsl+fsr://{stream_name}?source_id=ours") as mirror:
            _wait_subscribed(ours)
            assert "ignoring another LSL stream" in caplog.text and "intruder" in caplog.text
            mine = band.read()
            theirs.push(band.read())  # never seen by the mirror
            ours.push(mine)
            got = _blocks(mirror, mine.n_samples)
            np.testing.assert_array_equal(_samples(got)[1], mine.voltage_v)
            with pytest.raises(DeviceTimeoutError):
                mirror.read(timeout=0.3)
            assert mirror.info.extra["source_id"] == "ours"


def test_dropped_publisher_loses_no_delivered_sample_and_restart_reconnects(pylsl: Any, stream_name: str) -> None:
    world = SimWorld(seed=11)
    with handctl.open_fsr("sim://fsr", world=world) as band:
        out = Outlet(band, name=stream_name)
        out.open()
        mirror = handctl.open_fsr(f"lsl+fsr://{stream_name}?source_id={out.source_id}&resolve_timeout_s=0.5")
        try:
            _wait_subscribed(out)
            before = [band.read() for _ in range(6)]
            for f in before:
                out.push(f)
            time.sleep(0.3)  # delivered to the inlet's buffer
            out.close()  # the publisher crashes
            got = _blocks(mirror, sum(f.n_samples for f in before))
            np.testing.assert_array_equal(_samples(got)[1], _samples(before)[1])
            with pytest.raises(DeviceError, match=rf"{stream_name}.*is gone: no publisher with its source id"):
                mirror.read(timeout=0.5)
            # the publisher restarts on the same device: same default source id
            with Outlet(band, name=stream_name) as again:
                assert again.source_id == out.source_id
                after = band.read()
                pushed = False
                deadline = time.monotonic() + 5
                while True:
                    try:
                        frame = mirror.read(timeout=0.2)
                        break
                    except DeviceTimeoutError:
                        if not pushed and again.have_consumers:
                            again.push(after)
                            pushed = True
                    assert time.monotonic() < deadline
                rest = _blocks(mirror, after.n_samples - frame.n_samples) if frame.n_samples < after.n_samples else []
                np.testing.assert_array_equal(_samples([frame, *rest])[1], after.voltage_v)
                assert mirror.losses == 1
        finally:
            mirror.close()
            out.close()
