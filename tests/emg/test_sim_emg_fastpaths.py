"""sim://emg's fast paths give the straightforward versions' samples bit for bit.

The references are the implementations the fast paths replaced: a fresh
``counter_rng`` generator per block and every contraction weighed for every block
(:class:`~handctl.cli.experiments.core_reference.ReferenceSimEMG`), and, for the
band-power subject, noise made one 256-sample block at a time through the public
``scipy.signal.sosfilt`` with the full schedule search (``_ReferenceSubject`` below).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from handctl.cli.experiments.core_reference import ReferenceSimEMG, reference_activation
from handctl.sim import SimWorld
from handctl.sim.fakes.base import CounterStreams, counter_rng
from handctl.sim.fakes.emg import BandPowerSubject, SimEMG, _prune


@settings(max_examples=60, deadline=None)
@given(key=st.integers(0, 2**128 - 1), counters=st.lists(st.integers(0, 2**64 - 1), min_size=1, max_size=6),
       sizes=st.lists(st.integers(0, 9), min_size=1, max_size=3))
def test_counter_streams_give_counter_rng_draws(key: int, counters: list[int], sizes: list[int]) -> None:
    streams = CounterStreams(key)
    for k in counters:  # reused, out of order, after partial draws of other streams
        mine, fresh = streams.at(k), counter_rng(key, k)
        for n in sizes:
            assert np.array_equal(mine.standard_normal(n), fresh.standard_normal(n))
        assert mine.random() == fresh.random() and mine.integers(2**40) == fresh.integers(2**40)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**16), steps=st.lists(st.sampled_from([0.001, 0.02, 0.037, 0.1, 0.45]), min_size=5,
                                                   max_size=60), channels=st.integers(1, 3))
def test_activation_mode_is_the_reference_however_it_is_read(seed: int, steps: list[float], channels: int) -> None:
    def record(kind: type[SimEMG], reads: list[float]) -> np.ndarray:
        world = SimWorld(seed=seed)
        with kind(world=world, channels=channels) as emg:
            out = []
            for dt in reads:
                world.advance(dt)
                out.append(emg.read().samples_v)
        return np.concatenate(out)

    got, want = record(SimEMG, steps), record(ReferenceSimEMG, [0.02] * 400)
    n = min(len(got), len(want))
    assert n > 0 and np.array_equal(got[:n], want[:n])


@pytest.mark.parametrize("seed", [4, 11])
def test_activation_shortcuts_change_no_bit(seed: int) -> None:
    # blocks at rest, on an edge and on a plateau (the two shortcuts) against the loop
    # that weighs every contraction at every time
    world = SimWorld(seed=seed)
    t = np.arange(0.0, 30.0, 0.001)
    whole = reference_activation(world.subject, t)
    for size in (1, 20, 73):
        for a in range(0, t.size, size):
            assert np.array_equal(world.subject.activation(t[a:a + size]), whole[a:a + size])
    assert np.array_equal(world.subject.activation(t[4990:7013]), whole[4990:7013])
    assert np.array_equal(world.subject.activation(t), whole)
    assert np.array_equal(world.subject.activation(t[::-1][:50]), whole[::-1][:50])  # any order


class _ReferenceSubject(BandPowerSubject):
    """The band-power subject as it was: one noise block at a time, public sosfilt."""

    def __init__(self, *args, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__(*args, **kwargs)
        self._zi_ref = [np.zeros((s.shape[0], 2)) for s in self._sos]
        self._buf = np.zeros((0, 3 + self.channels))
        self._next = 0

    def generate(self, n: int) -> np.ndarray:
        while self._buf.shape[0] < n:
            self._buf = np.concatenate([self._buf, self._block(self._next)])
            self._next += 1
        out, self._buf = self._buf[:n], self._buf[n:]
        start = self.sample_index
        self.sample_index += n
        samples = self._apply_ref(out, start)
        self._schedule = _prune(self._schedule, self.sample_index)
        self._faults = _prune(self._faults, self.sample_index)
        return samples

    def _block(self, b: int) -> np.ndarray:
        rng = np.random.default_rng(np.random.SeedSequence([self._key, b]))
        white = rng.standard_normal((256, 3 + self.channels))
        out = np.empty_like(white)
        for i, sos in enumerate(self._sos):
            out[:, i], self._zi_ref[i] = signal.sosfilt(sos, white[:, i], zi=self._zi_ref[i])
        out[:, 0] /= math.sqrt(2 * 24.0 / self.fs)
        out[:, 1] /= math.sqrt(2 * 24.0 / self.fs)
        out[:, 2] /= math.sqrt(2 * (min(450.0, 0.45 * self.fs) - 20.0) / self.fs)
        out[:, 3:] = white[:, 3:]
        return out

    def _apply_ref(self, parts: np.ndarray, start: int) -> np.ndarray:
        n = parts.shape[0]
        idx = start + np.arange(n)
        t = idx / self.fs
        keys = np.array([e[0] for e in self._schedule])
        targets = np.array([[e[1], e[2]] for e in self._schedule])[np.searchsorted(keys, idx, side="right") - 1]
        a = math.exp(-1.0 / (self.tau_s * self.fs))
        if n == 0:
            return np.zeros((0, self.channels))
        power, _ = signal.lfilter([1 - a], [1, -a], targets, axis=0, zi=(a * self._lag_state)[None, :])
        self._lag_state = power[-1].copy()
        fatigue = 1.0 - self.fatigue_depth * (1.0 - np.exp(-t / self.fatigue_tau_s))
        amp = self.band_v * np.sqrt(np.maximum(power, 0.0)) * self.band_scale * fatigue[:, None]
        effort = np.clip(power.sum(axis=1) / 2, 0, None)
        site = (amp[:, 0] * parts[:, 0] + amp[:, 1] * parts[:, 1]
                + self.broadband_v * np.sqrt(effort) * fatigue * parts[:, 2])
        hum = np.zeros(n)
        for h, (peak, phase) in enumerate(zip(self.hum_v, self._hum_phase), start=1):
            if h * self.mains_hz < self.fs / 2:
                hum += peak * np.sin(2 * math.pi * h * self.mains_hz * t + phase)
        out = self.baseline_noise_v * parts[:, 3:] + hum[:, None]
        out[:, 0] += site
        fkeys = np.array([e[0] for e in self._faults])
        fault_at = np.searchsorted(fkeys, idx, side="right") - 1
        for i, (_, kind) in enumerate(self._faults):
            rows = fault_at == i
            if kind == "electrode_off" and rows.any():
                out[rows, 0] = 0.4e-3
            elif kind == "saturation" and rows.any():
                out[rows, 0] += 25e-3
        return np.asarray(np.clip(out, -self.range_v, self.range_v))


@settings(max_examples=25, deadline=None)
@given(key=st.integers(0, 2**32), reads=st.lists(st.integers(0, 700), min_size=1, max_size=25),
       channels=st.integers(1, 2), fs=st.sampled_from([1000.0, 2000.0]),
       script=st.lists(st.tuples(st.floats(0.0, 3.0), st.floats(0.0, 1.2), st.floats(0.0, 1.2),
                                 st.sampled_from([None, None, "electrode_off", "saturation"])), max_size=6))
def test_band_power_subject_is_the_block_by_block_reference(key: int, reads: list[int], channels: int, fs: float,
                                                            script: list[tuple[float, float, float, str | None]]) -> None:
    fast, slow = BandPowerSubject(key, fs, channels=channels), _ReferenceSubject(key, fs, channels=channels)
    for at, p1, p2, fault in sorted(script, key=lambda e: e[:3]):  # (None and a fault name do not compare)
        for s in (fast, slow):
            s.set_powers(at, p1, p2)
            s.set_fault(at, fault)  # type: ignore[arg-type]
    for n in reads:  # reads of any size, straddling the 256-sample noise blocks and the batches
        assert np.array_equal(fast.generate(n), slow.generate(n))
