"""``lsl+fsr://``, ``lsl+proximity://``, ``lsl+pose://``, ``lsl+hand://``: devices mirrored from LSL.

Each reads an LSL stream published by :class:`~handctl.drivers.lsl.outlet.Outlet` (on this
machine or another) and delivers the same frames through the interface the publisher's
device has. (``lsl://`` is the EMG inlet, which also reads streams of other software.)

Identity: as ``lsl://`` (:mod:`handctl.drivers.lsl.streams`): the name must match and the
source id (and host, when pinned) must be the configured one; without ``source_id`` the
name must be unique, and a second stream with that name from another source is ignored
and logged once it is pinned. The stream must carry handctl's ``desc/handctl/device_info``
and exactly the channels its layout has (:mod:`handctl.recording.layout`); a stream with
another channel count is refused with :class:`~handctl.errors.ConfigError` naming it.

Time: ``t = t_remote + time_correction() + k``, with ``k`` the offset from this machine's
``local_clock()`` to the injected clock measured at ``open()``; ``dejitter=true`` asks
liblsl to smooth the remote timestamps of a regular stream first (``proc_dejitter``).

Loss: with ``recover=true`` (the default) liblsl itself reconnects when a publisher with the
same name, type, format, channel count and source id comes back (it refuses an ambiguous
match), and samples received before the loss stay in the buffer, so ``read()`` delivers
every one of them first. A ``read(timeout)`` that gets no sample in time checks whether
the publisher still answers: if not it raises :class:`~handctl.errors.DeviceError` ("gone",
naming the stream), else :class:`~handctl.errors.DeviceTimeoutError`; either way the inlet
stays subscribed and the next ``read()`` goes on. With ``recover=false`` liblsl drops the
stream (and what it had buffered) at a loss; ``read()`` raises ``DeviceError`` and the
next one re-resolves the stream by name, source id and host.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Sequence
from typing import Any, ClassVar
from urllib.parse import quote, unquote

import numpy as np
from numpy.typing import ArrayLike
from pydantic import Field, field_validator

from ...clock import Clock
from ...config import BackendConfig
from ...errors import CommandRangeError, ConfigError, DeviceError, DeviceTimeoutError, UnsupportedCommandError
from ...lifecycle import SensorBase
from ...recording.layout import CONTENT_TYPES, StreamLayout, info_from_json, layout_for
from ...registry import BackendURL, config_from_url, url_form_of
from ...types import DeviceInfo, HandState
from .outlet import import_pylsl
from .streams import StreamIdentity, describe, select_stream

__all__ = ["LSLInletConfig", "LSLFSRBand", "LSLProximityArray", "LSLPoseTracker", "LSLHandMirror"]

log = logging.getLogger(__name__)

_LISTEN_FOR_ALL = 1024  # see emg.py: listen for the whole timeout, so a duplicate cannot hide
_WAIT_SLICE_S = 1.0
#: subscribing waits this long for the description and the first clock offset: liblsl's
#: time_correction() takes TimeProbeCount (8) probes TimeProbeInterval (64 ms) apart
_SUBSCRIBE_TIMEOUT_S = 5.0
#: samples per non-waiting pull (pylsl allocates a buffer of this many samples per call size)
_PULL_SAMPLES = 256


class LSLInletConfig(BackendConfig):
    """Options of ``lsl+<interface>://<name>``; ``name`` comes from the URL host."""

    name: str = Field(min_length=1, description="LSL stream name")
    source_id: str | None = Field(None, min_length=1, description="required source id of the stream")
    hostname: str | None = Field(None, min_length=1, description="required host of the stream")
    channels: int | None = Field(None, ge=1, le=4096, description="required number of LSL channels")
    resolve_timeout_s: float = Field(1.0, gt=0, le=60, description="how long open() listens for streams")
    max_buffer_s: int = Field(10, ge=1, le=360, description="inlet buffer; older unread samples are dropped")
    dejitter: bool = Field(False, description="let liblsl smooth the timestamps of a regular stream")
    recover: bool = Field(True, description="re-resolve the same stream when it is lost")

    @field_validator("name")
    @classmethod
    def _no_quote(cls, value: str) -> str:
        if "'" in value:  # liblsl builds the XPath query name='<value>'
            raise ValueError("an LSL stream name used for resolving cannot contain a single quote")
        return value


def _lsl_error(pylsl: Any, name: str) -> type[BaseException]:
    for owner in (getattr(pylsl, "util", None), pylsl):
        err = getattr(owner, name, None)
        if isinstance(err, type) and issubclass(err, BaseException):
            return err
    return RuntimeError


class _LSLMirror(SensorBase[Any]):
    """Common machinery: resolve, check, subscribe, buffer, map time, recover."""

    interface: ClassVar[str]
    url_key: ClassVar[str]

    def __init__(self, config: LSLInletConfig | None = None, *, clock: Clock | None = None, **options: Any) -> None:
        super().__init__(clock=clock)
        self.config = config if config is not None else LSLInletConfig(**options)
        self._backend = f"{self.url_key}://" + quote(self.config.name, safe="")
        self._info = DeviceInfo(interface=self.interface, backend=self._backend,
                                model=f"LSL stream {self.config.name!r}",
                                extra={"stream_name": self.config.name, "source_id": self.config.source_id})
        self._inlet: Any = None
        self._stream: StreamIdentity | None = None
        self._layout: StreamLayout | None = None
        self._queue: deque[Any] = deque()
        self.losses = 0

    @classmethod
    def from_url(cls, url: BackendURL, *, clock: Clock | None = None) -> _LSLMirror:
        """``lsl+<interface>://<stream name>?options`` (percent-encode ``/``, ``?``, spaces).

        :raises ConfigError: no name, a path, or a bad option.
        """
        form = url_form_of(cls.url_key)
        name = unquote(url.host)
        if not name or url.path not in ("", "/"):
            raise ConfigError(f"{url.raw!r}: the stream name is the URL host (percent-encode '/' as %2F); "
                              f"expected {form}")
        return cls(config_from_url(LSLInletConfig, url, form, name=name), clock=clock)

    @property
    def stream(self) -> StreamIdentity | None:
        """The identity of the stream being read (``None`` before ``open()``)."""
        return self._stream

    # -- lifecycle -------------------------------------------------------------------
    def _open(self) -> None:
        self._lsl = import_pylsl()
        self._lost = _lsl_error(self._lsl, "LostError")
        self._timeout = _lsl_error(self._lsl, "TimeoutError")
        self._queue.clear()
        self._connect(pin=None)
        s = self._stream
        if self.config.source_id is None and s is not None:
            log.warning("%s: opened the only LSL stream with this name (%s) without a pinned source id; add "
                        "?source_id=%s so that another publisher of the same name cannot take its place",
                        self._backend, s, quote(s.source_id, safe=""))

    def _close(self) -> None:
        self._drop()
        self._stream = None

    def _drop(self) -> None:
        inlet, self._inlet = self._inlet, None
        if inlet is not None:
            try:
                inlet.close_stream()
            except Exception as exc:  # the stream may be gone already; closing must not raise
                log.debug("%s: close_stream failed: %s", self._backend, exc)

    def _what(self) -> str:
        return f"LSL stream {self.config.name!r}" + (f" ({self._stream})" if self._stream else "")

    def _connect(self, pin: StreamIdentity | None) -> None:
        c, lsl = self.config, self._lsl
        try:
            found = lsl.resolve_byprop("name", c.name, minimum=_LISTEN_FOR_ALL, timeout=c.resolve_timeout_s)
        except RuntimeError as exc:
            raise DeviceError(f"{self._backend}: liblsl failed while resolving {c.name!r}: {exc}") from exc
        chosen = select_stream(found, name=c.name, source_id=pin.source_id if pin else c.source_id,
                               hostname=pin.hostname if pin else c.hostname, waited_s=c.resolve_timeout_s)
        ignored = [describe(i) for i in found if i.name() == c.name and str(i.uid()) != str(chosen.uid())]
        for other in ignored:
            log.warning("%s: ignoring another LSL stream named %r from %s (not the pinned source)", self._backend,
                        c.name, other)
        want_type = CONTENT_TYPES[self.interface]
        if chosen.type() != want_type:
            raise ConfigError(f"{self._backend}: LSL stream {c.name!r} ({describe(chosen)}) has type {chosen.type()!r}, "
                              f"a {self.interface} stream has {want_type!r}")
        flags = lsl.proc_dejitter if c.dejitter else 0
        try:
            # recover: liblsl re-resolves a lost stream by name, type, format, channel count and
            # source id (refusing an ambiguous match) and keeps the samples already received
            inlet = lsl.StreamInlet(chosen, max_buflen=c.max_buffer_s, max_chunklen=0, recover=c.recover,
                                    processing_flags=flags)
            full = inlet.info(timeout=_SUBSCRIBE_TIMEOUT_S)  # resolver results carry an empty desc()
            tc = float(inlet.time_correction(timeout=_SUBSCRIBE_TIMEOUT_S))
            inlet.open_stream(timeout=_SUBSCRIBE_TIMEOUT_S)
        except (RuntimeError, self._timeout) as exc:
            raise DeviceError(f"{self._backend}: could not subscribe to {c.name!r} ({describe(chosen)}): {exc}") from exc
        try:
            layout = self._check(full)
        except ConfigError:
            try:
                inlet.close_stream()
            except Exception as exc:
                log.debug("%s: close_stream after a refused stream: %s", self._backend, exc)
            raise
        before = self.clock.now()
        local = float(lsl.local_clock())
        after = self.clock.now()
        self._local_to_clock = (before + after) / 2 - local
        self._tc = tc
        self._inlet, self._stream, self._layout = inlet, describe(full), layout
        dev = layout.info
        s = self._stream
        self._info = DeviceInfo(
            interface=self.interface, backend=self._backend, model=f"LSL mirror of {dev.model}", channels=dev.channels,
            units=dev.units, sample_rate_hz=dev.sample_rate_hz, digits=dev.digits, joints=dev.joints,
            limits=dev.limits, serial_number=s.source_id or None,
            extra={**dev.extra, "stream_name": s.name, "source_id": s.source_id, "hostname": s.hostname,
                   "published_backend": dev.backend, "source_id_pinned": c.source_id is not None},
        )

    def _check(self, full: Any) -> StreamLayout:
        name = self.config.name
        own = full.desc().child("handctl")
        text = own.child_value("device_info") if not own.empty() else ""
        if not text:
            raise ConfigError(f"{self._backend}: LSL stream {name!r} ({describe(full)}) carries no handctl device "
                              "description (desc/handctl/device_info); publish it with handctl stream or "
                              "handctl.drivers.lsl.Outlet")
        dev = info_from_json(text, source=f"LSL stream {name!r}")
        if dev.interface != self.interface:
            raise ConfigError(f"{self._backend}: LSL stream {name!r} mirrors a {dev.interface}, not a {self.interface}")
        layout = layout_for(dev)
        n = int(full.channel_count())
        if n != layout.channel_count or (self.config.channels is not None and n != self.config.channels):
            want = self.config.channels if self.config.channels is not None else layout.channel_count
            raise ConfigError(f"{self._backend}: LSL stream {name!r} ({describe(full)}) has {n} channels but "
                              f"{'channels= asks for' if self.config.channels is not None else 'its layout has'} "
                              f"{want}; refusing a stream whose samples would be misread")
        return layout

    # -- reading ---------------------------------------------------------------------
    def _read(self, timeout: float | None) -> Any:
        if self._queue:
            return self._queue.popleft()
        if self._inlet is None:
            self._recover(None)
        try:
            self._fill(timeout)
        except self._lost as exc:  # recover=false: liblsl gives up on the stream itself
            self.losses += 1
            self._drop()
            raise DeviceError(f"{self._backend}: {self._what()} was lost; recover=false, so close() and open() "
                              "again (or the next read() re-resolves it)") from exc
        if not self._queue:
            if self._gone():
                self.losses += 1
                raise DeviceError(f"{self._backend}: {self._what()} is gone: no publisher with its source id answered "
                                  f"within {self.config.resolve_timeout_s:g} s; every sample received before was "
                                  "delivered, and the inlet reconnects when a publisher with the same name and source "
                                  "id comes back")
            raise DeviceTimeoutError(f"{self._backend}: no sample from {self._what()} within {timeout:g} s")
        return self._queue.popleft()

    def _gone(self) -> bool:
        """Whether the publisher no longer answers resolvers (checked only after a read timed out)."""
        s = self._stream
        if s is None or not s.source_id:
            return False
        try:
            found = self._lsl.resolve_byprop("source_id", s.source_id, minimum=1, timeout=self.config.resolve_timeout_s)
        except RuntimeError:
            return False
        return not any(i.name() == s.name for i in found)

    def _recover(self, cause: BaseException | None) -> None:
        try:
            self._connect(pin=self._stream)
        except (DeviceError, ConfigError) as err:
            raise DeviceError(f"{self._backend}: {self._what()} was lost and no stream with the same name, source id "
                              f"and host came back ({err}); the next read() tries again") from (cause or err)
        log.warning("%s: %s was lost and has been found again", self._backend, self._what())

    def _fill(self, timeout: float | None) -> None:
        inlet = self._inlet
        try:
            self._tc = float(inlet.time_correction(timeout=0.0))
        except self._timeout:
            pass  # keep the previous estimate
        self._drain_all(inlet)
        if self._queue:
            return
        if timeout is None:
            while not self._queue:
                self._drain(inlet.pull_chunk(timeout=_WAIT_SLICE_S, max_samples=1))
        elif timeout > 0:
            self._drain(inlet.pull_chunk(timeout=timeout, max_samples=1))
        if self._queue:
            self._drain_all(inlet)

    def _drain_all(self, inlet: Any) -> None:
        """Everything buffered, without waiting, in pulls of ``_PULL_SAMPLES``."""
        while True:
            got = inlet.pull_chunk(timeout=0.0, max_samples=_PULL_SAMPLES)
            self._drain(got)
            if len(got[1]) < _PULL_SAMPLES:
                return

    def _drain(self, got: tuple[Sequence[Sequence[float]], Sequence[float]]) -> None:
        samples, stamps = got
        layout = self._layout
        assert layout is not None
        shift = self._tc + self._local_to_clock
        for row, ts in zip(samples, stamps):
            self._queue.append(layout.frame(row, float(ts) + shift))


class LSLFSRBand(_LSLMirror):
    """An :class:`~handctl.interfaces.FSRBand` mirrored from LSL (read-only).

    ``read()`` returns the samples received since the previous read as one block, cut
    where the excitation changes or the stamps leave the sampling period
    (:meth:`~handctl.recording.layout.StreamLayout.fsr_blocks`).
    """

    interface: ClassVar[str] = "FSRBand"
    url_key: ClassVar[str] = "lsl+fsr"
    url_form: ClassVar[str] = url_form_of("lsl+fsr")
    description: ClassVar[str] = "FSR bands published on LSL by another handctl, matched by name and source id"

    def _drain(self, got: tuple[Sequence[Sequence[float]], Sequence[float]]) -> None:
        samples, stamps = got
        if not len(stamps):
            return
        layout = self._layout
        assert layout is not None
        rows = np.asarray(samples, dtype=np.float64)
        ts = np.asarray(stamps, dtype=np.float64) + (self._tc + self._local_to_clock)
        if self._queue:  # the newest unread block may go on with these samples
            last_rows, last_ts = layout.rows(self._queue.pop())
            rows, ts = np.vstack([last_rows, rows]), np.concatenate([last_ts, ts])
        self._queue.extend(layout.fsr_blocks(rows, ts))

    def set_excitation(self, band: str, volts: float) -> None:
        """A mirror cannot drive the publisher's bands.

        :raises CommandRangeError: an unknown band or a voltage outside the published limits.
        :raises UnsupportedCommandError: otherwise (change Vin on the publishing machine).
        """
        self._require_open()
        lo, hi = self._info.limits.get("excitation_v", (float("-inf"), float("inf")))
        if band not in self._info.extra.get("bands", ()) or not (lo <= float(volts) <= hi):
            raise CommandRangeError(f"{self._backend}: excitation {volts!r} V for band {band!r} is outside the "
                                    "published device's limits")
        raise UnsupportedCommandError(f"{self._backend} mirrors {self._what()}: set the excitation on the machine "
                                      "that publishes it")


class LSLProximityArray(_LSLMirror):
    """A :class:`~handctl.interfaces.ProximityArray` mirrored from LSL."""

    interface: ClassVar[str] = "ProximityArray"
    url_key: ClassVar[str] = "lsl+proximity"
    url_form: ClassVar[str] = url_form_of("lsl+proximity")
    description: ClassVar[str] = "a proximity array published on LSL by another handctl, matched by source id"


class LSLPoseTracker(_LSLMirror):
    """A :class:`~handctl.interfaces.PoseTracker` mirrored from LSL."""

    interface: ClassVar[str] = "PoseTracker"
    url_key: ClassVar[str] = "lsl+pose"
    url_form: ClassVar[str] = url_form_of("lsl+pose")
    description: ClassVar[str] = "a pose tracker published on LSL by another handctl, matched by source id"


class LSLHandMirror(_LSLMirror):
    """A read-only view of a hand's state published on LSL.

    It has the ``Hand`` reading methods (``read()`` -> :class:`~handctl.types.HandState`,
    ``info.digits``); every command raises :class:`~handctl.errors.UnsupportedCommandError`:
    a hand is driven only by the machine it is wired to.
    """

    interface: ClassVar[str] = "Hand"
    url_key: ClassVar[str] = "lsl+hand"
    url_form: ClassVar[str] = url_form_of("lsl+hand")
    description: ClassVar[str] = "read-only mirror of a hand's state published on LSL (commands are refused)"

    def read(self, timeout: float | None = None) -> HandState:
        return super().read(timeout)  # type: ignore[no-any-return]

    @property
    def is_enabled(self) -> bool:
        return False

    def _refuse(self, what: str) -> UnsupportedCommandError:
        self._require_open()  # the lifecycle comes first: NotOpenError before open()
        return UnsupportedCommandError(f"{self._backend} is a read-only mirror of {self._what()}: {what} is refused; "
                                       "command the hand on the machine it is wired to")

    def enable(self) -> None:
        """:raises UnsupportedCommandError: always."""
        raise self._refuse("enable()")

    def disable(self) -> None:
        """Nothing to disable: a mirror is never enabled."""

    def heartbeat(self) -> None:
        """:raises UnsupportedCommandError: always."""
        raise self._refuse("heartbeat()")

    def stop(self, digits: Sequence[str] | None = None) -> None:
        """:raises UnsupportedCommandError: always."""
        raise self._refuse("stop()")

    def move_digit(self, digit: str, motion: Any, velocity: float | None = None,
                   duration_s: float | None = None) -> None:
        """:raises UnsupportedCommandError: always."""
        raise self._refuse("move_digit()")

    def open_all(self, velocity: float | None = None) -> None:
        """:raises UnsupportedCommandError: always."""
        raise self._refuse("open_all()")

    def close_all(self, velocity: float | None = None) -> None:
        """:raises UnsupportedCommandError: always."""
        raise self._refuse("close_all()")

    def set_joint_positions(self, positions_rad: ArrayLike) -> None:
        """:raises UnsupportedCommandError: always."""
        raise self._refuse("set_joint_positions()")

    def set_assist_level(self, level: float) -> None:
        """:raises UnsupportedCommandError: always."""
        raise self._refuse("set_assist_level()")
