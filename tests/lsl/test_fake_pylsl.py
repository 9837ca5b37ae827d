"""The fake pylsl matches the installed pylsl where the driver touches it.

Only local objects of the real pylsl are used here (signatures, constants, a locally
built ``StreamInfo``); no outlet, inlet or resolver is created, so nothing is sent.
"""

from __future__ import annotations

import inspect
from typing import Any

import pytest

from handctl.drivers.lsl.streams import channel_desc, check_format

from .fake_pylsl import FakeNetwork

real: Any = pytest.importorskip("pylsl", reason="pylsl is not installed (pip install 'handctl[lsl]')")


def _params(fn: Any) -> list[tuple[str, Any]]:
    return [(p.name, p.default) for p in inspect.signature(fn).parameters.values()]


@pytest.fixture
def fake() -> Any:
    return FakeNetwork().module


@pytest.mark.parametrize("path", [
    "resolve_byprop", "resolve_streams", "StreamInfo.__init__", "StreamInlet.__init__", "StreamInlet.pull_chunk",
    "StreamInlet.time_correction", "StreamInlet.info", "StreamInlet.open_stream", "StreamInlet.close_stream",
    "StreamInfo.name", "StreamInfo.type", "StreamInfo.channel_count", "StreamInfo.nominal_srate",
    "StreamInfo.channel_format", "StreamInfo.source_id", "StreamInfo.hostname", "StreamInfo.uid", "StreamInfo.desc",
    "XMLElement.child", "XMLElement.child_value", "XMLElement.next_sibling", "XMLElement.empty",
    "XMLElement.first_child", "XMLElement.value", "XMLElement.name", "local_clock",
])
def test_signatures_match(fake: Any, path: str) -> None:
    def get(mod: Any) -> Any:
        # pylsl keeps XMLElement in pylsl.info; the fake also has it at top level
        obj = mod.info if path.startswith("XMLElement") and not hasattr(mod, "XMLElement") else mod
        for part in path.split("."):
            obj = getattr(obj, part)
        return obj

    assert _params(get(fake)) == _params(get(real))


def test_constants_and_errors_match(fake: Any) -> None:
    for name in ("cf_float32", "cf_double64", "cf_string", "cf_int32", "cf_int16", "cf_int8", "cf_int64",
                 "IRREGULAR_RATE", "FOREVER"):
        assert getattr(fake, name) == getattr(real, name), name
    for name in ("LostError", "TimeoutError"):
        assert issubclass(getattr(real.util, name), RuntimeError) and issubclass(getattr(fake.util, name), RuntimeError)
        assert hasattr(real, name) == hasattr(fake, name), f"pylsl {'does' if hasattr(real, name) else 'does not'} export {name}"


def test_stream_rules_read_a_real_stream_description() -> None:
    info = real.StreamInfo("MyoEMG", "EMG", 2, 1000.0, real.cf_float32, "myo-1234")
    info.set_channel_labels(["FDS", "EDC"])
    info.set_channel_units(["microvolts", "-3"])
    labels, scales, declared = channel_desc(info, None)
    assert labels == ("FDS", "EDC") and declared == ("microvolts", "-3")
    assert scales == pytest.approx((1e-6, 1e-3))
    names = {getattr(real, "cf_" + n): n for n in ("float32", "double64", "string", "int16")}
    check_format(info, stream_type="EMG", channels=2, sample_rate_hz=1000.0, channel_format="float32", format_names=names)
