"""``sim://fsr``: fake force-myography bands on the world's simulated forearm.

Two bands as in the SEM Glove study: SBe (8 sensors near the elbow) and SBw (4 near the
wrist). The muscle-contraction-induced force on every sensor comes from the
:class:`~handctl.sim.forearm.Forearm` in ``world.extensions["forearm"]`` (one with a seeded
subject and a default routine of rests, open/close cycles and grasps is attached when the
world has none). Per-sample sensor noise is added, an FSR-402 curve turns force into
resistance, and the non-inverting amplifier gives ``Vout = (1 + Rref / Rfsr) * Vin``
(Rref = 100 kOhm) plus a few mV of electrical noise, clipped and quantised by the 12-bit
ADC (:mod:`handctl.sim.fsr_physics`). ``set_excitation`` changes a band's Vin from the next
sample on, so calibration works through the interface exactly as on the bench.

Delivery is in blocks (:class:`~handctl.types.FSRFrame`), as from the serial bridge:
``read()`` returns every sample taken since the previous read, in whole native blocks of
``block_samples`` (default 10, i.e. 10 ms at 1 kHz; a block is ready when its last sample
is taken), waiting for the next block when none is complete. A block never spans a change
of Vin: ``set_excitation`` applies from the first sample taken after the call, and a read
whose samples straddle that instant returns the part before it (the rest comes with the
next read, at once). Sample ``k`` (k >= 1; ``k = 0`` is the instant of ``open()``) is at
``t_open + k / sample_rate_hz``, whatever the block size.

Noise is computed in blocks of 100 samples that depend only on the block number (made ten
at a time, each from its own counter, with the forearm's force for the ten), so what a
sample reads never depends on how (or whether) earlier samples were read, nor on
``block_samples``: the concatenated blocks are the same numbers for any block size. A simulation may change the
block size between reads (:meth:`SimFSRBand.set_block_samples`); the next block is counted
from the first sample not yet delivered.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from ...clock import Clock
from ...errors import CommandRangeError, ConfigError, DeviceTimeoutError
from ...lifecycle import SensorBase
from ...registry import url_form_of
from ...types import DeviceInfo, FSRFrame
from ..forearm import OBJECTS, Forearm, ForearmSubject, TaskScript, attach, forearm_of
from ..fsr_physics import Amplifier, fsr402_resistance_ohm
from ..world import SimWorld, wait_until
from .base import CounterStreams, SimBackend, SimConfig

__all__ = ["SimFSRBand", "SimFSRConfig", "default_forearm"]

_AMP = Amplifier()
ADC_FULL_SCALE_V = _AMP.full_scale_v
_BLOCK = 100
_SPAN = 10  # noise blocks made at once: the forearm's force is computed for 1 s of samples per call
_EPS = 1e-9  # guards the floor() when the clock sits exactly on a sample instant
_LSB_V = _AMP.lsb_v


def _frame(timestamp: float, voltage_v: NDArray[np.float64], excitation_v: NDArray[np.float64],
           sample_rate_hz: float) -> FSRFrame:
    """An :class:`FSRFrame` of arrays the fake made read-only and never changes, without
    ``__post_init__``'s copies and checks (one frame per read: at one-sample blocks this
    is most of a read's cost). The fields are what ``FSRFrame(...)`` would hold."""
    frame = object.__new__(FSRFrame)
    frame.__dict__.update(timestamp=timestamp, voltage_v=voltage_v, excitation_v=excitation_v,
                          sample_rate_hz=sample_rate_hz)
    return frame


class SimFSRConfig(SimConfig):
    sample_rate_hz: float = Field(1000.0, gt=0, le=10000)
    elbow_sensors: int = Field(8, ge=1, le=32, description="sensors on band SBe")
    wrist_sensors: int = Field(4, ge=1, le=32, description="sensors on band SBw")
    excitation_v: float = Field(0.05, gt=0, le=ADC_FULL_SCALE_V, description="power-on Vin of both bands, V")
    sensor_noise_n: float = Field(0.01, ge=0, description="per-sample force noise of each FSR, N (RMS)")
    electrical_noise_v: float = Field(0.003, ge=0, description="amplifier/ADC input noise, V (RMS)")
    block_samples: int = Field(10, ge=1, le=10000, description="samples per native block (read() returns whole blocks)")


def default_forearm(world: SimWorld, n_elbow: int = 8, n_wrist: int = 4) -> Forearm:
    """A seeded subject doing 10 minutes of rest, open/close cycles and grasps of objects A-C."""
    subject = ForearmSubject.draw(world.rng("forearm/subject"), name="default")
    rng = world.rng("forearm/script")
    script = TaskScript(start_s=world.now())
    script.cue("rest", 5.0, subject)
    while script.end_s < world.now() + 600.0:
        script.cue("open", 2.0, subject, tone=1.4)
        script.open_close_trials(3, subject, rng)
        for name in ("A", "B", "C"):

            script.grasp_trials(OBJECTS[name], 2, subject, rng)
    return Forearm(subject, script, world.rng("forearm/donning"), n_elbow=n_elbow, n_wrist=n_wrist)


class SimFSRBand(SimBackend, SensorBase[FSRFrame]):
    """Fake SBe + SBw bands; ``read()`` returns the blocks since the last read,
    ``set_excitation("SBe", volts)`` sets a band's Vin."""

    interface: ClassVar[str] = "FSRBand"
    url_form: ClassVar[str] = url_form_of("sim://fsr")
    description: ClassVar[str] = "fake FSR bands on a simulated forearm"
    Config = SimFSRConfig

    def __init__(self, config: SimFSRConfig | None = None, *, world: SimWorld | None = None,
                 clock: Clock | None = None, **options: Any) -> None:
        self.config = config if config is not None else SimFSRConfig(**options)
        self.world = self._world(self.config, world, clock)
        super().__init__(clock=self.world.clock)
        c = self.config
        names = tuple(f"SBe{i}" for i in range(c.elbow_sensors)) + tuple(f"SBw{i}" for i in range(c.wrist_sensors))
        self._band_of = np.array([0] * c.elbow_sensors + [1] * c.wrist_sensors)
        self._info = DeviceInfo(
            interface="FSRBand", backend="sim://fsr", model="simulated FSR-402 bands",
            channels=names, units="V", sample_rate_hz=c.sample_rate_hz,
            limits={"excitation_v": (0.0, ADC_FULL_SCALE_V), "voltage_v": (0.0, ADC_FULL_SCALE_V)},
            extra={"bands": ("SBe", "SBw"), "band_of_channel": tuple(int(b) for b in self._band_of),
                   "r_ref_ohm": _AMP.r_ref_ohm, "adc_bits": _AMP.bits, "block_samples": c.block_samples},
        )
        self.period_s = 1.0 / c.sample_rate_hz
        self._key = int(self.world.rng(f"sim://fsr/{c.seed}").integers(2**63))
        self._streams = CounterStreams(self._key)  # noise block b: counter_rng(key, b)'s draws
        self._vin = np.array([c.excitation_v, c.excitation_v])
        self._cache_block = -1
        self._cache: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        # ADC volts of one 100-sample block at one Vin (read-only; frames hold views of it)
        self._volts_key: tuple[int, NDArray[np.float64] | None] = (-1, None)
        self._volts: NDArray[np.float64] = np.zeros((0, 0))
        self._per = c.block_samples
        # Vin history: (first sample index it applies to, Vin per channel), oldest first
        self._vin_from: list[tuple[int, NDArray[np.float64]]] = []

    @property
    def forearm(self) -> Forearm:
        """The forearm this band sits on (attached to the world on first use)."""
        fa = forearm_of(self.world)
        c = self.config
        if fa is None:
            fa = attach(self.world, default_forearm(self.world, c.elbow_sensors, c.wrist_sensors))
        if (fa.n_elbow, fa.n_wrist) != (c.elbow_sensors, c.wrist_sensors):
            raise ConfigError(f"sim://fsr has {c.elbow_sensors}+{c.wrist_sensors} sensors but the world's forearm "
                              f"wears {fa.n_elbow}+{fa.n_wrist}; pass elbow_sensors/wrist_sensors to match")
        return fa

    def _open(self) -> None:
        self._t0 = self.clock.now()
        self._next_k = 1  # the first sample read() delivers
        self.forearm  # noqa: B018 - attach (or check) the forearm now, not mid-session
        self._cache_block = -1
        self._volts_key = (-1, None)
        self._vin_from = [(0, self._frozen_vin())]

    def _frozen_vin(self) -> NDArray[np.float64]:
        vin = self._vin[self._band_of].copy()
        vin.flags.writeable = False  # frames hold it as their excitation_v
        return vin

    @property
    def block_samples(self) -> int:
        """Samples per native block now (``read()`` returns whole blocks of this many)."""
        return self._per

    def set_block_samples(self, n: int) -> None:
        """Deliver blocks of ``n`` samples from the next read on, counted from the first
        sample not yet delivered (a simulation's knob: the samples themselves do not change).

        :raises ConfigError: ``n`` outside 1..10000.
        """
        if not (isinstance(n, int) and 1 <= n <= 10000):
            raise ConfigError(f"block_samples must be an integer in 1..10000, got {n!r}")
        self._per = n
        self._info = replace(self._info, extra={**self._info.extra, "block_samples": n})

    def set_excitation(self, band: str, volts: float) -> None:
        self._require_open()
        bands = self._info.extra["bands"]
        if band not in bands:
            raise CommandRangeError(f"unknown band {band!r}; bands are {list(bands)}")
        lo, hi = self._info.limit("excitation_v")
        v = float(volts)
        if not (lo < v <= hi):
            raise CommandRangeError(f"excitation {volts!r} V is outside ({lo}, {hi}] V")
        self._vin[bands.index(band)] = v
        # samples already taken keep the old Vin; the next one is taken at the new Vin
        taken = int((self.clock.now() - self._t0) / self.period_s + _EPS)
        first = max(taken + 1, self._next_k)
        self._vin_from = [e for e in self._vin_from if e[0] < first]
        self._vin_from.append((first, self._frozen_vin()))

    @property
    def excitation_v(self) -> dict[str, float]:
        """Current Vin per band, V."""
        return {b: float(v) for b, v in zip(self._info.extra["bands"], self._vin)}

    def _span(self, first: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(amplifier gain 1 + Rref / Rfsr, electrical noise V) of the _SPAN noise blocks from
        block ``first``: samples ``first*100 ..``. Every operation is element by element (the
        force's two small matrix products give each row the same bits whatever the rows
        around it, checked by the fake's hash), so a sample's numbers do not depend on the span."""
        if first != self._cache_block or self._cache is None:
            c = self.config
            k = first * _BLOCK + np.arange(_SPAN * _BLOCK)
            t = self._t0 + k * self.period_s
            n = len(self._band_of)
            sensor, electrical = np.empty((_SPAN * _BLOCK, n)), np.empty((_SPAN * _BLOCK, n))
            for j in range(_SPAN):  # each noise block from its own counter, in the order one block drew them
                rng = self._streams.at(first + j)
                sensor[j * _BLOCK:(j + 1) * _BLOCK] = rng.normal(0.0, c.sensor_noise_n, (_BLOCK, n))
                electrical[j * _BLOCK:(j + 1) * _BLOCK] = rng.normal(0.0, c.electrical_noise_v, (_BLOCK, n))
            force = np.maximum(self.forearm.force_n(t) + sensor, 0.0)
            gain = 1.0 + _AMP.r_ref_ohm / fsr402_resistance_ohm(force)  # Eq. 1 without Vin
            self._cache = (gain, electrical)
            self._cache_block = first
        return self._cache

    def _read(self, timeout: float | None) -> FSRFrame:
        per, period = self._per, self.period_s
        now = self.clock.now()
        first = self._next_k
        taken = int((now - self._t0) / period + _EPS)
        ready = (taken - first + 1) // per  # whole native blocks complete
        if ready < 1:
            due = self._t0 + (first + per - 1) * period
            if timeout is not None and due - now > timeout + _EPS:
                wait_until(self.clock, now + timeout)
                raise DeviceTimeoutError(f"sim://fsr: no block within {timeout:g} s (next one due in {due - now:.4f} s)")
            wait_until(self.clock, due)
            ready = 1
        a, b = first, first + ready * per  # samples a .. b-1
        # the Vin in force at sample a, and where the next change cuts the block
        vin_from = self._vin_from
        while len(vin_from) > 1 and vin_from[1][0] <= a:
            vin_from.pop(0)
        vin = vin_from[0][1]
        if len(vin_from) > 1:
            b = min(b, vin_from[1][0])
        self._next_k = b
        return _frame(self._t0 + a * period, self._samples(a, b, vin), vin, self.config.sample_rate_hz)

    def _span_volts(self, first: int, vin: NDArray[np.float64]) -> NDArray[np.float64]:
        """(_SPAN * 100, C) read-only ADC volts of the span from noise block ``first`` at excitation ``vin``."""
        key_first, key_vin = self._volts_key
        if key_first != first or key_vin is not vin:
            gain, noise = self._span(first)
            # Amplifier output clipped at the rail, plus input noise, then the ADC (clip + quantise):
            # element by element, so a whole span gives each sample the numbers a slice of it would
            volts = np.minimum(gain * vin, _AMP.full_scale_v) + noise
            counts = np.rint(np.minimum(np.maximum(volts, 0.0), _AMP.full_scale_v) / _LSB_V)
            self._volts = counts * _LSB_V
            self._volts.flags.writeable = False
            self._volts_key = (first, vin)
        return self._volts

    def _samples(self, a: int, b: int, vin: NDArray[np.float64]) -> NDArray[np.float64]:
        """(b - a, C) read-only ADC volts of samples ``a .. b-1`` at excitation ``vin`` (per channel)."""
        per = _SPAN * _BLOCK
        lo_span, hi_span = a // per, (b - 1) // per
        if lo_span == hi_span:
            base = lo_span * per
            return self._span_volts(lo_span * _SPAN, vin)[a - base:b - base]
        parts = [self._span_volts(sp * _SPAN, vin)[max(a, sp * per) - sp * per:min(b, (sp + 1) * per) - sp * per]
                 for sp in range(lo_span, hi_span + 1)]
        out = np.concatenate(parts)
        out.flags.writeable = False
        return out
