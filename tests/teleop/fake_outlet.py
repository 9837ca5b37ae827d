"""A minimal stand-in for pylsl's outlet side, for in-process tests of ``lsl-arm://``.

It records what the driver publishes and sends nothing anywhere. The driver is also
tested against the real liblsl on loopback (``test_lsl_arm.py``); this one lets the
conformance kit run in the same process as everything else.
"""

from __future__ import annotations

import sys
import types
from typing import Any

import pytest


class _Desc:
    def __init__(self) -> None:
        self.children: list[tuple[str, Any]] = []

    def append_child(self, name: str) -> _Desc:
        child = _Desc()
        self.children.append((name, child))
        return child

    def append_child_value(self, name: str, value: str) -> _Desc:
        self.children.append((name, value))
        return self


class StreamInfo:
    def __init__(self, name: str, type: str, channel_count: int, nominal_srate: float, channel_format: str,
                 source_id: str) -> None:
        self.name, self.type, self.channel_count = name, type, channel_count
        self.nominal_srate, self.channel_format, self.source_id = nominal_srate, channel_format, source_id
        self._desc = _Desc()

    def desc(self) -> _Desc:
        return self._desc


class StreamOutlet:
    instances: list[StreamOutlet] = []

    def __init__(self, info: StreamInfo) -> None:
        self.info = info
        self.samples: list[list[float]] = []
        StreamOutlet.instances.append(self)

    def push_sample(self, sample: list[float], timestamp: float = 0.0) -> None:
        assert len(sample) == self.info.channel_count
        self.samples.append(list(sample))


def install(monkeypatch: pytest.MonkeyPatch) -> types.ModuleType:
    import importlib.machinery

    module = types.ModuleType("pylsl")
    module.__spec__ = importlib.machinery.ModuleSpec("pylsl", None)
    module.StreamInfo = StreamInfo  # type: ignore[attr-defined]
    module.StreamOutlet = StreamOutlet  # type: ignore[attr-defined]
    StreamOutlet.instances = []
    monkeypatch.setitem(sys.modules, "pylsl", module)
    return module
