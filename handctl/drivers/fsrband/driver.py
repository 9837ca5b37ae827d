"""``fsrband+serial``: force-myography sensor bands behind a handctl serial bridge.

Two bands as in the SEM Glove FMG study: SBe (8 FSR-402 near the elbow) and SBw (4 near
the wrist), each FSR in a non-inverting amplifier ``Vout = (1 + Rref / Rfsr) * Vin`` with
``Rref = 100 kOhm`` and ``Vin`` from the bridge's DAC (per band). The bridge streams every
sensor's ADC counts with a tick timestamp, one sample per SAMPLES frame; this driver decodes
whatever frames arrived together with one numpy pass (no per-sample Python) and delivers
them as :class:`~handctl.types.FSRFrame` blocks (amplifier output in volts, stamped on the
injected clock), and sets each band's Vin with an acknowledged command.

``read()`` returns every sample received and not yet read, as one block, except where the
stream breaks: a block never spans a change of Vin (each SAMPLES frame carries the Vin it
was taken at) nor a lost sample (a tick step other than the sampling period), so sample
``i`` of a block is always at ``timestamp + i / sample_rate_hz``. With ``block_samples=N``
a read that finds fewer than N samples first waits the time the missing ones take to
arrive (N / sample_rate_hz at most, never past its timeout), so a loop that consumes
N-sample windows reads once per window instead of once per sample.

Faults never crash a reader: corrupt bytes are skipped (counted in :meth:`link_stats`), a
lost port is reported (:meth:`take_faults`) and reopened when it comes back, after which
the bands' excitation and the stream are configured again.
"""

from __future__ import annotations

from collections import deque
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from ...clock import Clock
from ...errors import CommandRangeError, ConfigError, DeviceError, ProtocolError
from ...lifecycle import SensorBase
from ...registry import BackendURL, config_from_url, url_form_of
from ...types import DeviceInfo, FSRFrame, HandFault
from ..bridge.codec import AckStatus
from ..bridge.config import BridgeConfig
from ..bridge.framing import HEADER_SIZE, TRAILER_SIZE
from ..bridge.link import BridgeLink, SerialPort, TickMapper
from ..bridge.stream import BridgeStreamReader, sample_payloads
from .codec import FSRBandLayout, FSRBandProtocol

__all__ = ["FSRBandSerial", "FSRBandConfig", "BAND_NAMES"]

BAND_NAMES: tuple[str, str] = ("SBe", "SBw")


class _Run:
    """Consecutive samples received at one Vin, not yet read: the first one's host time,
    Vin per band (mV), the ADC counts (in the pieces they arrived in) and the last tick."""

    __slots__ = ("t0", "vin_mv", "parts", "n", "last_tick")

    def __init__(self, t0: float, vin_mv: tuple[int, ...], counts: NDArray[np.integer[Any]], last_tick: int) -> None:
        self.t0, self.vin_mv, self.parts, self.n, self.last_tick = t0, vin_mv, [counts], int(counts.shape[0]), last_tick

    def extend(self, counts: NDArray[np.integer[Any]], last_tick: int) -> None:
        self.parts.append(counts)
        self.n += int(counts.shape[0])
        self.last_tick = last_tick

    def drop(self, k: int, rate_hz: float) -> int:
        """Forget the oldest ``min(k, n)`` samples; returns how many went."""
        counts = np.concatenate(self.parts) if len(self.parts) > 1 else self.parts[0]
        k = min(k, self.n)
        self.parts, self.n = [counts[k:]], self.n - k
        self.t0 += k / rate_hz
        return k

    def frame(self, lsb_v: float, excitation_v: NDArray[np.float64], rate_hz: float) -> FSRFrame:
        """The run as one block; ``excitation_v``: its Vin per channel, V."""
        counts = np.concatenate(self.parts) if len(self.parts) > 1 else self.parts[0]
        volts = counts.astype(np.float64)  # exact, then one rounding per sample: np.multiply(..., dtype=float64)
        volts *= lsb_v
        return FSRFrame(timestamp=self.t0, voltage_v=volts, excitation_v=excitation_v, sample_rate_hz=rate_hz)


class FSRBandConfig(BridgeConfig):
    """Options of the FSR band bridge (URL query fields; the port and link timing come
    from :class:`~handctl.drivers.bridge.config.BridgeConfig`)."""

    baud: int = Field(921600, gt=0, description="UART baud rate (ignored by USB CDC-ACM bridges)")
    sample_rate_hz: float = Field(1000.0, gt=0, le=2000)
    elbow_sensors: int = Field(8, ge=1, le=32, description="sensors on band SBe")
    wrist_sensors: int = Field(4, ge=1, le=32, description="sensors on band SBw")
    excitation_v: float = Field(0.1, ge=0, description="Vin applied to both bands at open, V")
    queue_s: float = Field(10.0, gt=0, description="samples kept for a slow reader, s of stream")
    block_samples: int = Field(1, ge=1, le=10000,
                               description="read() waits (at most block_samples / sample_rate_hz) for this many samples")


class FSRBandSerial(BridgeStreamReader[_Run], SensorBase[FSRFrame]):
    """SBe + SBw bands over a serial bridge.

    :param config: options (or pass them as keywords).
    :param port: a pyserial-compatible port object, unopened (default: one made from
        ``config.port`` with ``serial.serial_for_url``).
    :param clock: host clock for timestamps and timeouts.
    :param protocol: the bridge's message set (a subclass for other firmware).
    :param backend: label for ``info.backend`` (default: the URL form).
    """

    interface: ClassVar[str] = "FSRBand"
    url_form: ClassVar[str] = url_form_of("fsrband+serial")
    description: ClassVar[str] = "FSR-402 sensor bands (SBe 8, SBw 4) behind a handctl serial bridge"

    def __init__(self, config: FSRBandConfig | None = None, *, port: SerialPort | None = None, clock: Clock | None = None,
                 protocol: FSRBandProtocol | None = None, backend: str = "fsrband+serial", **options: Any) -> None:
        super().__init__(clock=clock)
        self.config = c = config if config is not None else FSRBandConfig(**options)
        self.protocol = protocol or FSRBandProtocol()
        # SAMPLES frames that arrive together come as one run, decoded in one pass
        self.link = BridgeLink.for_config(c, port, self.protocol, self.clock, backend=backend, url_form=self.url_form,
                                          run_types=frozenset({self.protocol.SAMPLES}))
        self._sensors = (c.elbow_sensors, c.wrist_sensors)
        self._check_bandwidth()
        self._backend = backend
        self._layout = FSRBandLayout(self._sensors)
        self._vin_v = [c.excitation_v, c.excitation_v]
        self._queue: deque[_Run] = deque()
        self._queued = 0  # samples in the queue
        self._cap = max(1, int(c.queue_s * c.sample_rate_hz))
        self.dropped_by_reader = 0
        self._configured = -1
        self._ticks: TickMapper | None = None
        self._info = self._make_info(None)
        self._excitation_cache: tuple[tuple[int, ...], NDArray[np.float64]] | None = None
        self._steady: tuple[tuple[float, int], bytes] | None = None

    @classmethod
    def from_url(cls, url: BackendURL, **kwargs: Any) -> FSRBandSerial:
        port = (url.host + url.path) if url.host else url.path
        fixed = {"port": port} if port else {}
        config = config_from_url(FSRBandConfig, url, cls.url_form, **fixed)
        return cls(config, **kwargs)

    # -- capabilities ----------------------------------------------------------------------
    def _make_info(self, serial_number: str | None) -> DeviceInfo:
        lay = self._layout
        names = tuple(f"{band}{i}" for band, n in zip(BAND_NAMES, lay.sensors) for i in range(n))
        band_of = tuple(b for b, n in enumerate(lay.sensors) for _ in range(n))
        return DeviceInfo(
            interface="FSRBand", backend=self._backend, model="FSR-402 sensor bands (handctl bridge)",
            channels=names, units="V", sample_rate_hz=self._rate,
            limits={"excitation_v": (0.0, lay.dac_full_scale_mv / 1000), "voltage_v": (0.0, lay.adc_full_scale_mv / 1000)},
            serial_number=serial_number,
            extra={"bands": BAND_NAMES, "band_of_channel": band_of, "r_ref_ohm": float(lay.r_ref_ohm),
                   "adc_bits": lay.adc_bits, "dac_bits": lay.dac_bits, "protocol": self.protocol.NAME,
                   "port": self.config.port},
        )

    def _check_bandwidth(self) -> None:
        c = self.config
        payload = 4 + 2 * 2 + 2 * sum(self._sensors)
        if payload > 255:
            raise ConfigError(f"{sum(self._sensors)} sensors do not fit one SAMPLES frame (at most 123)")
        wire_bytes = payload + HEADER_SIZE + 2 + TRAILER_SIZE + 1  # header, COBS overhead, trailer, delimiter
        need = c.sample_rate_hz * wire_bytes * 10
        if need > 0.9 * c.baud:
            raise ConfigError(f"{c.sample_rate_hz:g} Hz of {wire_bytes}-byte frames needs about {need:,.0f} baud; "
                              f"baud={c.baud} is too slow (lower sample_rate_hz or raise baud)")

    # -- lifecycle ---------------------------------------------------------------------------
    def _check_device(self) -> None:
        lo, hi = self._info.limit("excitation_v")
        if not all(lo <= v <= hi for v in self._vin_v):
            raise ConfigError(f"excitation_v={self.config.excitation_v} V is outside the bridge's DAC range "
                              f"[{lo}, {hi}] V")

    def _adopt(self, layout_bytes: bytes) -> None:
        try:
            layout = self.protocol.decode_layout(layout_bytes)
        except ProtocolError as exc:
            self.link.disconnect()
            raise DeviceError(f"{self._backend}: bad HELLO layout: {exc}") from exc
        if layout.sensors != self._sensors:
            self.link.disconnect()
            raise DeviceError(f"{self._backend}: the bridge has bands of {layout.sensors} sensors, the configuration "
                              f"expects {self._sensors} (elbow_sensors, wrist_sensors)")
        self._layout = layout
        self._excitation_cache = None

    def _configure(self) -> None:
        """Apply both bands' Vin and start the stream (at open and after every reboot)."""
        generation = self.link.generation
        patience = self.config.connect_timeout_s
        for band in range(len(BAND_NAMES)):
            self._send_excitation(band, self._vin_v[band], patience)
        ack = self.link.request(self.protocol.START_STREAM,
                                self.protocol.encode_start_stream(round(1e6 / self.config.sample_rate_hz)), patience_s=patience)
        if ack.status is not AckStatus.OK:
            raise DeviceError(f"{self._backend}: the bridge refused {self.config.sample_rate_hz:g} Hz ({ack.status.name})")
        assert self.link.hello is not None
        self._ticks = TickMapper(self.link.hello.tick_hz)
        self.link.decoder.prepare_run(4 + 2 * len(self._layout.sensors) + 2 * self._layout.n_sensors)
        self._queued = sum(r.n for r in self._queue)  # open() emptied the queue; a reboot keeps it
        self._configured = generation

    # -- commands ----------------------------------------------------------------------------
    def set_excitation(self, band: str, volts: float) -> None:
        """Set band ``band``'s Vin (``"SBe"`` or ``"SBw"``), V; waits for the bridge's ACK.

        The DAC quantises the value (``info.extra["dac_bits"]``); frames report the Vin applied.

        :raises CommandRangeError: for an unknown band or a value outside ``info.limits["excitation_v"]``.
        :raises DeviceTimeoutError: when the bridge does not acknowledge.
        :raises DeviceError: when the port is gone.
        """
        self._require_open()
        if band not in BAND_NAMES:
            raise CommandRangeError(f"unknown band {band!r}; bands are {list(BAND_NAMES)}")
        lo, hi = self._info.limit("excitation_v")
        v = float(volts)
        if not (lo <= v <= hi):
            raise CommandRangeError(f"excitation {volts!r} V is outside the DAC range [{lo:g}, {hi:g}] V")
        index = BAND_NAMES.index(band)
        self._send_excitation(index, v)
        self._vin_v[index] = v

    def _send_excitation(self, band: int, volts: float, patience_s: float = 0.0) -> None:
        ack = self.link.request(self.protocol.SET_EXCITATION, self.protocol.encode_set_excitation(band, round(volts * 1000)),
                                patience_s=patience_s)
        if ack.status is AckStatus.OUT_OF_RANGE:
            raise CommandRangeError(f"the bridge refused Vin {volts:g} V for band {BAND_NAMES[band]}")
        if ack.status is not AckStatus.OK:
            raise DeviceError(f"{self._backend}: SET_EXCITATION failed ({ack.status.name})")

    # -- reading -----------------------------------------------------------------------------
    def _read(self, timeout: float | None) -> FSRFrame:
        c = self.config
        start = self.clock.now()
        if c.block_samples > 1 and self._queued < c.block_samples:
            short = (c.block_samples - self._queued) / c.sample_rate_hz
            self.clock.sleep(short if timeout is None else min(short, timeout))
        if self._queue and self.link.connected:
            self._ingest(self.link.receive(0.0))  # whatever else has arrived: read everything available
        remaining = None if timeout is None else max(0.0, timeout - (self.clock.now() - start))
        run = self._read_queued(remaining)
        self._queued -= run.n
        return run.frame(self._lsb, self._excitation_of(run.vin_mv), self._rate)

    def _excitation_of(self, vin_mv: tuple[int, ...]) -> NDArray[np.float64]:
        """Vin per channel (V) for the bands' Vin ``vin_mv`` (mV); the last one is kept, as
        it changes only when a band's Vin is set (FSRFrame takes its own copy)."""
        cached = self._excitation_cache
        if cached is None or cached[0] != vin_mv:
            vin = np.asarray(vin_mv, dtype=np.float64) / 1000.0
            cached = self._excitation_cache = (vin_mv, vin[self._band_of])
        return cached[1]

    @property
    def _rate(self) -> float:
        """The sampling rate the bridge runs: a whole number of microseconds per sample."""
        return 1e6 / round(1e6 / self.config.sample_rate_hz)

    def _ingest(self, frames: list[Any]) -> None:
        lay, ticks = self._layout, self._ticks
        if ticks is None:
            return
        bands, n = len(lay.sensors), lay.n_sensors
        size = 4 + 2 * bands + 2 * n
        blob, arrivals = sample_payloads(frames, self.protocol.SAMPLES, size, self.link.counters)
        if not arrivals:
            return
        # the wire's u32 ticks and u16 words as views of the payloads (no int64 copies: the
        # same values, and a u32 difference is the step modulo 2**32)
        tick, vin_mv, counts = self.protocol.sample_columns(blob, lay)
        if counts.size and counts.max() >= 1 << lay.adc_bits:  # a count beyond the ADC's range: a bad payload
            good = counts.max(axis=1) < (1 << lay.adc_bits)
            self.link.counters.bad_payloads += int(np.count_nonzero(~good))
            tick, vin_mv, counts = tick[good], vin_mv[good], counts[good]
            arrivals = [a for a, g in zip(arrivals, good) if g]
            if not tick.size:
                return
        step = tick[1:] - tick[:-1]
        # a new run wherever Vin changes or a sample is missing (a tick step off the period)
        period = ticks.tick_hz / self._rate
        half = period / 2
        # usually no cut: every step the period (or within half a period of it: the extremes
        # are, and the test is an interval) and one Vin throughout; else find each cut
        if not step.size or ((step.tobytes() == self._steady_steps(period, step.size)
                              or (abs(int(step.min()) - period) <= half and abs(int(step.max()) - period) <= half))
                             and vin_mv.tobytes() == vin_mv[0].tobytes() * len(vin_mv)):
            cut: list[int] = []
        else:
            cut = (np.flatnonzero((np.abs(step - period) > half) | (vin_mv[1:] != vin_mv[:-1]).any(axis=1)) + 1).tolist()
        # one read's frames usually arrived together, and with no cut only the first
        # sample's time is wanted
        first = arrivals[0]
        if not cut and min(arrivals) == max(arrivals):
            stamps: Any = [ticks.to_host_first(int(tick[0]), int(tick[-1]), step, first)]
        else:
            stamps = ticks.to_host_array(tick, np.asarray(arrivals), steps=step)
        last = self._queue[-1] if self._queue else None
        for a, b in zip([0, *cut], [*cut, int(tick.size)]):
            vin = tuple(vin_mv[a].tolist())
            if (last is not None and last.vin_mv == vin and a == 0
                    and abs((int(tick[0]) - last.last_tick) % (1 << 32) - period) <= period / 2):
                last.extend(counts[a:b], int(tick[b - 1]))
            else:
                last = _Run(float(stamps[a]), vin, counts[a:b], int(tick[b - 1]))
                self._queue.append(last)
            self._queued += b - a
        while self._queued > self._cap:  # a slow reader: the oldest samples go
            cut_n = self._queue[0].drop(self._queued - self._cap, self._rate)
            if self._queue[0].n == 0:
                self._queue.popleft()
            self._queued -= cut_n
            self.dropped_by_reader += cut_n

    def _steady_steps(self, period: float, n: int) -> bytes:
        """``n`` tick steps of exactly ``period`` as the u32 bytes ``_ingest`` compares
        (nothing matches a period that is not a whole number of ticks)."""
        key = (period, n)
        cached = self._steady
        if cached is None or cached[0] != key:
            whole = period.is_integer() and 0 < period < 1 << 32
            cached = self._steady = (key, np.full(n, period, "<u4").tobytes() if whole else b"")
        return cached[1]

    @property
    def _lsb(self) -> float:
        lay = self._layout
        return lay.adc_full_scale_mv / 1000 / ((1 << lay.adc_bits) - 1)

    @property
    def _band_of(self) -> NDArray[np.int64]:
        return np.asarray(self._info.extra["band_of_channel"], dtype=np.int64)

    # -- diagnostics -------------------------------------------------------------------------
    def take_faults(self) -> list[HandFault]:
        """Fault events (port lost, bridge rebooted) since the previous call."""
        return self.link.take_faults()

    def link_stats(self) -> dict[str, Any]:
        """Frames, CRC errors, malformed pieces, sequence gaps, reconnects... and samples a
        slow reader lost (``dropped_by_reader``)."""
        return {**self.link.stats(), "dropped_by_reader": self.dropped_by_reader}

    @property
    def excitation_v(self) -> dict[str, float]:
        """The Vin last set per band, V."""
        return dict(zip(BAND_NAMES, self._vin_v))
