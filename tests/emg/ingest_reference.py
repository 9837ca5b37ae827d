"""The EMG driver's packet decoding before the single-packet fast path: the reference the
driver's ``_ingest`` / ``_watch_electrodes`` must equal bit for bit (chunks, stamps,
electrode states, faults and counters), on any byte stream."""

from __future__ import annotations

import struct
from typing import Any

import numpy as np

from handctl.drivers.bridge.batch import FrameRun
from handctl.drivers.emg.codec import EMGStatus
from handctl.drivers.emg.driver import EMGSerial
from handctl.types import EMGChunk, FaultKind, HandFault

_PACKET_HEAD = struct.Struct("<IIBB")
_COUNTS_LE = np.dtype("<i2")
_LEAD_OFF, _CLIPPED = int(EMGStatus.LEAD_OFF), int(EMGStatus.CLIPPED)
_RESERVED_STATUS = 0xFF & ~(_CLIPPED | _LEAD_OFF)


class ReferenceEMGSerial(EMGSerial):
    """:class:`EMGSerial` with the packet decoding as it was (numpy for every packet)."""

    def _ingest(self, frames: list[Any]) -> None:
        ticks = self._ticks
        if ticks is None or not frames:
            return
        lay, c = self._layout, self.config
        channels, spp = lay.channels, c.samples_per_packet
        size = 10 + 2 * spp * channels
        kind = self.protocol.EMG_SAMPLES
        payloads, arrivals = [], []
        for frame, arrived in frames:
            if frame.type != kind:
                continue
            if isinstance(frame, FrameRun):
                if frame.payload_size == size:
                    payloads += [frame.payload(i) for i in range(len(frame))]
                    arrivals += [arrived] * len(frame)
                else:
                    self.link.counters.bad_payloads += len(frame)
            elif len(frame.payload) == size:
                payloads.append(frame.payload)
                arrivals.append(arrived)
            else:
                self.link.counters.bad_payloads += 1
        if not payloads:
            return
        # headers with struct (a read usually brings one packet), counts with one numpy view
        heads = [_PACKET_HEAD.unpack_from(p) for p in payloads]
        counts = np.frombuffer(b"".join(payloads) if len(payloads) > 1 else payloads[0], _COUNTS_LE,
                               count=len(payloads) * (size // 2)).reshape(len(payloads), size // 2)[:, 5:]
        counts = counts.reshape(len(payloads), spp, channels)
        lo, hi = lay.count_range
        good = [n == spp and not status & _RESERVED_STATUS for _, _, status, n in heads]
        if lay.adc_bits < 16:  # an i16 count is always inside a 16-bit ADC's range
            low, high = counts.min(axis=(1, 2)).tolist(), counts.max(axis=(1, 2)).tolist()
            good = [g and low[k] >= lo and high[k] <= hi for k, g in enumerate(good)]
        if not all(good):
            self.link.counters.bad_payloads += good.count(False)
            keep = [k for k, g in enumerate(good) if g]
            heads, counts, arrivals = [heads[k] for k in keep], counts[keep], [arrivals[k] for k in keep]
            if not heads:
                return
        # map the tick of each packet's *last* sample (the earliest the packet can leave the
        # bridge, so the mapper's smallest-offset rule sees no buffering delay), then step
        # back to the first sample
        span_s = (spp - 1) / c.sample_rate_hz
        span_ticks = round(span_s * ticks.tick_hz)
        stamps = [t - span_s for t in ticks.to_host([(h[0] + span_ticks) % (1 << 32) for h in heads], arrivals)]
        volts = counts.astype(np.float64) * lay.volts_per_count(c.pga_gain)
        self._watch_electrodes(counts, [h[2] for h in heads], stamps)
        queue, rate = self._queue, c.sample_rate_hz
        for k, (_, first, _, _) in enumerate(heads):
            if self._next_sample is not None:
                self.samples_lost += (first - self._next_sample) % (1 << 32)
            self._next_sample = (first + spp) % (1 << 32)
            if len(queue) == queue.maxlen:
                self.dropped_by_reader += 1
            queue.append(EMGChunk(timestamp=stamps[k], samples_v=volts[k], sample_rate_hz=rate))

    def _watch_electrodes(self, counts: np.ndarray, statuses: list[int], stamps: list[float]) -> None:
        """Electrode state of every channel after each of the packets ``counts`` (packets,
        n, channels) with their status bytes and first-sample times; a fault per change to
        a bad state. The per-packet numbers are computed for all packets at once."""
        c, lay = self.config, self._layout
        lo, hi = lay.count_range
        n = counts.shape[1]
        high, low = counts.max(axis=1), counts.min(axis=1)
        ptp = (high.astype(np.int64) - low).tolist()
        if high.max() >= hi or low.min() <= lo:  # something on a rail: count how much
            on_rail = np.maximum((counts >= hi).sum(axis=1), (counts <= lo).sum(axis=1)).tolist()
        else:
            on_rail = [[0] * lay.channels] * len(statuses)
        flat_needed = max(1, int(c.flat_window_s * c.sample_rate_hz))
        rail_needed = max(1, c.rail_fraction * n)
        flat_run = self._flat_run
        for k, status in enumerate(statuses):
            lead_off, clipped = status & _LEAD_OFF, status & _CLIPPED
            for ch in range(lay.channels):
                flat_run[ch] = flat_run[ch] + n if ptp[k][ch] <= c.flat_counts else 0
                rail = on_rail[k][ch]
                if lead_off:
                    state = "lead_off"
                elif rail >= rail_needed or (clipped and rail):
                    state = "saturated"
                elif flat_run[ch] >= flat_needed:
                    state = "flat_line"
                else:
                    state = "ok"
                if state != self._electrode[ch]:
                    if state != "ok":
                        what = "electrode-off: flat line" if state == "flat_line" else (
                            "electrode-off: lead-off detector" if state == "lead_off" else "saturation")
                        self._faults.append(HandFault(FaultKind.SENSOR, stamps[k], None, f"{what} on emg{ch}"))
                    self._electrode[ch] = state

