"""Publishing handctl frames as LSL streams (pylsl, extra ``lsl``).

    from handctl.drivers.lsl import Outlet
    with handctl.open_fsr("fsrband+serial:///dev/ttyACM0") as band, Outlet(band, name="Forearm") as out:
        for frame in band:
            out.push(frame)

Metadata: the stream carries the XDF channel conventions (``desc/channels/channel/{label,
unit,type}``, see :mod:`handctl.recording.layout`), ``desc/acquisition/{manufacturer,
model,serial_number}``, and ``desc/handctl/{interface,device_info}`` (the device's
``DeviceInfo`` as JSON) from which the ``lsl+<interface>://`` inlets rebuild the device.

Source id: by default ``handctl:<interface>:<backend URL without its query>[:<serial>]``,
so a publisher restarted on the same device gets the same id and inlets pinned to it
reconnect; pass ``source_id=`` to choose one.

Time: a frame's timestamps are on its device's clock. At ``open()`` the offset
``k = local_clock() - clock.now()`` is measured once (bracketed by two ``local_clock()``
readings), and every sample is pushed stamped ``t_device + k``: the LSL clock of this
machine, which inlets elsewhere map onto theirs with ``time_correction()``.
"""

from __future__ import annotations

import importlib
import json
import logging
from collections.abc import Mapping
from types import TracebackType
from typing import Any

import numpy as np

from ...clock import Clock, WallClock
from ...errors import BackendUnavailableError, ConfigError, DeviceError
from ...lifecycle import DeviceBase
from ...recording.layout import StreamLayout, default_source_id, info_to_json, layout_for
from ...types import DeviceInfo

__all__ = ["Outlet", "MarkerOutlet", "default_source_id", "import_pylsl", "SESSION_EVENTS", "marker_text",
           "parse_marker"]

log = logging.getLogger(__name__)


def import_pylsl() -> Any:
    """pylsl, or a :class:`BackendUnavailableError` naming the extra."""
    try:
        return importlib.import_module("pylsl")
    except (ImportError, RuntimeError, OSError) as exc:  # pylsl raises RuntimeError when liblsl is missing
        raise BackendUnavailableError(f"LSL needs pylsl and its liblsl library ({exc}): pip install 'handctl[lsl]'",
                                      extra="lsl", name="pylsl") from exc


def _describe(stream: Any, layout: StreamLayout | None, info: DeviceInfo | None, vocabulary: str | None) -> None:
    desc = stream.desc()
    if vocabulary is not None:
        desc.append_child_value("vocabulary", vocabulary)
    if layout is not None:
        chans = desc.append_child("channels")
        for c in layout.channels:
            node = chans.append_child("channel")
            node.append_child_value("label", c.label)
            node.append_child_value("unit", c.unit)
            node.append_child_value("type", c.type)
    acq = desc.append_child("acquisition")
    acq.append_child_value("manufacturer", "handctl")
    if info is not None:
        acq.append_child_value("model", info.model)
        if info.serial_number:
            acq.append_child_value("serial_number", info.serial_number)
        own = desc.append_child("handctl")
        own.append_child_value("interface", info.interface)
        own.append_child_value("device_info", info_to_json(info))


class _OutletBase:
    def __init__(self, *, name: str, source_id: str) -> None:
        if not name or "'" in name:
            raise ConfigError(f"LSL stream name {name!r}: give a non-empty name without single quotes")
        self.name = name
        self.source_id = source_id
        self._outlet: Any = None
        self._lsl: Any = None

    @property
    def is_open(self) -> bool:
        return self._outlet is not None

    def _create(self, stream_type: str, channels: int, rate: float, fmt: str, layout: StreamLayout | None,
                info: DeviceInfo | None, chunk_size: int, max_buffer_s: int, vocabulary: str | None = None) -> None:
        lsl = import_pylsl()
        try:
            stream = lsl.StreamInfo(self.name, stream_type, channels, rate, getattr(lsl, "cf_" + fmt), self.source_id)
            _describe(stream, layout, info, vocabulary)
            self._outlet = lsl.StreamOutlet(stream, chunk_size, max_buffer_s)
        except RuntimeError as exc:
            raise DeviceError(f"LSL outlet {self.name!r}: liblsl could not create it ({exc})") from exc
        self._lsl = lsl

    def _require(self) -> Any:
        if self._outlet is None:
            raise DeviceError(f"LSL outlet {self.name!r} is not open: call open() or use it in a `with` block")
        return self._outlet

    @property
    def have_consumers(self) -> bool:
        """Whether an inlet is connected (liblsl's ``have_consumers``)."""
        return bool(self._require().have_consumers())

    def wait_for_consumers(self, timeout_s: float) -> bool:
        """Block up to ``timeout_s`` for an inlet to connect; True when one did."""
        return bool(self._require().wait_for_consumers(timeout_s))

    def close(self) -> None:
        """Withdraw the stream (idempotent); connected inlets see it lost."""
        outlet, self._outlet = self._outlet, None
        if outlet is not None:
            del outlet  # liblsl destroys the outlet when its last reference goes

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


class Outlet(_OutletBase):
    """An LSL stream of one device's frames.

    Constructing does no I/O; ``open()`` creates the outlet (it is visible to resolvers
    from then on); ``push(frame)`` publishes; ``close()`` withdraws it.

    :param source: an open device (its ``info``, and for handctl's own backends its ``clock``, are used) or a ``DeviceInfo``
        (then pass ``clock=`` for the clock its frames are stamped with).
    :param name: LSL stream name.
    :param source_id: LSL source id; :func:`default_source_id` when omitted.
    :param clock: overrides the device's clock.
    :param chunk_size: liblsl's transmission chunk size in samples (0: as pushed).
    :param max_buffer_s: how long liblsl keeps samples for a slow inlet, s.
    :raises ConfigError: an interface LSL does not carry (Camera) or an unnamed stream.
    """

    def __init__(self, source: Any, *, name: str, source_id: str | None = None, clock: Clock | None = None,
                 chunk_size: int = 0, max_buffer_s: int = 360) -> None:
        info = source if isinstance(source, DeviceInfo) else source.info
        self.layout = layout_for(info)
        super().__init__(name=name, source_id=source_id or default_source_id(info))
        self.info = info
        # handctl's own backends (DeviceBase) carry the clock their frames are stamped with; any
        # other device or a bare DeviceInfo needs clock= (else the wall clock is assumed)
        device_clock = source.clock if isinstance(source, DeviceBase) else None
        self.clock: Clock = clock or device_clock or WallClock()
        self.chunk_size = chunk_size
        self.max_buffer_s = max_buffer_s
        self.offset_s = 0.0
        self.samples_pushed = 0

    def open(self) -> None:
        """Create the LSL outlet and measure the device-clock -> ``local_clock()`` offset.

        :raises BackendUnavailableError: pylsl is missing. :raises DeviceError: liblsl failed.
        """
        if self._outlet is not None:
            return
        lay = self.layout
        self._create(lay.content_type, lay.channel_count, lay.sample_rate_hz, "double64", lay, self.info,
                     self.chunk_size, self.max_buffer_s)
        self.measure_offset()

    def measure_offset(self) -> float:
        """(Re)measure ``offset_s``, the device clock -> ``local_clock()`` offset, s.

        ``open()`` does it once. A device on a simulated clock that is paced to the wall
        clock later (as :func:`~handctl.drivers.lsl.publish.publish` does) needs it again
        when pacing starts, since its clock stood still meanwhile.
        """
        lsl = self._lsl or import_pylsl()
        before = float(lsl.local_clock())
        device_now = self.clock.now()
        after = float(lsl.local_clock())
        self.offset_s = (before + after) / 2 - device_now
        return self.offset_s

    def __enter__(self) -> Outlet:
        self.open()
        return self

    def lsl_time(self, device_time: float) -> float:
        """A device-clock time as this machine's LSL ``local_clock()`` time, s."""
        return device_time + self.offset_s

    def push(self, frame: Any) -> None:
        """Publish one frame (an EMG chunk as its samples, anything else as one sample).

        :raises ValueError: a frame that does not fit this device's layout.
        :raises DeviceError: the outlet is closed or liblsl failed.
        """
        outlet = self._require()
        rows, stamps = self.layout.rows(frame)
        try:
            if len(stamps) == 1:
                outlet.push_sample(rows[0].tolist(), float(stamps[0] + self.offset_s))
            else:
                outlet.push_chunk(rows.tolist(), (stamps + self.offset_s).tolist())
        except (RuntimeError, ValueError) as exc:
            raise DeviceError(f"LSL outlet {self.name!r}: push failed ({exc})") from exc
        self.samples_pushed += len(stamps)


#: The marker vocabulary: event name -> the fields its JSON object carries (besides "event").
SESSION_EVENTS: Mapping[str, tuple[str, ...]] = {
    "session_start": ("session",),
    "session_end": ("session",),
    "cue": ("label",),              # an instruction shown to the participant (rest, grasp, release...)
    "grip_trigger": ("grip",),      # a grip was commanded (power, pinch, tripod, lateral...)
    "p2gi_decision": ("decision",),  # a P2GI grasp decision (e.g. grasp / release / hold)
    "fmg_state": ("state",),        # the FMG classifier's motion class changed (rest, grasp, hold, release)
    "cursor_selection": ("target",),  # the EMG cursor selected a target
    "fault": ("kind", "detail"),    # a HandFault or device error (kind = FaultKind value or error class)
}


def marker_text(event: str, **fields: Any) -> str:
    """The marker string for ``event``: a compact JSON object ``{"event": ..., fields...}``.

    :raises ConfigError: an event outside :data:`SESSION_EVENTS` or a missing field.
    """
    want = SESSION_EVENTS.get(event)
    if want is None:
        raise ConfigError(f"unknown marker event {event!r}; the vocabulary is {sorted(SESSION_EVENTS)}")
    missing = [f for f in want if f not in fields]
    if missing:
        raise ConfigError(f"marker {event!r} needs field(s) {missing} (it carries {list(want)})")
    return json.dumps({"event": event, **{k: _plain(v) for k, v in fields.items()}}, sort_keys=True,
                      separators=(",", ":"))


def _plain(value: Any) -> Any:
    if isinstance(value, (np.generic,)):
        return value.item()
    if hasattr(value, "value") and not isinstance(value, (int, float, str, bool)):
        return value.value  # enums
    return value


def parse_marker(text: str) -> dict[str, Any]:
    """The fields of a marker written by :func:`marker_text`.

    :raises ConfigError: text that is not a handctl marker.
    """
    try:
        raw = json.loads(text)
        if not isinstance(raw, dict) or raw.get("event") not in SESSION_EVENTS:
            raise ConfigError("no known 'event'")
        return raw
    except ValueError as exc:
        raise ConfigError(f"not a handctl session marker ({exc}): {text[:80]!r}") from exc


class MarkerOutlet(_OutletBase):
    """An irregular-rate string stream (LSL type ``Markers``) of session events.

    :param name: stream name (``handctl-markers`` by default).
    :param source_id: stable id; ``handctl:markers:<name>`` by default.
    :param clock: the clock event times are given on (``mark(..., at=t)``).
    """

    def __init__(self, name: str = "handctl-markers", *, source_id: str | None = None,
                 clock: Clock | None = None) -> None:
        super().__init__(name=name, source_id=source_id or f"handctl:markers:{name}")
        self.clock: Clock = clock or WallClock()
        self.offset_s = 0.0

    def open(self) -> None:
        """Create the outlet. :raises BackendUnavailableError: pylsl missing."""
        if self._outlet is not None:
            return
        self._create("Markers", 1, 0.0, "string", None, None, 0, 360,
                     vocabulary=json.dumps({k: list(v) for k, v in SESSION_EVENTS.items()}, sort_keys=True))
        self.offset_s = float(self._lsl.local_clock()) - self.clock.now()

    def __enter__(self) -> MarkerOutlet:
        self.open()
        return self

    def mark(self, event: str, *, at: float | None = None, **fields: Any) -> str:
        """Publish one event; ``at`` is its time on ``clock`` (now when omitted). Returns the text.

        :raises ConfigError: see :func:`marker_text`. :raises DeviceError: outlet closed.
        """
        text = marker_text(event, **fields)
        t = self.clock.now() if at is None else float(at)
        self._require().push_sample([text], t + self.offset_s)
        return text
