"""Properties of the stream-selection rule and the unit parser."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest
from hypothesis import given
from hypothesis import strategies as st

from handctl.drivers.lsl.streams import select_stream, volts_per_unit
from handctl.errors import ConfigError, DeviceNotFoundError


@dataclass
class Info:
    """The StreamInfo methods select_stream reads."""

    n: str
    sid: str
    host: str
    u: str

    def name(self) -> str:
        return self.n

    def source_id(self) -> str:
        return self.sid

    def hostname(self) -> str:
        return self.host

    def uid(self) -> str:
        return self.u


small = st.sampled_from(["a", "b", "c"])
streams = st.lists(st.builds(Info, small, small, small, st.uuids().map(str)), max_size=6)


@given(streams, small, st.none() | small, st.none() | small)
def test_only_a_unique_stream_with_the_pinned_identity_is_ever_chosen(found: list[Info], name: str,
                                                                      sid: str | None, host: str | None) -> None:
    qualifying = [i for i in found if i.n == name and sid in (None, i.sid) and host in (None, i.host)]
    try:
        chosen = select_stream(found, name=name, source_id=sid, hostname=host, waited_s=1.0)
    except DeviceNotFoundError:
        assert not qualifying
    except ConfigError:
        assert len(qualifying) > 1
    else:
        assert qualifying == [chosen]


@given(st.text(max_size=12))
def test_unit_parser_never_raises_and_gives_a_positive_scale_or_none(text: str) -> None:
    scale = volts_per_unit(text)
    assert scale is None or (math.isfinite(scale) and scale > 0)


@pytest.mark.parametrize("text", ["MV", "kV", "counts", "a.u.", "none", "", "uVolts", "-40"])
def test_unknown_units(text: str) -> None:
    assert volts_per_unit(text) is None
