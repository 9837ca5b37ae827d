"""``emg+serial``: a serial ADC EMG front end behind a handctl serial bridge.

The bridge samples 1..16 differential channels at 1-4 kHz and sends them in packets
(message set in :mod:`.codec`, specification in ``docs/backends/emg.md``). This driver is
an :class:`~handctl.interfaces.EMGChannel`: every packet becomes one
:class:`~handctl.types.EMGChunk` in volts at the electrode (front-end and PGA gain
removed), stamped with its first sample's time on the injected clock. All packets a read
brings in are decoded together with numpy.

Faults never crash a reader: corrupt bytes are skipped (counted in :meth:`link_stats`),
lost samples are counted from the packets' sample index (``samples_lost``), a lost port
is reported and reopened, a rebooted bridge is configured again. **Electrode-off**: a
channel whose samples stay within ``flat_counts`` for ``flat_window_s`` (a lifted
electrode on a biased input), or whose samples pile up on an ADC rail (or whose packets
carry the bridge's CLIPPED / LEAD_OFF flags), is reported once per episode as a
``FaultKind.SENSOR`` fault and shown by :meth:`electrode_status`; the samples are still
delivered, unaltered, so a consumer (the cursor's guard) decides what to do.
"""

from __future__ import annotations

import struct
from collections import deque
from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from ...clock import Clock
from ...errors import ConfigError, DeviceError, ProtocolError
from ...lifecycle import SensorBase
from ...registry import BackendURL, config_from_url, url_form_of
from ...types import DeviceInfo, EMGChunk, FaultKind, HandFault
from ..bridge.codec import AckStatus
from ..bridge.config import BridgeConfig
from ..bridge.link import BridgeLink, SerialPort, TickMapper
from ..bridge.stream import BridgeStreamReader, sample_payloads
from .codec import MAX_SAMPLE_VALUES, SAMPLE_PERIOD_US_RANGE, EMGConfigure, EMGLayout, EMGProtocol, EMGStatus

__all__ = ["EMGSerial", "EMGSerialConfig"]

_PACKET_HEAD = struct.Struct("<IIBB")  # tick, first_sample, status, n (docs/backends/emg.md)
_COUNTS_LE = np.dtype("<i2")
_LEAD_OFF, _CLIPPED = int(EMGStatus.LEAD_OFF), int(EMGStatus.CLIPPED)
_RESERVED_STATUS = 0xFF & ~(_CLIPPED | _LEAD_OFF)


class EMGSerialConfig(BridgeConfig):
    """Options of the EMG bridge (URL query fields); the port and link timing come from
    :class:`~handctl.drivers.bridge.config.BridgeConfig`."""

    baud: int = Field(921600, gt=0, description="UART baud rate (ignored by USB CDC-ACM bridges)")
    channels: int = Field(1, ge=1, le=16, description="differential channels the bridge must have")
    sample_rate_hz: float = Field(2000.0, ge=1000, le=4000, description="1e6 / rate must be a whole number of us")
    samples_per_packet: int = Field(16, ge=1, le=122)
    pga_gain: int = Field(1, ge=1, le=255, description="programmable gain (one the bridge lists)")
    queue_s: float = Field(10.0, gt=0, description="packets kept for a slow reader, s of stream")
    flat_window_s: float = Field(0.1, gt=0, description="electrode-off: flat for this long, s")
    flat_counts: int = Field(2, ge=0, description="electrode-off: peak-to-peak at most this many counts")
    rail_fraction: float = Field(0.25, gt=0, le=1, description="saturated: this fraction of a packet on a rail")


class EMGSerial(BridgeStreamReader[EMGChunk], SensorBase[EMGChunk]):
    """EMG channels over a serial bridge.

    :param config: options (or pass them as keywords).
    :param port: a pyserial-compatible port object, unopened (default: one made from
        ``config.port`` with ``serial.serial_for_url``).
    :param clock: host clock for timestamps and timeouts.
    :param protocol: the bridge's message set (a subclass for other firmware).
    :param backend: label for ``info.backend``.
    :raises ConfigError: for a sample rate whose period is not a whole number of us, a
        packet too big for one frame, or a stream the baud rate cannot carry.
    """

    interface: ClassVar[str] = "EMGChannel"
    _unit = "samples"
    url_form: ClassVar[str] = url_form_of("emg+serial")
    description: ClassVar[str] = "serial ADC sEMG front end behind a handctl serial bridge"

    def __init__(self, config: EMGSerialConfig | None = None, *, port: SerialPort | None = None, clock: Clock | None = None,
                 protocol: EMGProtocol | None = None, backend: str = "emg+serial", **options: Any) -> None:
        super().__init__(clock=clock)
        self.config = c = config if config is not None else EMGSerialConfig(**options)
        self.protocol = protocol or EMGProtocol()
        period = 1e6 / c.sample_rate_hz
        if abs(period - round(period)) > 1e-6 or not (SAMPLE_PERIOD_US_RANGE[0] <= round(period) <= SAMPLE_PERIOD_US_RANGE[1]):
            raise ConfigError(f"sample_rate_hz={c.sample_rate_hz:g}: the bridge's sample period must be a whole number of "
                              "us in 250..1000 (e.g. 1000, 1250, 1600, 2000, 2500, 3125 or 4000 Hz)")
        self._cfg = EMGConfigure(round(period), c.samples_per_packet, c.pga_gain)
        if c.samples_per_packet * c.channels > MAX_SAMPLE_VALUES:
            raise ConfigError(f"{c.samples_per_packet} samples x {c.channels} channels do not fit one packet "
                              f"(at most {MAX_SAMPLE_VALUES} values)")
        wire_bytes = 10 + 2 * c.samples_per_packet * c.channels + 5 + 3 + 4 + 1
        need = c.sample_rate_hz / c.samples_per_packet * wire_bytes * 10
        if need > 0.9 * c.baud:
            raise ConfigError(f"{c.sample_rate_hz:g} Hz x {c.channels} channels needs about {need:,.0f} baud; "
                              f"baud={c.baud} is too slow (more samples_per_packet, or a faster link)")
        # packets that pile up for a slow reader come as one run, decoded in one pass
        self.link = BridgeLink.for_config(c, port, self.protocol, self.clock, backend=backend, url_form=self.url_form,
                                          run_types=frozenset({self.protocol.EMG_SAMPLES}))
        self._backend = backend
        self._layout = EMGLayout(channels=c.channels)
        self._queue: deque[EMGChunk] = deque(maxlen=max(1, int(c.queue_s * c.sample_rate_hz / c.samples_per_packet)))
        self.dropped_by_reader = 0
        self.samples_lost = 0
        self._next_sample: int | None = None
        self._configured = -1
        self._ticks: TickMapper | None = None
        self._electrode = ["ok"] * c.channels
        self._flat_run = [0] * c.channels  # samples each channel has been flat for
        self._faults: list[HandFault] = []
        self._info = self._make_info(None)

    @classmethod
    def from_url(cls, url: BackendURL, **kwargs: Any) -> EMGSerial:
        port = (url.host + url.path) if url.host else url.path
        fixed = {"port": port} if port else {}
        config = config_from_url(EMGSerialConfig, url, cls.url_form, **fixed)
        return cls(config, **kwargs)

    # -- capabilities ----------------------------------------------------------------------
    def _make_info(self, serial_number: str | None) -> DeviceInfo:
        lay, c = self._layout, self.config
        lsb = lay.volts_per_count(c.pga_gain)
        lo, hi = lay.count_range
        return DeviceInfo(
            interface="EMGChannel", backend=self._backend, model="serial ADC sEMG front end (handctl bridge)",
            channels=tuple(f"emg{i}" for i in range(lay.channels)), units="V", sample_rate_hz=c.sample_rate_hz,
            limits={"voltage_v": (lo * lsb, hi * lsb)}, serial_number=serial_number,
            extra={"gain": lay.front_end_gain * c.pga_gain, "front_end_gain": lay.front_end_gain, "pga_gain": c.pga_gain,
                   "adc_bits": lay.adc_bits, "volts_per_count": lsb, "samples_per_packet": c.samples_per_packet,
                   "protocol": self.protocol.NAME, "port": c.port},
        )

    def _adopt(self, layout_bytes: bytes) -> None:
        c = self.config
        try:
            layout = self.protocol.decode_layout(layout_bytes)
        except ProtocolError as exc:
            self.link.disconnect()
            raise DeviceError(f"{self._backend}: bad HELLO layout: {exc}") from exc
        problem = None
        if layout.channels != c.channels:
            problem = f"has {layout.channels} channels, the configuration expects {c.channels}"
        elif c.pga_gain not in layout.pga_gains:
            problem = f"offers PGA gains {list(layout.pga_gains)}, not pga_gain={c.pga_gain}"
        elif self._cfg.sample_period_us < layout.min_sample_period_us:
            problem = f"samples at most at {1e6 / layout.min_sample_period_us:g} Hz, not {c.sample_rate_hz:g} Hz"
        elif c.samples_per_packet > layout.max_samples_per_packet:
            problem = f"sends at most {layout.max_samples_per_packet} samples per packet, not {c.samples_per_packet}"
        if problem:
            self.link.disconnect()
            raise DeviceError(f"{self._backend}: the bridge {problem}")
        self._layout = layout

    def _configure(self) -> None:
        """CONFIGURE then START_STREAM (at open and after every reboot)."""
        generation = self.link.generation
        patience = self.config.connect_timeout_s
        ack = self.link.request(self.protocol.CONFIGURE, self.protocol.encode_configure(self._cfg), patience_s=patience)
        if ack.status is not AckStatus.OK:
            raise DeviceError(f"{self._backend}: the bridge refused {self._cfg} ({ack.status.name})")
        ack = self.link.request(self.protocol.START_STREAM, self.protocol.encode_start_stream(self._cfg.packet_period_us),
                                patience_s=patience)
        if ack.status is not AckStatus.OK:
            raise DeviceError(f"{self._backend}: the bridge refused to stream ({ack.status.name})")
        assert self.link.hello is not None
        self._ticks = TickMapper(self.link.hello.tick_hz)
        self.link.decoder.prepare_run(10 + 2 * self.config.samples_per_packet * self._layout.channels)
        self._next_sample = None
        self._configured = generation

    # -- reading -----------------------------------------------------------------------------
    def _read(self, timeout: float | None) -> EMGChunk:
        return self._read_queued(timeout)

    def _poll(self) -> EMGChunk | None:
        return self._poll_queued()

    def _ingest(self, frames: list[Any]) -> None:
        ticks = self._ticks
        if ticks is None or not frames:
            return
        lay, c = self._layout, self.config
        channels, spp = lay.channels, c.samples_per_packet
        size = 10 + 2 * spp * channels
        blob, arrivals = sample_payloads(frames, self.protocol.EMG_SAMPLES, size, self.link.counters)
        m = len(arrivals)
        if not m:
            return
        # headers with struct (a read usually brings one packet), counts with one numpy view
        heads = [_PACKET_HEAD.unpack_from(blob, k * size) for k in range(m)]
        counts = np.ndarray((m, spp, channels), _COUNTS_LE, blob, 10, (size, 2 * channels, 2))  # a view
        lo, hi = lay.count_range
        # each packet's per-channel extremes, the only statistics the checks below need: for
        # a packet or two, Python's max/min over the listed counts cost less than numpy's
        # reductions on arrays this small (integers: the same values either way)
        if counts.size <= 256:
            listed = counts.tolist()
            high = [[max(col) for col in zip(*packet)] for packet in listed]
            low = [[min(col) for col in zip(*packet)] for packet in listed]
        else:
            high, low = counts.max(axis=1).tolist(), counts.min(axis=1).tolist()
        good = [n == spp and not status & _RESERVED_STATUS for _, _, status, n in heads]
        if lay.adc_bits < 16:  # an i16 count is always inside a 16-bit ADC's range
            good = [g and min(low[k]) >= lo and max(high[k]) <= hi for k, g in enumerate(good)]
        if not all(good):
            self.link.counters.bad_payloads += good.count(False)
            keep = [k for k, g in enumerate(good) if g]
            heads, counts, arrivals = [heads[k] for k in keep], counts[keep], [arrivals[k] for k in keep]
            high, low = [high[k] for k in keep], [low[k] for k in keep]
            if not heads:
                return
        # map the tick of each packet's *last* sample (the earliest the packet can leave the
        # bridge, so the mapper's smallest-offset rule sees no buffering delay), then step
        # back to the first sample
        span_s = (spp - 1) / c.sample_rate_hz
        span_ticks = round(span_s * ticks.tick_hz)
        stamps = [t - span_s for t in ticks.to_host([(h[0] + span_ticks) % (1 << 32) for h in heads], arrivals)]
        volts = counts.astype(np.float64)  # exact, then one rounding per sample: np.multiply(..., dtype=float64)
        volts *= lay.volts_per_count(c.pga_gain)
        self._watch_electrodes(counts, high, low, [h[2] for h in heads], stamps)
        queue, rate = self._queue, c.sample_rate_hz
        for k, (_, first, _, _) in enumerate(heads):
            if self._next_sample is not None:
                self.samples_lost += (first - self._next_sample) % (1 << 32)
            self._next_sample = (first + spp) % (1 << 32)
            if len(queue) == queue.maxlen:
                self.dropped_by_reader += 1
            queue.append(EMGChunk(timestamp=stamps[k], samples_v=volts[k], sample_rate_hz=rate))

    def _watch_electrodes(self, counts: np.ndarray, high: list[list[int]], low: list[list[int]], statuses: list[int],
                          stamps: list[float]) -> None:
        """Electrode state of every channel after each of the packets ``counts`` (packets,
        n, channels), given each packet's per-channel ``high`` and ``low`` count, its status
        byte and first-sample time; a fault per change to a bad state."""
        c, lay = self.config, self._layout
        lo, hi = lay.count_range
        n = counts.shape[1]
        if max(map(max, high)) >= hi or min(map(min, low)) <= lo:  # something on a rail: count how much
            on_rail = np.maximum((counts >= hi).sum(axis=1), (counts <= lo).sum(axis=1)).tolist()
        else:
            on_rail = None
        flat_needed = max(1, int(c.flat_window_s * c.sample_rate_hz))
        rail_needed = max(1, c.rail_fraction * n)
        flat_counts = c.flat_counts
        flat_run, electrode = self._flat_run, self._electrode
        for k, status in enumerate(statuses):
            lead_off, clipped = status & _LEAD_OFF, status & _CLIPPED
            high_k, low_k = high[k], low[k]
            for ch in range(lay.channels):
                flat_run[ch] = flat_run[ch] + n if high_k[ch] - low_k[ch] <= flat_counts else 0
                rail = on_rail[k][ch] if on_rail is not None else 0
                if lead_off:
                    state = "lead_off"
                elif rail >= rail_needed or (clipped and rail):
                    state = "saturated"
                elif flat_run[ch] >= flat_needed:
                    state = "flat_line"
                else:
                    state = "ok"
                if state != electrode[ch]:
                    if state != "ok":
                        what = "electrode-off: flat line" if state == "flat_line" else (
                            "electrode-off: lead-off detector" if state == "lead_off" else "saturation")
                        self._faults.append(HandFault(FaultKind.SENSOR, stamps[k], None, f"{what} on emg{ch}"))
                    electrode[ch] = state

    # -- diagnostics -------------------------------------------------------------------------
    def electrode_status(self) -> dict[str, str]:
        """Per channel: ``"ok"``, ``"flat_line"``, ``"saturated"`` or ``"lead_off"`` (as of
        the newest packet read from the port)."""
        return {f"emg{i}": s for i, s in enumerate(self._electrode)}

    def take_faults(self) -> list[HandFault]:
        """Fault events (port lost, bridge rebooted, electrode off / saturated) since the previous call."""
        faults, self._faults = self.link.take_faults() + self._faults, []
        return sorted(faults, key=lambda f: f.timestamp)

    def link_stats(self) -> dict[str, Any]:
        """Frames, CRC errors, malformed pieces, sequence gaps, reconnects, samples lost
        (from the packets' sample index) and packets a slow reader lost."""
        return {**self.link.stats(), "samples_lost": self.samples_lost, "dropped_by_reader": self.dropped_by_reader}
