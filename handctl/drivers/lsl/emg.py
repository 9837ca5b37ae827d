"""``lsl://<stream name>``: EMG from a Lab Streaming Layer stream (pylsl, extra ``lsl``).

Identity: a stream is opened only when its name matches **and** its source id (and host,
when pinned) is the configured one; without ``source_id`` the name must be unique on the
network, and a warning says how to pin the one that was found (see
:mod:`handctl.drivers.lsl.streams` for why). The stream's declared type, channel count,
nominal rate and channel format must match the configuration.

Units: samples are converted to volts from the unit each channel declares in the stream
description (``desc/channels/channel/unit``: ``microvolts``, ``mV``, ``-6``...); an
undeclared or unknown unit is refused unless the URL says ``unit=``.

Time: a sample's LSL timestamp ``t_remote`` is on the sender's ``local_clock``.
``StreamInlet.time_correction()`` gives ``tc`` with ``t_local = t_remote + tc`` (this
machine's LSL clock); at ``open()`` the offset ``k = clock.now() - pylsl.local_clock()``
is measured once (bracketed by two ``clock.now()`` readings), so a sample is at
``t_remote + tc + k`` on the injected clock. ``tc`` is re-read on every ``read()`` (liblsl
refreshes its estimate in the background). ``EMGChunk.timestamp`` is the first sample's
mapped time.

Gaps: consecutive timestamps further apart than ``gap_threshold_periods`` sample periods
mean samples were lost (by the sender, the network, or an inlet buffer that overflowed
because ``read()`` was not called for ``max_buffer_s``). Because an ``EMGChunk`` promises
evenly spaced samples, a chunk never spans a gap: ``read()`` returns the samples up to it
and the next ``read()`` starts after it. :attr:`LSLEMGChannel.stats` counts gaps and the
samples missing in them.

Loss: liblsl's own silent recovery is switched off (it would re-match streams by its own
rules). On ``LostError`` the driver, when ``recover`` is true, re-resolves once for a
stream with the same name, source id and host as the one it had opened, with the same
checks; otherwise (or when none comes back) ``read()`` raises
:class:`~handctl.errors.DeviceError` and the next ``read()`` tries again.
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, ClassVar, Literal
from urllib.parse import quote, unquote

import numpy as np
from pydantic import Field, field_validator

from ...clock import Clock
from ...config import BackendConfig
from ...errors import BackendUnavailableError, ConfigError, DeviceError, DeviceTimeoutError
from ...lifecycle import SensorBase
from ...registry import BackendURL, config_from_url, url_form_of
from ...types import DeviceInfo, EMGChunk
from .streams import StreamIdentity, channel_desc, check_format, describe, select_stream, volts_per_unit

__all__ = ["LSLEMGChannel", "LSLEMGConfig", "LSLStreamStats"]

log = logging.getLogger(__name__)

#: the resolver returns as soon as ``minimum`` streams answered; asking for more than can
#: exist makes it listen for the whole ``resolve_timeout_s``, so a second stream with the
#: same name cannot hide behind the first answer.
_LISTEN_FOR_ALL = 1024
#: ``read(timeout=None)`` waits in slices of this many seconds (each one liblsl call)
_WAIT_SLICE_S = 1.0
_FORMATS = ("float32", "double64", "string", "int32", "int16", "int8", "int64")


class LSLEMGConfig(BackendConfig):
    """Options of ``lsl://<name>``; ``name`` comes from the URL host (percent-decoded)."""

    name: str = Field(min_length=1, description="LSL stream name")
    source_id: str | None = Field(None, min_length=1, description="required source id of the stream")
    hostname: str | None = Field(None, min_length=1, description="required host of the stream")
    type: str = Field("EMG", description="required stream content type")
    channels: int | None = Field(None, ge=1, le=1024, description="required channel count")
    sample_rate_hz: float | None = Field(None, gt=0, le=1e6, description="required nominal rate")
    channel_format: Literal["float32", "double64", "int8", "int16", "int32", "int64"] | None = None
    unit: str | None = Field(None, description="unit of the numbers where the stream declares none (uV, mV, V)")
    resolve_timeout_s: float = Field(1.0, gt=0, le=60, description="how long open() listens for streams")
    max_buffer_s: int = Field(2, ge=1, le=360, description="inlet buffer; older unread samples are dropped")
    max_chunk_samples: int = Field(4096, ge=1, le=1_000_000, description="most samples one read() returns")
    gap_threshold_periods: float = Field(1.5, gt=1, le=1000, description="timestamp step that counts as a gap")
    recover: bool = Field(True, description="re-resolve the same stream when it is lost")

    @field_validator("name")
    @classmethod
    def _no_quote(cls, value: str) -> str:
        # liblsl builds the XPath query name='<value>'; a quote would change its meaning
        if "'" in value:
            raise ValueError("an LSL stream name used for resolving cannot contain a single quote")
        return value

    @field_validator("unit")
    @classmethod
    def _known_unit(cls, value: str | None) -> str | None:
        if value is not None and volts_per_unit(value) is None:
            raise ValueError("unit must be a voltage unit: V, mV, uV, nV (or volts, millivolts, microvolts)")
        return value


@dataclass(frozen=True)
class LSLStreamStats:
    """Counters since ``open()``.

    :ivar samples: samples delivered by ``read()``.
    :ivar gaps: timestamp jumps longer than ``gap_threshold_periods`` sample periods.
    :ivar dropped_samples: samples missing in those gaps (jump / period - 1, rounded).
    :ivar timestamp_regressions: steps where a timestamp did not advance.
    :ivar stream_losses: times liblsl reported the stream lost.
    :ivar recoveries: times the same stream was found again after a loss.
    """

    samples: int = 0
    gaps: int = 0
    dropped_samples: int = 0
    timestamp_regressions: int = 0
    stream_losses: int = 0
    recoveries: int = 0


def _import_pylsl() -> Any:
    try:
        return importlib.import_module("pylsl")
    except (ImportError, RuntimeError, OSError) as exc:  # pylsl raises RuntimeError when liblsl is missing
        raise BackendUnavailableError(
            f"lsl:// needs pylsl and its liblsl library ({exc}): pip install 'handctl[lsl]'", extra="lsl", name="pylsl"
        ) from exc


def _lsl_error(pylsl: Any, name: str) -> type[BaseException]:
    # pylsl 1.17+ defines its errors in pylsl.util without re-exporting them
    for owner in (getattr(pylsl, "util", None), pylsl):
        err = getattr(owner, name, None)
        if isinstance(err, type) and issubclass(err, BaseException):
            return err
    raise BackendUnavailableError(f"this pylsl has no {name}; install a supported one: pip install 'handctl[lsl]'",
                                  extra="lsl", name="pylsl")


class LSLEMGChannel(SensorBase[EMGChunk]):
    """An :class:`~handctl.interfaces.EMGChannel` reading an LSL stream.

    :param config: options (or pass them as keywords).
    :param clock: the clock chunk timestamps are mapped onto.
    """

    interface: ClassVar[str] = "EMGChannel"
    url_form: ClassVar[str] = url_form_of("lsl")
    description: ClassVar[str] = "EMG from a Lab Streaming Layer stream, matched by name and source id"

    def __init__(self, config: LSLEMGConfig | None = None, *, clock: Clock | None = None, **options: Any) -> None:
        super().__init__(clock=clock)
        self.config = config if config is not None else LSLEMGConfig(**options)
        c = self.config
        self._backend = "lsl://" + quote(c.name, safe="")
        self._info = DeviceInfo(
            interface="EMGChannel", backend=self._backend, model=f"LSL stream {c.name!r}",
            channels=tuple(f"ch{i}" for i in range(c.channels or 0)), units="V", sample_rate_hz=c.sample_rate_hz,
            extra={"stream_name": c.name, "source_id": c.source_id, "hostname": c.hostname},
        )
        self._inlet: Any = None
        self._stream: StreamIdentity | None = None
        self._counts: dict[str, int] = {}

    @classmethod
    def from_url(cls, url: BackendURL, *, clock: Clock | None = None) -> LSLEMGChannel:
        """``lsl://<stream name>?options``; percent-encode a name with ``/``, ``?`` or spaces.

        :raises ConfigError: no name, a path, or a bad option.
        """
        name = unquote(url.host)
        if not name or url.path not in ("", "/"):
            raise ConfigError(f"{url.raw!r}: the stream name is the URL host (percent-encode '/' as %2F); "
                              f"expected {cls.url_form}")
        return cls(config_from_url(LSLEMGConfig, url, cls.url_form, name=name), clock=clock)

    @property
    def stats(self) -> LSLStreamStats:
        """Gap, loss and sample counters since ``open()``."""
        return LSLStreamStats(**self._counts)

    # -- lifecycle -------------------------------------------------------------------
    def _open(self) -> None:
        lsl = _import_pylsl()
        self._lsl = lsl
        self._lost_error = _lsl_error(lsl, "LostError")
        self._timeout_error = _lsl_error(lsl, "TimeoutError")
        self._formats = {int(getattr(lsl, "cf_" + n)): n for n in _FORMATS if hasattr(lsl, "cf_" + n)}
        self._counts = {f: 0 for f in LSLStreamStats.__dataclass_fields__}
        self._pending = np.zeros((0, 0))
        self._pending_ts = np.zeros(0)
        self._last_remote: float | None = None
        self._offset_s = 0.0
        self._connect(pin=None)
        s = self._stream
        assert s is not None
        if self.config.source_id is None:
            how = (f"?source_id={quote(s.source_id, safe='')}&hostname={quote(s.hostname, safe='')}" if s.source_id
                   else f"?hostname={quote(s.hostname, safe='')} (and give the sender a source id)")
            log.warning("%s: opened the only LSL stream with this name (%s) without a pinned source id; pin it with %s "
                        "so that another machine publishing the same name cannot take its place", self._backend, s, how)

    def _close(self) -> None:
        self._drop_inlet()
        self._stream = None

    def _drop_inlet(self) -> None:
        inlet, self._inlet = self._inlet, None
        if inlet is not None:
            try:
                inlet.close_stream()
            except Exception as exc:  # the stream may already be gone; closing must not raise
                log.debug("%s: close_stream failed: %s", self._backend, exc)

    @contextmanager
    def _lsl_calls(self, what: str) -> Iterator[None]:
        try:
            yield
        except self._timeout_error as exc:
            raise DeviceTimeoutError(f"{self._backend}: timed out {what} ({exc})") from exc
        except self._lost_error as exc:
            raise DeviceError(f"{self._backend}: the stream was lost {what}") from exc
        except RuntimeError as exc:  # pylsl's InvalidArgumentError / InternalError
            raise DeviceError(f"{self._backend}: liblsl failed {what}: {exc}") from exc

    def _connect(self, pin: StreamIdentity | None) -> None:
        """Resolve, check and subscribe; ``pin`` is the stream to find again after a loss."""
        c, lsl = self.config, self._lsl
        with self._lsl_calls("while resolving"):
            found = lsl.resolve_byprop("name", c.name, minimum=_LISTEN_FOR_ALL, timeout=c.resolve_timeout_s)
        info = select_stream(found, name=c.name, source_id=pin.source_id if pin else c.source_id,
                             hostname=pin.hostname if pin else c.hostname, waited_s=c.resolve_timeout_s)
        channels = c.channels if c.channels is not None or pin is None else len(self._info.channels)
        rate = c.sample_rate_hz if c.sample_rate_hz is not None or pin is None else self._info.sample_rate_hz
        check_format(info, stream_type=c.type, channels=channels, sample_rate_hz=rate,
                     channel_format=c.channel_format, format_names=self._formats)
        with self._lsl_calls("while connecting"):
            # recover=True: liblsl re-resolves a lost stream by name, type, format, channel count
            # and source id (refusing an ambiguous match) and keeps what it had buffered, so no
            # delivered sample is lost; where liblsl gives up (no source id, or recover=false)
            # it raises LostError and the driver re-matches the stream itself (_reconnect)
            inlet = lsl.StreamInlet(info, max_buflen=c.max_buffer_s, max_chunklen=0,
                                    recover=c.recover and bool(info.source_id()))
        try:
            with self._lsl_calls("waiting for the stream description and clock offset"):
                full = inlet.info(timeout=c.resolve_timeout_s)  # resolver results carry an empty desc()
                labels, scales, declared = channel_desc(full, c.unit)
                tc = float(inlet.time_correction(timeout=c.resolve_timeout_s))
                inlet.open_stream(timeout=c.resolve_timeout_s)
        except BaseException:
            try:
                inlet.close_stream()
            except Exception as exc:
                log.debug("%s: close_stream after a failed open: %s", self._backend, exc)
            raise
        before = self.clock.now()
        local = float(lsl.local_clock())
        after = self.clock.now()
        old_offset = self._offset_s
        self._local_to_clock = (before + after) / 2 - local
        self._tc = tc
        self._offset_s = tc + self._local_to_clock
        if self._last_remote is not None:  # re-express held timestamps in the new sender's clock
            self._last_remote += old_offset - self._offset_s
            self._pending_ts = self._pending_ts + (old_offset - self._offset_s)
        self._inlet, self._stream, self._scale = inlet, describe(full), np.asarray(scales)
        self._rate = float(full.nominal_srate())
        s = self._stream
        self._info = DeviceInfo(
            interface="EMGChannel", backend=self._backend, model=f"LSL stream {c.name!r}", channels=labels, units="V",
            sample_rate_hz=self._rate, serial_number=s.source_id or None,
            extra={"stream_name": s.name, "source_id": s.source_id, "hostname": s.hostname, "stream_type": full.type(),
                   "channel_format": self._formats.get(int(full.channel_format())), "declared_units": declared,
                   "source_id_pinned": c.source_id is not None},
        )

    # -- reading ---------------------------------------------------------------------
    def _read(self, timeout: float | None) -> EMGChunk:
        deadline = None if timeout is None else self.clock.now() + timeout
        recovered = False
        while True:
            try:
                if self._inlet is None:
                    self._reconnect(None)
                got = self._fill(deadline)
            except self._lost_error as exc:
                self._counts["stream_losses"] += 1
                self._drop_inlet()
                if recovered:
                    raise DeviceError(f"{self._backend}: the stream was lost again right after recovering") from exc
                self._reconnect(exc)
                recovered = True
                continue
            except RuntimeError as exc:  # pylsl's InternalError / InvalidArgumentError
                raise DeviceError(f"{self._backend}: liblsl failed while reading: {exc}") from exc
            if not got:
                # a recovery listens for resolve_timeout_s, which may use up the whole timeout
                why = " (the stream was lost and found again meanwhile)" if recovered else ""
                raise DeviceTimeoutError(f"{self._backend}: no samples within {timeout:g} s{why}")
            return self._emit()

    def _reconnect(self, cause: BaseException | None) -> None:
        what = f"the LSL stream ({self._stream})"
        if not self.config.recover:
            raise DeviceError(f"{self._backend}: {what} was lost; recover=false, so close() and open() again") from cause
        try:
            self._connect(pin=self._stream)
        except (DeviceError, ConfigError) as err:
            raise DeviceError(f"{self._backend}: {what} was lost and no stream with the same name, source id and host "
                              f"came back ({err}); the next read() tries again") from (cause or err)
        self._counts["recoveries"] += 1
        log.warning("%s: %s was lost and has been found again", self._backend, what)

    def _pull(self, timeout: float, max_samples: int) -> int:
        samples, stamps = self._inlet.pull_chunk(timeout=timeout, max_samples=max_samples)
        if not stamps:
            return 0
        data = np.asarray(samples, dtype=np.float64).reshape(len(stamps), -1)
        if self._pending.size or self._pending_ts.size:
            data = np.concatenate([self._pending, data])
        self._pending = data
        self._pending_ts = np.concatenate([self._pending_ts, np.asarray(stamps, dtype=np.float64)])
        return len(stamps)

    def _fill(self, deadline: float | None) -> bool:
        """Gather what is buffered; wait for one sample only when nothing is. The liblsl
        pull waits until ``max_samples`` arrived, so waiting asks for one sample, then drains."""
        try:
            self._tc = float(self._inlet.time_correction(timeout=0.0))
            self._offset_s = self._tc + self._local_to_clock
        except self._timeout_error:
            pass  # keep the previous estimate
        room = self.config.max_chunk_samples
        self._pull(0.0, room)
        if self._pending_ts.size:
            return True
        got = 0
        if deadline is None:
            while not got:
                got = self._pull(_WAIT_SLICE_S, 1)
        else:
            # one bounded wait: a clock that does not advance (SimClock on real LSL) cannot spin here
            remaining = deadline - self.clock.now()
            if remaining > 0:
                got = self._pull(remaining, 1)
        if got and room > 1:
            self._pull(0.0, room - 1)
        return bool(self._pending_ts.size)

    def _emit(self) -> EMGChunk:
        """The held samples up to the first gap (or all of them) as a chunk."""
        ts, data = self._pending_ts, self._pending
        period = 1.0 / self._rate
        limit = self.config.gap_threshold_periods * period
        if self._last_remote is not None:
            self._count_step(float(ts[0] - self._last_remote), period, limit)
        steps = np.diff(ts)
        breaks = np.flatnonzero((steps > limit) | (steps <= 0))
        end = int(breaks[0]) + 1 if breaks.size else len(ts)
        end = min(end, self.config.max_chunk_samples)
        self._pending, self._pending_ts = data[end:], ts[end:]
        self._last_remote = float(ts[end - 1])
        self._counts["samples"] += end
        return EMGChunk(timestamp=float(ts[0]) + self._offset_s, samples_v=data[:end] * self._scale[None, :],
                        sample_rate_hz=self._rate)

    def _count_step(self, step: float, period: float, limit: float) -> None:
        if step > limit:
            missing = max(1, int(round(step / period)) - 1)
            self._counts["gaps"] += 1
            self._counts["dropped_samples"] += missing
            log.debug("%s: gap of %.6f s (%d samples missing)", self._backend, step, missing)
        elif step <= 0:
            self._counts["timestamp_regressions"] += 1
