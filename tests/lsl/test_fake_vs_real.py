"""The fake pylsl against the real liblsl where both can run the same scenario, and the
machine-only configuration against the committed test configuration."""

from __future__ import annotations

import configparser
import time
from pathlib import Path
from typing import Any

import pytest

from handctl.clock import SimClock
from handctl.drivers.lsl.config import MACHINE_ONLY

from .fake_pylsl import FakeNetwork


def _real_scenario(lsl: Any, name: str, *, recover: bool) -> tuple[list[Any], str]:
    """Push 5 samples, let them arrive, drop the outlet, then pull: what comes out?"""
    info = lsl.StreamInfo(name, "EMG", 2, 100.0, lsl.cf_float32, f"{name}-src")
    outlet = lsl.StreamOutlet(info)
    found = lsl.resolve_byprop("name", name, timeout=2.0)
    inlet = lsl.StreamInlet(found[0], max_buflen=10, recover=recover)
    # as the handctl inlets do: fetch the full description while the outlet is there. A
    # recovering inlet that never did blocks in its first pull after a loss, retrying to
    # fetch it from the dead outlet (seen with liblsl 1.18)
    inlet.info(timeout=5.0)
    inlet.open_stream(timeout=5.0)
    outlet.wait_for_consumers(5.0)
    for k in range(5):
        outlet.push_sample([float(k), float(-k)])
    time.sleep(0.3)
    del outlet
    time.sleep(0.5)
    try:
        samples, _ = inlet.pull_chunk(timeout=0.2, max_samples=100)
        return samples, "samples"
    except lsl.util.LostError:
        return [], "lost"


def _fake_scenario() -> tuple[list[Any], str]:
    net = FakeNetwork(SimClock(start=0.0))
    lsl = net.module
    sender = net.add_sender("Fake", channel_count=2, nominal_srate=100.0, source_id="Fake-src")
    found = lsl.resolve_byprop("name", "Fake", timeout=1.0)
    inlet = lsl.StreamInlet(found[0], max_buflen=10, recover=False)
    inlet.open_stream(timeout=1.0)
    net.clock.advance(0.05)  # samples arrive
    sender.lose()
    try:
        samples, _ = inlet.pull_chunk(timeout=0.2, max_samples=100)
        return samples, "samples"
    except lsl.util.LostError:
        return [], "lost"


def test_a_lost_stream_without_recovery_drops_its_buffer_in_both(pylsl: Any, stream_name: str) -> None:
    real = _real_scenario(pylsl, stream_name, recover=False)
    fake = _fake_scenario()
    assert real[1] == fake[1] == "lost"  # liblsl checks for loss before it hands out buffered samples


def test_real_liblsl_keeps_the_buffer_when_it_recovers(pylsl: Any, stream_name: str) -> None:
    """Why the inlets ask liblsl to recover: the samples that arrived survive the loss.
    (The fake does not model liblsl's own recovery; these real-library tests cover it.)"""
    samples, what = _real_scenario(pylsl, stream_name, recover=True)
    assert what == "samples" and [s[0] for s in samples] == [0.0, 1.0, 2.0, 3.0, 4.0]


def test_resolver_results_have_an_empty_desc_in_both(pylsl: Any, stream_name: str) -> None:
    info = pylsl.StreamInfo(stream_name, "EMG", 1, 100.0, pylsl.cf_float32, "d-1")
    info.desc().append_child("channels").append_child("channel").append_child_value("label", "FDS")
    outlet = pylsl.StreamOutlet(info)
    (found,) = pylsl.resolve_byprop("name", stream_name, timeout=2.0)
    assert found.desc().child("channels").empty()
    inlet = pylsl.StreamInlet(found)
    assert inlet.info(timeout=5.0).desc().child("channels").child("channel").child_value("label") == "FDS"
    net = FakeNetwork(SimClock())
    net.add_sender("F", channels=[("FDS", "uV")])
    (fake,) = net.module.resolve_byprop("name", "F", timeout=1.0)
    assert fake.desc().child("channels").empty()
    del outlet


def test_machine_only_config_matches_the_test_config() -> None:
    def parse(text: str) -> dict[str, dict[str, str]]:
        cp = configparser.ConfigParser(inline_comment_prefixes=(";",), comment_prefixes=(";",))
        cp.read_string(text)
        return {s: dict(cp[s]) for s in cp.sections()}

    ours = parse(MACHINE_ONLY.format(session="x"))
    tests = parse((Path(__file__).with_name("lsl_api.cfg")).read_text())
    for section in ("ports", "multicast"):
        assert ours[section] == tests[section]
    assert ours["multicast"]["resolvescope"] == "machine"
    assert ours["multicast"]["machineaddresses"] == "{127.0.0.1}"
    assert ours["lab"]["knownpeers"] == "{}"


def test_confine_to_machine_refuses_once_pylsl_is_loaded(pylsl: Any) -> None:
    from handctl.drivers.lsl.config import confine_to_machine
    from handctl.errors import ConfigError

    with pytest.raises(ConfigError, match="before importing pylsl"):
        confine_to_machine()
