"""A fake ``pylsl`` for tests: the API surface of pylsl 1.18 with no network at all.

Real LSL discovery multicasts on the LAN, which tests must never do, so this module
stands in for ``pylsl`` (installed into ``sys.modules`` by :func:`install`). Its names and
signatures follow the installed pylsl (``test_fake_matches_real_pylsl`` compares them)
and so do the behaviours a driver can trip over:

* resolver results carry an **empty** ``desc()``; only ``StreamInlet.info()`` has the
  channel labels and units;
* ``resolve_byprop`` returns as soon as ``minimum`` streams answered, else after ``timeout``;
* ``pull_chunk(timeout>0)`` waits until ``max_samples`` samples arrived or the timeout ran out;
* the inlet buffer keeps only the newest ``max_buflen`` seconds of samples;
* an inlet only sees samples sent after it subscribed (``open_stream`` or first pull);
* ``LostError`` and ``TimeoutError`` live in ``pylsl.util`` (not re-exported at top level);
* timestamps are on the sender's clock; ``time_correction()`` maps them to this machine's
  ``local_clock()``.

Time is a :class:`~handctl.clock.SimClock`: a blocking call advances it.

Not modelled: liblsl's own recovery (``recover=True``). A lost stream here always raises
``LostError`` and drops what the inlet had buffered, as real liblsl does with
``recover=False`` (``test_fake_vs_real.py`` checks that against the real library, and the
real-library tests cover ``recover=True``). The EMG driver tests use the fake for its
simulated-time cases (gaps, buffer overflow, its own re-matching after a ``LostError``).
"""

from __future__ import annotations

import importlib.machinery
import itertools
import math
import sys
import types
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import pytest

from handctl.clock import SimClock

# pylsl.lib constants (same values as liblsl's lsl_channel_format_t)
cf_undefined, cf_float32, cf_double64, cf_string, cf_int32, cf_int16, cf_int8, cf_int64 = range(8)
IRREGULAR_RATE = 0.0
FOREVER = 32000000.0
_INT_FORMATS = {cf_int8, cf_int16, cf_int32, cf_int64}


class TimeoutError(RuntimeError):
    pass


class LostError(RuntimeError):
    pass


class XMLElement:
    """pugixml-style node over an ElementTree element (``None`` = the empty node)."""

    def __init__(self, elem: ET.Element | None, parent: ET.Element | None = None, text: str | None = None) -> None:
        self._e, self._parent, self._text = elem, parent, text

    def empty(self) -> bool:
        return self._e is None and self._text is None

    def name(self) -> str:
        return "" if self._e is None else self._e.tag

    def value(self) -> str:
        return self._text or ""

    def is_text(self) -> bool:
        return self._text is not None

    def first_child(self) -> XMLElement:
        if self._e is None:
            return XMLElement(None)
        if self._e.text and self._e.text.strip():
            return XMLElement(None, self._e, self._e.text)
        kids = list(self._e)
        return XMLElement(kids[0], self._e) if kids else XMLElement(None)

    def child(self, name: str) -> XMLElement:
        found = None if self._e is None else self._e.find(name)
        return XMLElement(found, self._e) if found is not None else XMLElement(None)

    def next_sibling(self, name: str | None = None) -> XMLElement:
        if self._e is None or self._parent is None:
            return XMLElement(None)
        kids = list(self._parent)
        for kid in kids[kids.index(self._e) + 1:]:
            if name is None or kid.tag == name:
                return XMLElement(kid, self._parent)
        return XMLElement(None)

    def child_value(self, name: str | None = None) -> str:
        node = self if name is None else self.child(name)
        return "" if node._e is None else (node._e.text or "")


@dataclass
class FakeSender:
    """A stream outlet somewhere on the (fake) network; sample k is sent at local time
    ``start_local + k / nominal_srate`` and stamped ``that - tc`` on the sender's clock."""

    network: FakeNetwork
    name: str
    type: str = "EMG"
    channel_count: int = 2
    nominal_srate: float = 1000.0
    channel_format: int = cf_float32
    source_id: str = "myo-1234"
    hostname: str = "lab-pc"
    channels: Sequence[tuple[str, str]] | None = None  # (label, unit) per channel in desc()
    tc: float = -250.0
    start_local: float = 0.0
    value: Callable[[int, int], float] = lambda k, ch: float((k % 1000) * (ch + 1))
    dropped: set[int] = field(default_factory=set)
    stop_after: int | None = None  # samples k >= this are never sent
    lost_at_local: float | None = None
    answer_delay_s: float = 0.01  # when this sender answers a resolver query
    uid: str = ""

    def time_of(self, k: int) -> float:
        return self.start_local + k / self.nominal_srate

    def newest(self, local: float) -> int:
        k = math.floor((local - self.start_local) * self.nominal_srate + 1e-9)
        return k if self.stop_after is None else min(k, self.stop_after - 1)

    def is_lost(self) -> bool:
        return self.lost_at_local is not None and self.network.local_clock() >= self.lost_at_local - 1e-12

    def lose(self) -> None:
        """The sender crashes now: its inlets raise LostError, resolvers stop seeing it."""
        self.lost_at_local = self.network.local_clock()

    def xml(self, full: bool) -> ET.Element:
        root = ET.Element("info")
        desc = ET.SubElement(root, "desc")
        if full and self.channels is not None:
            chans = ET.SubElement(desc, "channels")
            for label, unit in self.channels:
                ch = ET.SubElement(chans, "channel")
                ET.SubElement(ch, "label").text = label
                ET.SubElement(ch, "unit").text = unit
                ET.SubElement(ch, "type").text = "EMG"
        return root


class FakeNetwork:
    """The senders a fake ``pylsl`` can see, and the record of what a driver asked it."""

    def __init__(self, clock: SimClock | None = None, local_epoch: float = 5000.0) -> None:
        self.clock = clock if clock is not None else SimClock()
        self.local_epoch = local_epoch  # this machine's LSL clock = clock.now() + local_epoch
        self.senders: list[FakeSender] = []
        self.resolve_calls: list[tuple[str, str, int, float]] = []
        self.inlets: list[Any] = []
        self._uids = itertools.count(1)
        self.module = _build_module(self)

    def local_clock(self) -> float:
        return self.clock.now() + self.local_epoch

    def add_sender(self, name: str = "MyoEMG", **kw: Any) -> FakeSender:
        kw.setdefault("start_local", self.local_clock())
        sender = FakeSender(self, name, **kw)
        sender.uid = sender.uid or f"uid-{next(self._uids)}"
        if sender.channels is None and "channels" not in kw:
            sender.channels = [(f"EMG{i + 1}", "microvolts") for i in range(sender.channel_count)]
        self.senders.append(sender)
        return sender

    def visible(self) -> list[FakeSender]:
        return [s for s in self.senders if not s.is_lost()]


def _build_module(net: FakeNetwork) -> types.ModuleType:
    mod = types.ModuleType("pylsl")
    # importlib.util.find_spec (the registry's "is it installed" check) reads __spec__
    mod.__spec__ = importlib.machinery.ModuleSpec("pylsl", None)
    util = types.ModuleType("pylsl.util")
    util.TimeoutError = TimeoutError  # type: ignore[attr-defined]
    util.LostError = LostError  # type: ignore[attr-defined]
    util.IRREGULAR_RATE = IRREGULAR_RATE  # type: ignore[attr-defined]
    util.FOREVER = FOREVER  # type: ignore[attr-defined]

    class StreamInfo:
        def __init__(self, name: str = "untitled", type: str = "", channel_count: int = 1,
                     nominal_srate: float = IRREGULAR_RATE, channel_format: int = cf_float32,
                     source_id: str | None = None, handle: Any = None) -> None:
            if handle is None:  # a locally described stream, not bound to any sender
                handle = (FakeSender(net, name, type, channel_count, nominal_srate, channel_format,
                                     source_id or "", "", None), False)
            self._sender, full = handle
            self._xml = self._sender.xml(full)

        def name(self) -> str:
            return self._sender.name

        def type(self) -> str:
            return self._sender.type

        def channel_count(self) -> int:
            return self._sender.channel_count

        def nominal_srate(self) -> float:
            return self._sender.nominal_srate

        def channel_format(self) -> int:
            return self._sender.channel_format

        def source_id(self) -> str:
            return self._sender.source_id

        def hostname(self) -> str:
            return self._sender.hostname

        def uid(self) -> str:
            return self._sender.uid

        def desc(self) -> XMLElement:
            return XMLElement(self._xml.find("desc"), self._xml)

    def _answering(pred: Callable[[FakeSender], bool], minimum: int, timeout: float) -> list[StreamInfo]:
        # liblsl returns once `minimum` streams answered, else when the timeout ran out;
        # streams that answer later than that are simply not in the result
        answers = sorted((s for s in net.visible() if pred(s)), key=lambda s: s.answer_delay_s)
        waited = timeout
        if 0 < minimum <= len(answers) and answers[minimum - 1].answer_delay_s <= timeout:
            waited = answers[minimum - 1].answer_delay_s
        net.clock.advance(waited)
        return [StreamInfo(handle=(s, False)) for s in answers if s.answer_delay_s <= waited]

    def resolve_byprop(prop: str, value: str, minimum: int = 1, timeout: float = FOREVER) -> list[StreamInfo]:
        net.resolve_calls.append((prop, value, minimum, timeout))
        getters = {"name": "name", "type": "type", "source_id": "source_id", "hostname": "hostname"}
        if prop not in getters:
            raise ValueError(f"fake pylsl resolves by {sorted(getters)} only, not {prop!r}")
        return _answering(lambda s: getattr(s, getters[prop]) == value, minimum, timeout)

    def resolve_streams(wait_time: float = 1.0) -> list[StreamInfo]:
        net.resolve_calls.append(("*", "", 0, wait_time))
        return _answering(lambda s: True, len(net.senders) + 1, wait_time)

    class StreamInlet:
        def __init__(self, info: StreamInfo, max_buflen: int = 360, max_chunklen: int = 0, recover: bool = True,
                     processing_flags: int = 0, as_numpy: bool = False) -> None:
            if type(info) is list:
                raise TypeError("description needs to be of type StreamInfo, got a list.")
            self.sender: FakeSender = info._sender
            if self.sender not in net.senders:
                raise RuntimeError("could not create stream inlet.")
            self.max_buflen, self.recover, self.processing_flags = max_buflen, recover, processing_flags
            self.next_k: int | None = None
            self.closed = False
            self.channel_count = info.channel_count()
            net.inlets.append(self)

        def _check(self) -> None:
            if self.sender.is_lost():
                raise LostError("the stream has been lost.")

        def _subscribe(self) -> None:
            if self.next_k is None or self.closed:
                self.closed = False
                self.next_k = max(0, self.sender.newest(net.local_clock()) + 1)

        def info(self, timeout: float = FOREVER) -> StreamInfo:
            self._check()
            return StreamInfo(handle=(self.sender, True))

        def open_stream(self, timeout: float = FOREVER) -> None:
            self._check()
            self._subscribe()

        def close_stream(self) -> None:
            self.closed = True

        def time_correction(self, timeout: float = FOREVER) -> float:
            self._check()
            return self.sender.tc

        def _ready(self, local: float) -> list[int]:
            s = self.sender
            assert self.next_k is not None
            newest = s.newest(local)
            oldest_kept = newest - int(self.max_buflen * s.nominal_srate) + 1  # the inlet buffer overflowed
            first = max(self.next_k, oldest_kept)
            return [k for k in range(first, newest + 1) if k not in s.dropped]

        def _due(self, n: int) -> float:
            """Local time when the n-th sample from next_k will have arrived (inf if never)."""
            s = self.sender
            assert self.next_k is not None
            k, seen = self.next_k, 0
            while True:
                if s.stop_after is not None and k >= s.stop_after:
                    return math.inf
                if k not in s.dropped:
                    seen += 1
                    if seen == n:
                        return s.time_of(k)
                k += 1

        def pull_chunk(self, timeout: float = 0.0, max_samples: int = 1024, dest_obj: Any = None,
                       min_samples: int | None = None, as_numpy: bool | None = None) -> tuple[list[Any], list[float]]:
            assert dest_obj is None and min_samples is None and not as_numpy, "the fake only returns lists"
            self._check()
            self._subscribe()
            if timeout > 0 and len(self._ready(net.local_clock())) < max_samples:
                until = min(self._due(max_samples), net.local_clock() + timeout)
                lost = self.sender.lost_at_local
                if lost is not None and lost <= until:
                    net.clock.advance_to(lost - net.local_epoch)
                    self._check()
                net.clock.advance_to(until - net.local_epoch)
            ks = self._ready(net.local_clock())[:max_samples]
            if ks:
                self.next_k = ks[-1] + 1
            s = self.sender
            cast = int if s.channel_format in _INT_FORMATS else float
            samples = [[cast(s.value(k, ch)) for ch in range(s.channel_count)] for k in ks]
            return samples, [s.time_of(k) - s.tc for k in ks]

    mod.StreamInfo = StreamInfo  # type: ignore[attr-defined]
    mod.StreamInlet = StreamInlet  # type: ignore[attr-defined]
    mod.resolve_byprop = resolve_byprop  # type: ignore[attr-defined]
    mod.resolve_streams = resolve_streams  # type: ignore[attr-defined]
    mod.local_clock = net.local_clock  # type: ignore[attr-defined]
    mod.util = util  # type: ignore[attr-defined]
    mod.XMLElement = XMLElement  # type: ignore[attr-defined]
    mod.IRREGULAR_RATE = IRREGULAR_RATE  # type: ignore[attr-defined]
    mod.FOREVER = FOREVER  # type: ignore[attr-defined]
    mod.__version__ = "0.0-fake"  # type: ignore[attr-defined]
    for cname, value in (("cf_undefined", cf_undefined), ("cf_float32", cf_float32), ("cf_double64", cf_double64),
                         ("cf_string", cf_string), ("cf_int32", cf_int32), ("cf_int16", cf_int16), ("cf_int8", cf_int8),
                         ("cf_int64", cf_int64)):
        setattr(mod, cname, value)
    return mod


def install(monkeypatch: pytest.MonkeyPatch, network: FakeNetwork) -> FakeNetwork:
    """Make ``import pylsl`` (and ``pylsl.util``) return ``network``'s fake for this test."""
    monkeypatch.setitem(sys.modules, "pylsl", network.module)
    monkeypatch.setitem(sys.modules, "pylsl.util", network.module.util)
    return network
