"""The FSR band driver's sample decoding as it was before this file was written (main at
f5ecc3b): the reference the driver's ``_ingest`` must equal bit for bit (blocks, stamps,
Vin, dropped and bad-payload counts), on any byte stream."""

from __future__ import annotations

from typing import Any

import numpy as np

from handctl.drivers.bridge.batch import FrameRun
from handctl.drivers.fsrband.driver import FSRBandSerial, _Run


class ReferenceFSRBandSerial(FSRBandSerial):
    """:class:`FSRBandSerial` with the sample decoding as it was."""

    def _ingest(self, frames: list[Any]) -> None:
        lay, ticks = self._layout, self._ticks
        if ticks is None:
            return
        bands, n = len(lay.sensors), lay.n_sensors
        size = 4 + 2 * bands + 2 * n
        samples, payloads, arrivals = self.protocol.SAMPLES, [], []
        for frame, arrived in frames:
            if frame.type != samples:
                continue
            if isinstance(frame, FrameRun):
                if frame.payload_size == size:
                    payloads.append(frame.payloads)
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
        tick, vin_mv, counts = self.protocol.decode_samples_batch(b"".join(payloads), lay)
        if counts.size and counts.max() >= 1 << lay.adc_bits:  # a count beyond the ADC's range: a bad payload
            good = counts.max(axis=1) < (1 << lay.adc_bits)
            self.link.counters.bad_payloads += int(np.count_nonzero(~good))
            tick, vin_mv, counts = tick[good], vin_mv[good], counts[good]
            arrivals = [a for a, g in zip(arrivals, good) if g]
            if not tick.size:
                return
        stamps = ticks.to_host_array(tick, np.asarray(arrivals))
        # a new run wherever Vin changes or a sample is missing (a tick step off the period)
        period = ticks.tick_hz / self._rate
        step = (tick[1:] - tick[:-1]) % (1 << 32)
        cut = (np.flatnonzero((np.abs(step - period) > period / 2) | (vin_mv[1:] != vin_mv[:-1]).any(axis=1)) + 1).tolist()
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
