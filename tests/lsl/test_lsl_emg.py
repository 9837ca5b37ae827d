"""lsl://: stream identity (the hijack rule), format checks, units, clock mapping, gaps,
timeouts and stream loss, all on the fake pylsl (no network traffic)."""

from __future__ import annotations

import logging
import sys

import numpy as np
import pytest

import handctl
from handctl.drivers.lsl.emg import LSLEMGChannel
from handctl.errors import BackendUnavailableError, ConfigError, DeviceError, DeviceNotFoundError, DeviceTimeoutError

from .fake_pylsl import FakeNetwork, FakeSender, cf_double64, cf_int16, cf_string

PINNED = "lsl://MyoEMG?source_id=myo-1234"


def open_emg(net: FakeNetwork, url: str = PINNED) -> LSLEMGChannel:
    return handctl.open_emg(url, clock=net.clock)  # type: ignore[return-value]


def index_stream(net: FakeNetwork, **kw: object) -> FakeSender:
    """A stream whose every value is its sample number k, declared in volts."""
    kw.setdefault("channels", [("k", "V"), ("k2", "V")])
    return net.add_sender(value=lambda k, ch: float(k * (ch + 1)), **kw)  # type: ignore[arg-type]


# -- identity: the hijack rule ------------------------------------------------------------
def test_pinned_source_id_wins_over_an_impostor_that_answers_first(net: FakeNetwork) -> None:
    net.add_sender(source_id="evil", hostname="intruder", answer_delay_s=0.001, value=lambda k, ch: 9999.0)
    net.add_sender(source_id="myo-1234", hostname="lab-pc", answer_delay_s=0.2)
    with open_emg(net) as emg:
        assert emg.info.extra["source_id"] == "myo-1234"
        assert emg.info.extra["hostname"] == "lab-pc"
        chunk = emg.read(timeout=1.0)
    assert not np.any(chunk.samples_v == 9999.0 * 1e-6), "samples came from the impostor"
    assert [i.sender.source_id for i in net.inlets] == ["myo-1234"], "the impostor must never be subscribed"


def test_without_source_id_two_streams_with_one_name_are_refused(net: FakeNetwork) -> None:
    net.add_sender(source_id="myo-1234", hostname="lab-pc", answer_delay_s=0.001)
    net.add_sender(source_id="evil", hostname="intruder", answer_delay_s=0.5)  # answers late
    with pytest.raises(ConfigError) as err:
        open_emg(net, "lsl://MyoEMG")
    assert "myo-1234" in str(err.value) and "evil" in str(err.value) and "source_id=" in str(err.value)
    assert net.inlets == []


def test_without_source_id_a_single_stream_opens_with_a_warning_saying_how_to_pin(
        net: FakeNetwork, caplog: pytest.LogCaptureFixture) -> None:
    net.add_sender(source_id="myo-1234", hostname="lab-pc")
    with caplog.at_level(logging.WARNING, logger="handctl.drivers.lsl.emg"):
        with open_emg(net, "lsl://MyoEMG") as emg:
            assert emg.info.extra["source_id_pinned"] is False
    text = caplog.text
    assert "source_id=myo-1234" in text and "hostname=lab-pc" in text


def test_pinned_source_id_absent_is_not_found_even_if_the_name_matches(net: FakeNetwork) -> None:
    net.add_sender(source_id="evil", hostname="intruder")
    with pytest.raises(DeviceNotFoundError, match="evil"):
        open_emg(net)
    assert net.inlets == []


def test_no_stream_with_the_name(net: FakeNetwork) -> None:
    net.add_sender(name="OtherStream")
    with pytest.raises(DeviceNotFoundError, match="MyoEMG"):
        open_emg(net)


def test_a_copied_source_id_is_refused_unless_the_host_is_pinned(net: FakeNetwork) -> None:
    net.add_sender(source_id="myo-1234", hostname="intruder", value=lambda k, ch: 9999.0)
    net.add_sender(source_id="myo-1234", hostname="lab-pc")
    with pytest.raises(ConfigError, match="hostname"):
        open_emg(net)
    with open_emg(net, PINNED + "&hostname=lab-pc") as emg:
        assert emg.info.extra["hostname"] == "lab-pc"
        assert not np.any(emg.read(timeout=1.0).samples_v == 9999.0 * 1e-6)


# -- format checks ------------------------------------------------------------------------
@pytest.mark.parametrize(("sender", "query", "says"), [
    ({"channel_count": 2}, "&channels=8", "2 channels"),
    ({"nominal_srate": 500.0}, "&sample_rate_hz=1000", "500 Hz"),
    ({"type": "EEG"}, "", "'EEG'"),
    ({"channel_format": cf_double64}, "&channel_format=float32", "double64"),
    ({"channel_format": cf_string}, "", "numeric"),
    ({"nominal_srate": 0.0}, "", "irregular"),
])
def test_a_stream_that_differs_from_the_configuration_is_refused(
        net: FakeNetwork, sender: dict[str, object], query: str, says: str) -> None:
    net.add_sender(**sender)
    with pytest.raises(ConfigError, match=says):
        open_emg(net, PINNED + query)
    assert net.inlets == []


def test_declared_format_that_matches_is_accepted(net: FakeNetwork) -> None:
    net.add_sender(channel_count=2, nominal_srate=1000.0)
    with open_emg(net, PINNED + "&channels=2&sample_rate_hz=1000&channel_format=float32&type=EMG") as emg:
        assert emg.info.sample_rate_hz == 1000.0
        assert emg.read(timeout=1.0).n_channels == 2


# -- units ----------------------------------------------------------------------------------
@pytest.mark.parametrize(("unit", "volts"), [("microvolts", 1e-6), ("uV", 1e-6), ("\u00b5V", 1e-6), ("mV", 1e-3),
                                             ("millivolts", 1e-3), ("V", 1.0), ("-6", 1e-6), ("nV", 1e-9)])
def test_declared_units_are_converted_to_volts(net: FakeNetwork, unit: str, volts: float) -> None:
    s = net.add_sender(channels=[("a", unit), ("b", unit)], value=lambda k, ch: 10.0 * (ch + 1) + k % 7)
    with open_emg(net) as emg:
        net.clock.advance(0.05)
        chunk = emg.read(timeout=1.0)
    k = np.round(chunk.samples_v[:, 0] / volts - 10.0).astype(int)  # recover k % 7 from channel a
    expected = np.array([[s.value(int(kk), 0), s.value(int(kk), 1)] for kk in k]) * volts
    np.testing.assert_allclose(chunk.samples_v, expected, rtol=1e-12)
    assert chunk.samples_v[0, 1] - chunk.samples_v[0, 0] == pytest.approx(10.0 * volts)


def test_mixed_units_per_channel(net: FakeNetwork) -> None:
    net.add_sender(channels=[("a", "uV"), ("b", "mV")], value=lambda k, ch: 2.0)
    with open_emg(net) as emg:
        chunk = emg.read(timeout=1.0)
        assert emg.info.extra["declared_units"] == ("uV", "mV")
    np.testing.assert_allclose(chunk.samples_v[0], [2e-6, 2e-3])


def test_int16_samples_are_scaled(net: FakeNetwork) -> None:
    net.add_sender(channel_format=cf_int16, channels=[("a", "uV"), ("b", "uV")], value=lambda k, ch: -300.0)
    with open_emg(net, PINNED + "&channel_format=int16") as emg:
        chunk = emg.read(timeout=1.0)
    assert chunk.samples_v.dtype == np.float64
    np.testing.assert_allclose(chunk.samples_v, -300e-6)


@pytest.mark.parametrize("channels", [[("a", "counts"), ("b", "counts")], [("a", ""), ("b", "")], None])
def test_unknown_or_missing_unit_is_refused_unless_the_url_gives_one(
        net: FakeNetwork, channels: list[tuple[str, str]] | None) -> None:
    net.add_sender(channels=channels, value=lambda k, ch: 5.0)
    with pytest.raises(ConfigError, match="unit=uV"):
        open_emg(net)
    with open_emg(net, PINNED + "&unit=mV") as emg:
        np.testing.assert_allclose(emg.read(timeout=1.0).samples_v, 5e-3)


def test_url_unit_that_contradicts_the_declared_unit_is_refused(net: FakeNetwork) -> None:
    net.add_sender(channels=[("a", "microvolts"), ("b", "microvolts")])
    with pytest.raises(ConfigError, match="declares unit 'microvolts'"):
        open_emg(net, PINNED + "&unit=mV")


def test_info_has_labels_rate_units_and_identity(net: FakeNetwork) -> None:
    net.add_sender(channel_count=3, nominal_srate=2000.0, channels=[("FDS", "uV"), ("EDC", "uV")])
    with open_emg(net, PINNED + "&unit=uV") as emg:
        info = emg.info
    assert info.channels == ("FDS", "EDC", "ch2")  # the third channel has no desc entry
    assert info.sample_rate_hz == 2000.0 and info.units == "V"
    assert info.extra["stream_name"] == "MyoEMG" and info.extra["hostname"] == "lab-pc"


# -- time -----------------------------------------------------------------------------------
@pytest.mark.parametrize("tc", [-250.0, 0.0, 1234.5])
def test_timestamps_are_mapped_onto_the_injected_clock(net: FakeNetwork, tc: float) -> None:
    s = index_stream(net, tc=tc)
    with open_emg(net) as emg:
        net.clock.advance(0.1)
        first = emg.read(timeout=1.0)
        second = emg.read(timeout=1.0)
    k0, k1 = int(first.samples_v[0, 0]), int(second.samples_v[0, 0])
    # the sender sent sample k at local LSL time s.time_of(k), i.e. clock time s.time_of(k) - epoch
    assert first.timestamp == pytest.approx(s.time_of(k0) - net.local_epoch, abs=1e-9)
    assert second.timestamp == pytest.approx(s.time_of(k1) - net.local_epoch, abs=1e-9)
    assert k1 == k0 + first.n_samples
    assert first.n_samples == pytest.approx(100, abs=1)  # 0.1 s at 1 kHz gathered between reads


def test_read_waits_for_the_first_sample_and_returns_at_once(net: FakeNetwork) -> None:
    s = index_stream(net, nominal_srate=10.0)
    with open_emg(net) as emg:
        chunk = emg.read(timeout=1.0)
        assert chunk.n_samples == 1
        assert net.clock.now() == pytest.approx(s.time_of(int(chunk.samples_v[0, 0])) - net.local_epoch)


def test_no_samples_within_the_timeout_raises(net: FakeNetwork) -> None:
    index_stream(net, stop_after=0)
    with open_emg(net) as emg:
        t0 = net.clock.now()
        with pytest.raises(DeviceTimeoutError):
            emg.read(timeout=0.25)
        assert net.clock.now() == pytest.approx(t0 + 0.25)
        with pytest.raises(TimeoutError):
            emg.read(timeout=0.0)


# -- gaps -----------------------------------------------------------------------------------
def test_samples_the_sender_dropped_are_counted_and_never_inside_a_chunk(net: FakeNetwork) -> None:
    s = index_stream(net, dropped=set(range(1150, 1160)))  # open() listens 1 s: subscribed near k = 1000
    with open_emg(net) as emg:
        net.clock.advance(0.4)
        before = emg.read(timeout=1.0)
        after = emg.read(timeout=1.0)
        stats = emg.stats
    assert before.samples_v[-1, 0] == 1149 and after.samples_v[0, 0] == 1160
    assert np.all(np.diff(before.samples_v[:, 0]) == 1) and np.all(np.diff(after.samples_v[:, 0]) == 1)
    assert after.timestamp == pytest.approx(s.time_of(1160) - net.local_epoch, abs=1e-9)
    assert (stats.gaps, stats.dropped_samples) == (1, 10)
    assert stats.samples == before.n_samples + after.n_samples


def test_an_overflowing_inlet_buffer_shows_as_a_gap(net: FakeNetwork) -> None:
    index_stream(net)
    with open_emg(net, PINNED + "&max_buffer_s=1") as emg:
        emg.read(timeout=1.0)
        net.clock.advance(3.0)  # the reader stalls for 3 s; the inlet keeps only the last 1 s
        emg.read(timeout=1.0)
        assert (emg.stats.gaps, emg.stats.dropped_samples) == (1, 2000)


def test_a_steady_stream_has_no_gaps(net: FakeNetwork) -> None:
    index_stream(net)
    with open_emg(net) as emg:
        for _ in range(20):
            net.clock.advance(0.013)
            emg.read(timeout=1.0)
        assert emg.stats.gaps == 0 and emg.stats.dropped_samples == 0


# -- loss -----------------------------------------------------------------------------------
def test_a_lost_stream_that_restarts_with_the_same_identity_is_recovered(net: FakeNetwork) -> None:
    s = index_stream(net)
    with open_emg(net) as emg:
        emg.read(timeout=1.0)
        s.lose()
        index_stream(net)  # the sender restarts: same name, source id and host, new uid
        chunk = emg.read(timeout=2.0)  # recovering listens for resolve_timeout_s (1 s) first
        assert chunk.n_samples >= 1
        assert (emg.stats.stream_losses, emg.stats.recoveries) == (1, 1)
        assert emg.stats.gaps == 1  # the outage (at least the 1 s re-listen) shows as one gap
    assert [i.sender.uid for i in net.inlets] == [s.uid, net.senders[1].uid]


def test_an_impostor_appearing_after_a_loss_is_not_taken(net: FakeNetwork) -> None:
    s = index_stream(net, source_id="myo-1234")
    with open_emg(net, "lsl://MyoEMG") as emg:  # unpinned: recovery still requires the original identity
        emg.read(timeout=1.0)
        s.lose()
        index_stream(net, source_id="evil", hostname="intruder")
        with pytest.raises(DeviceError, match="lost"):
            emg.read(timeout=1.0)
        assert [i.sender.source_id for i in net.inlets] == ["myo-1234"]
        index_stream(net, source_id="myo-1234")  # the real one comes back: the next read recovers
        assert emg.read(timeout=2.0).n_samples >= 1
        assert emg.stats.recoveries == 1


def test_a_recovery_that_uses_up_the_timeout_is_reported_as_a_timeout(net: FakeNetwork) -> None:
    s = index_stream(net)
    with open_emg(net) as emg:
        emg.read(timeout=1.0)
        s.lose()
        index_stream(net)
        with pytest.raises(DeviceTimeoutError, match="found again"):
            emg.read(timeout=0.5)
        assert emg.read(timeout=0.5).n_samples >= 1
        assert emg.stats.recoveries == 1


def test_loss_without_recovery_raises_device_error(net: FakeNetwork) -> None:
    s = index_stream(net)
    with open_emg(net, PINNED + "&recover=false") as emg:
        emg.read(timeout=1.0)
        s.lose()
        index_stream(net)
        for _ in range(2):
            with pytest.raises(OSError, match="recover=false"):
                emg.read(timeout=1.0)
    assert len(net.inlets) == 1


def test_loss_during_a_wait(net: FakeNetwork) -> None:
    s = index_stream(net, nominal_srate=10.0)
    with open_emg(net, PINNED + "&recover=false") as emg:
        emg.read(timeout=1.0)
        s.lost_at_local = net.local_clock() + 0.05  # dies while read() waits for the next sample
        with pytest.raises(DeviceError):
            emg.read(timeout=1.0)


def test_a_liblsl_failure_while_reading_is_a_device_error(net: FakeNetwork, monkeypatch: pytest.MonkeyPatch) -> None:
    index_stream(net)
    with open_emg(net) as emg:
        def broken(*args: object, **kwargs: object) -> None:
            raise RuntimeError("an internal error has occurred.")  # what pylsl raises for liblsl error -4

        monkeypatch.setattr(net.inlets[0], "pull_chunk", broken)
        with pytest.raises(DeviceError, match="internal error"):
            emg.read(timeout=1.0)


# -- installation and URL -----------------------------------------------------------------
def test_missing_pylsl_raises_backend_unavailable_naming_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pylsl", None)  # makes `import pylsl` fail
    emg = LSLEMGChannel(name="MyoEMG", source_id="x")
    with pytest.raises(BackendUnavailableError) as err:
        emg.open()
    assert err.value.extra == "lsl" and "handctl[lsl]" in str(err.value)
    assert isinstance(err.value, ImportError) and not emg.is_open


def test_url_forms() -> None:
    emg = handctl.open("lsl://My%20EMG%2Fleft?source_id=abc&channels=4&unit=uV", do_not_open=True)
    assert emg.config.name == "My EMG/left" and emg.config.channels == 4 and emg.config.source_id == "abc"
    assert emg.info.channels == ("ch0", "ch1", "ch2", "ch3") and not emg.is_open
    for bad in ("lsl://MyoEMG?chanels=2", "lsl://MyoEMG?unit=furlongs", "lsl://", "lsl://MyoEMG/extra",
                "lsl://Myo'EMG", "lsl://MyoEMG?name=x", "lsl://MyoEMG?max_buffer_s=0"):
        with pytest.raises(ConfigError):
            handctl.open(bad, do_not_open=True)
