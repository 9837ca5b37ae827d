"""``sim://emg``: fake surface EMG driven by the world's subject.

Two modes:

- ``mode=activation`` (default): each channel is amplitude-modulated Gaussian noise, the
  standard first-order model of surface EMG: ``x(t) = (noise_floor + gain *
  activation(t)) * n(t)`` with ``n`` white, unit variance, and the activation from the
  world subject's contractions.
- ``mode=bandpower``: the single-site sEMG of the band-power cursor (seed 002). A seeded
  :class:`BandPowerSubject` whose commanded 2-D intent sets the power in 80-100 Hz and
  130-150 Hz (band-limited noise, not sinusoids), over broadband EMG that leaks into both
  bands, amplifier noise, mains hum at 60 Hz (or 50 Hz) with harmonics, a slow fatigue
  drift, and electrode-off (flat line) and saturation faults. Channel 0 is the site; any
  further channel carries only noise and hum.

Samples arrive in blocks of ``block_samples`` (as from a serial ADC or an LSL chunk);
block k depends only on the seed, k and (in band-power mode) the intent commanded before
the block's samples were taken.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field
from scipy import signal

from ...clock import Clock
from ...errors import ConfigError, DeviceTimeoutError
from ...lifecycle import SensorBase
from ...registry import url_form_of
from ...triggers.sosstream import SOSStream
from ...types import DeviceInfo, EMGChunk
from ..world import SimWorld, wait_until
from .base import CounterStreams, SimBackend, SimConfig

__all__ = ["SimEMG", "SimEMGConfig", "BandPowerSubject", "EQUATION_1"]

#: Equation 1 of seed 002: (x, y) = M @ (P1/g1, P2/g2)
EQUATION_1 = np.array([[1.75, -0.75], [-0.75, 1.75]])
_NOISE_BLOCK = 256  # white noise is drawn per block of this many samples: counter k -> block k
_BLOCKS_AHEAD = 16  # band-power noise is made this many blocks at a time (4 s at 1 kHz)


class BandPowerSubject:
    """A seeded subject producing one differential sEMG signal whose 80-100 Hz and
    130-150 Hz powers follow a commanded intent.

    The intent is given either as relative band powers ``(p1, p2)`` (1 = the subject's
    comfortable maximum in that band) with :meth:`set_powers`, or as the cursor point the
    subject aims at in calibrated Equation-1 units with :meth:`set_intent` (the subject
    inverts Equation 1). Each band's signal is unit white noise through a band-pass
    (order 2 Butterworth, 78-102 Hz and 128-152 Hz: the muscle's emission is not the DSP's
    filter) scaled by ``band_v * sqrt(p)``, times a per-subject factor per band (seeded,
    0.7-1.4: what gain calibration exists for) and a fatigue factor
    ``1 - fatigue_depth * (1 - exp(-t / fatigue_tau_s))``. Broadband EMG (20-450 Hz) whose
    RMS grows with the total effort leaks into both bands. Amplitudes follow the intent
    with a first-order muscle lag ``tau_s``.

    Samples are generated strictly in order (:meth:`generate`); an intent set at time t
    applies to the samples taken at or after t.

    :param key: the subject's random stream key. :param sample_rate_hz: sampling rate.
    :param mains_hz: 60 or 50. :param hum_v: peak volts of the mains fundamental and each
        harmonic, in order (60, 120, 180, 240 Hz by default).
    :param band_v: RMS of a band's component at p = 1, V. :param rest_power: relative
        power of each band at rest (tonic activity; never zero, as the seed notes).
    :param broadband_v: RMS of the broadband EMG at full effort, V.
    :param baseline_noise_v: RMS of the amplifier and electrode noise, V.
    :param range_v: the front end's input range (+-), V; a sample beyond it clips.
    """

    def __init__(self, key: int, sample_rate_hz: float, *, channels: int = 1, mains_hz: float = 60.0,
                 hum_v: tuple[float, ...] = (40e-6, 12e-6, 6e-6, 3e-6), band_v: float = 20e-6,
                 rest_power: float = 0.05, broadband_v: float = 8e-6, baseline_noise_v: float = 1.5e-6,
                 fatigue_depth: float = 0.25, fatigue_tau_s: float = 1800.0, tau_s: float = 0.08,
                 range_v: float = 8e-3) -> None:
        if sample_rate_hz < 400:
            raise ConfigError(f"the band-power subject needs sample_rate_hz >= 400 (bands up to 152 Hz), got {sample_rate_hz}")
        self.fs = float(sample_rate_hz)
        self.channels = channels
        self.mains_hz, self.hum_v = float(mains_hz), tuple(hum_v)
        self.band_v, self.rest_power, self.broadband_v = band_v, rest_power, broadband_v
        self.baseline_noise_v, self.range_v = baseline_noise_v, range_v
        self.fatigue_depth, self.fatigue_tau_s, self.tau_s = fatigue_depth, fatigue_tau_s, tau_s
        rng = np.random.default_rng(key)
        self.band_scale = rng.uniform(0.7, 1.4, 2)
        self._hum_phase = rng.uniform(0, 2 * math.pi, len(self.hum_v))
        self._key = int(rng.integers(2**63))
        nyq = self.fs / 2
        self._sos = [signal.butter(2, [78.0, 102.0], "bandpass", fs=self.fs, output="sos"),
                     signal.butter(2, [128.0, 152.0], "bandpass", fs=self.fs, output="sos"),
                     signal.butter(2, [20.0, min(450.0, 0.45 * self.fs)], "bandpass", fs=self.fs, output="sos")]
        assert nyq > 152
        self._filters = [SOSStream(s) for s in self._sos]
        self._lag_state = np.array([rest_power, rest_power])
        self._schedule: list[tuple[int, float, float]] = [(0, rest_power, rest_power)]
        self._faults: list[tuple[int, str | None]] = [(0, None)]
        # columns: band 1, band 2, broadband, channels' white noise, mains hum, fatigue factor
        self._buffer = np.zeros((0, 5 + channels))
        self._buffer_pos = 0  # samples of _buffer already handed out
        self._next_block = 0
        self._hum_w = [2 * math.pi * h * self.mains_hz for h in range(1, len(self.hum_v) + 1)]
        self.sample_index = 0

    # -- commands ------------------------------------------------------------------------
    def set_powers(self, t: float, p1: float, p2: float) -> None:
        """From time ``t`` (s since the stream began) the subject aims at relative band
        powers ``p1, p2`` (>= 0; 1 = comfortable maximum; clipped to [0, 1.5])."""
        k = max(self.sample_index, math.ceil(t * self.fs - 1e-9))
        p = np.clip([p1, p2], 0.0, 1.5)
        self._schedule = [e for e in self._schedule if e[0] < k] + [(k, float(p[0]), float(p[1]))]

    def set_intent(self, t: float, x: float, y: float) -> None:
        """From time ``t`` the subject aims at cursor point ``(x, y)`` in calibrated
        Equation-1 units (it inverts Equation 1; rest sits at about ``rest_power``)."""
        p = np.linalg.solve(EQUATION_1, [x, y])
        self.set_powers(t, max(float(p[0]), self.rest_power), max(float(p[1]), self.rest_power))

    def set_fault(self, t: float, fault: Literal["electrode_off", "saturation"] | None) -> None:
        """From time ``t``: a lifted electrode (flat line), a saturated front end (a
        large offset clipped at ``range_v``), or none."""
        k = max(self.sample_index, math.ceil(t * self.fs - 1e-9))
        self._faults = [e for e in self._faults if e[0] < k] + [(k, fault)]

    # -- samples -------------------------------------------------------------------------
    def generate(self, n: int) -> NDArray[np.float64]:
        """The next ``n`` samples, (n, channels) V at the electrode."""
        have = self._buffer.shape[0] - self._buffer_pos
        if have < n:
            # noise for many blocks at once (block b still depends only on the seed and b,
            # and the filters' state runs on across blocks as it did block by block)
            count = max(_BLOCKS_AHEAD, -(-(n - have) // _NOISE_BLOCK))
            fresh = self._make_blocks(self._next_block, count)
            self._next_block += count
            self._buffer = np.concatenate([self._buffer[self._buffer_pos:], fresh])
            self._buffer_pos = 0
        out = self._buffer[self._buffer_pos:self._buffer_pos + n]
        self._buffer_pos += n
        start = self.sample_index
        self.sample_index += n
        samples = self._apply(out, start)
        self._schedule = _prune(self._schedule, self.sample_index)
        self._faults = _prune(self._faults, self.sample_index)
        return samples

    def _make_blocks(self, first: int, count: int) -> NDArray[np.float64]:
        """Blocks ``first .. first + count - 1``: filtered noise, white noise, and the
        mains hum and fatigue factor of their samples (functions of the sample index
        alone), (count * 256, 5 + channels)."""
        # one independent stream per block (SeedSequence): Philox streams at consecutive
        # counters (counter_rng) overlap, shifted by four values, which would repeat the noise
        white = np.concatenate([
            np.random.default_rng(np.random.SeedSequence([self._key, b])).standard_normal((_NOISE_BLOCK, 3 + self.channels))
            for b in range(first, first + count)])
        out = np.empty((white.shape[0], white.shape[1] + 2))
        for i, filt in enumerate(self._filters):
            out[:, i] = filt.filter_rows(np.ascontiguousarray(white[:, i])[None, :])[0]
        # unit RMS after filtering: the band-pass keeps 2 * bandwidth / fs of white power
        out[:, 0] /= math.sqrt(2 * 24.0 / self.fs)
        out[:, 1] /= math.sqrt(2 * 24.0 / self.fs)
        out[:, 2] /= math.sqrt(2 * (min(450.0, 0.45 * self.fs) - 20.0) / self.fs)
        out[:, 3:-2] = white[:, 3:]
        t = (first * _NOISE_BLOCK + np.arange(white.shape[0])) / self.fs
        hum = np.zeros(t.size)
        for h, (peak, phase, w) in enumerate(zip(self.hum_v, self._hum_phase, self._hum_w), start=1):
            if h * self.mains_hz < self.fs / 2:
                hum += peak * np.sin(w * t + phase)  # w = 2 pi h mains_hz, the same product
        out[:, -2] = hum
        out[:, -1] = 1.0 - self.fatigue_depth * (1.0 - np.exp(-t / self.fatigue_tau_s))
        return out

    def _apply(self, parts: NDArray[np.float64], start: int) -> NDArray[np.float64]:
        n = parts.shape[0]
        idx = start + np.arange(n)
        if len(self._schedule) == 1:  # one intent in force (the usual case): no search
            targets = np.tile(np.array([self._schedule[0][1:]]), (n, 1))
        else:
            keys = np.array([e[0] for e in self._schedule])
            targets = np.array([[e[1], e[2]] for e in self._schedule])[np.searchsorted(keys, idx, side="right") - 1]
        # first-order muscle lag, exact per sample (lfilter with carried state)
        a = math.exp(-1.0 / (self.tau_s * self.fs))
        if n == 0:
            return np.zeros((0, self.channels))
        power, _ = signal.lfilter([1 - a], [1, -a], targets, axis=0, zi=(a * self._lag_state)[None, :])
        self._lag_state = power[-1].copy()
        fatigue = parts[:, -1]
        amp = self.band_v * np.sqrt(np.maximum(power, 0.0)) * self.band_scale * fatigue[:, None]
        effort = np.clip(power.sum(axis=1) / 2, 0, None)
        site = (amp[:, 0] * parts[:, 0] + amp[:, 1] * parts[:, 1]
                + self.broadband_v * np.sqrt(effort) * fatigue * parts[:, 2])
        out = self.baseline_noise_v * parts[:, 3:-2] + parts[:, -2:-1]  # + the mains hum
        out[:, 0] += site
        if all(kind is None for _, kind in self._faults):
            return np.asarray(np.clip(out, -self.range_v, self.range_v))
        fkeys = np.array([e[0] for e in self._faults])
        fault_at = np.searchsorted(fkeys, idx, side="right") - 1
        for i, (_, kind) in enumerate(self._faults):
            rows = fault_at == i
            if kind == "electrode_off" and rows.any():
                out[rows, 0] = 0.4e-3  # the input held at a bias level: flat
            elif kind == "saturation" and rows.any():
                out[rows, 0] += 25e-3  # electrode offset far beyond the front end's range
        return np.asarray(np.clip(out, -self.range_v, self.range_v))


def _prune(entries: list[Any], index: int) -> list[Any]:
    """Drop schedule entries superseded before sample ``index`` (keep the one in force)."""
    keep = 0
    for i, e in enumerate(entries):
        if e[0] <= index:
            keep = i
    return entries[keep:]


class SimEMGConfig(SimConfig):
    channels: int = Field(1, ge=1, le=64, description="number of electrodes")
    sample_rate_hz: float = Field(1000.0, gt=0, le=20000)
    block_samples: int = Field(20, ge=1, le=10000, description="samples per delivered block")
    noise_floor_v: float = Field(5e-6, ge=0, description="RMS at rest, V")
    gain_v: float = Field(5e-4, ge=0, description="RMS at full contraction, V")
    mode: Literal["activation", "bandpower"] = Field("activation", description="subject model")
    mains_hz: float = Field(60.0, description="band-power mode: mains frequency, 50 or 60 Hz")
    electrode_off_at_s: float = Field(math.inf, ge=0, description="band-power mode: electrode lifts at, s")
    electrode_off_for_s: float = Field(0.0, ge=0, description="... for, s")
    saturate_at_s: float = Field(math.inf, ge=0, description="band-power mode: front end saturates at, s")
    saturate_for_s: float = Field(0.0, ge=0, description="... for, s")


class SimEMG(SimBackend, SensorBase[EMGChunk]):
    """Fake EMG; ``read()`` returns every complete block since the last read.

    In band-power mode :attr:`subject` is the :class:`BandPowerSubject` to steer (it is
    also published as ``world.extensions["emg_band_subject"]``).
    """

    interface: ClassVar[str] = "EMGChannel"
    url_form: ClassVar[str] = url_form_of("sim://emg")
    description: ClassVar[str] = "fake surface EMG"
    Config = SimEMGConfig

    def __init__(self, config: SimEMGConfig | None = None, *, world: SimWorld | None = None,
                 clock: Clock | None = None, **options: Any) -> None:
        self.config = config if config is not None else SimEMGConfig(**options)
        self.world = self._world(self.config, world, clock)
        super().__init__(clock=self.world.clock)
        c = self.config
        if c.mode == "bandpower" and c.mains_hz not in (50.0, 60.0):
            raise ConfigError(f"mains_hz must be 50 or 60, got {c.mains_hz}")
        self._info = DeviceInfo(
            interface="EMGChannel", backend="sim://emg", model="simulated sEMG",
            channels=tuple(f"emg{i}" for i in range(c.channels)), units="V", sample_rate_hz=c.sample_rate_hz,
            extra={"block_samples": c.block_samples, **({"mode": c.mode} if c.mode != "activation" else {})},
        )
        self._key = int(self.world.rng(f"sim://emg/{c.seed}").integers(2**63))
        # Each channel sees the activation with its own fixed weight.
        self._weights = 0.6 + 0.4 * self.world.rng(f"sim://emg/{c.seed}/weights").random(c.channels)
        self._noise = CounterStreams(self._key)  # block k's noise: counter_rng(key, k)
        self._offsets = np.arange(c.block_samples)
        self.subject: BandPowerSubject | None = None

    def _open(self) -> None:
        self._t0 = self.clock.now()
        self._blocks_done = 0
        c = self.config
        if c.mode == "bandpower":
            key = int(self.world.rng(f"sim://emg/{c.seed}/bandpower").integers(2**63))
            self.subject = BandPowerSubject(key, c.sample_rate_hz, channels=c.channels, mains_hz=c.mains_hz)
            for at, span, kind in ((c.electrode_off_at_s, c.electrode_off_for_s, "electrode_off"),
                                   (c.saturate_at_s, c.saturate_for_s, "saturation")):
                if math.isfinite(at):
                    self.subject.set_fault(at, kind)  # type: ignore[arg-type]
                    self.subject.set_fault(at + span, None)
            self.world.extensions["emg_band_subject"] = self.subject

    def command_intent(self, x: float, y: float) -> None:
        """Band-power mode: from now the subject aims at cursor point ``(x, y)``
        (calibrated Equation-1 units). :raises ConfigError: in activation mode or closed."""
        self._band_subject().set_intent(self.clock.now() - self._t0, x, y)

    def command_powers(self, p1: float, p2: float) -> None:
        """Band-power mode: from now the subject holds relative band powers ``p1, p2``."""
        self._band_subject().set_powers(self.clock.now() - self._t0, p1, p2)

    def command_fault(self, fault: Literal["electrode_off", "saturation"] | None) -> None:
        """Band-power mode: from now the electrode is lifted, the front end saturated, or fine."""
        self._band_subject().set_fault(self.clock.now() - self._t0, fault)

    def _band_subject(self) -> BandPowerSubject:
        if self.subject is None:
            raise ConfigError("this sim://emg is not an open band-power fake; open sim://emg?mode=bandpower")
        return self.subject

    def _block_end(self, k: int) -> float:
        return self._t0 + (k + 1) * self.config.block_samples / self.config.sample_rate_hz

    def _read(self, timeout: float | None) -> EMGChunk:
        c = self.config
        now = self.clock.now()
        ready = int((now - self._t0) * c.sample_rate_hz / c.block_samples + 1e-9)
        if ready <= self._blocks_done:
            due = self._block_end(self._blocks_done)
            if timeout is not None and due - now > timeout + 1e-9:
                wait_until(self.clock, now + timeout)
                raise DeviceTimeoutError(f"sim://emg: no samples within {timeout:g} s")
            wait_until(self.clock, due)
            ready = self._blocks_done + 1
        blocks = [self._block(k) for k in range(self._blocks_done, ready)]
        first = self._t0 + self._blocks_done * c.block_samples / c.sample_rate_hz
        self._blocks_done = ready
        samples = blocks[0] if len(blocks) == 1 else np.concatenate(blocks, axis=0)  # EMGChunk copies it
        return EMGChunk(timestamp=first, samples_v=samples, sample_rate_hz=c.sample_rate_hz)

    def _block(self, k: int) -> np.ndarray:
        c = self.config
        n = c.block_samples
        if self.subject is not None:
            return self.subject.generate(n)
        t = self._t0 + (k * n + self._offsets) / c.sample_rate_hz
        amplitude = c.noise_floor_v + c.gain_v * self.world.subject.activation(t)
        noise = self._noise.at(k).standard_normal((n, c.channels))
        return noise * amplitude[:, None] * self._weights[None, :]
