"""``handctl bench cursor``: the band-power chain's real-time factor and chunk invariance.

60 s (``--seconds``) of a seeded single-site band-power signal at 2 kHz (the
``sim://emg`` band-power subject with mains hum) run through
:class:`~handctl.cursor.dsp.BandPowerChain`: once as one batch call (timed, best of
``--repeats``), then fed in chunks of 32 and 1024 samples, and sample by sample over its
first 2 s (one Python call per sample). ``chunked_equals_batch`` is true only when every
chunking gives bit-identical powers, positions and display points.
The baseline measured in the same run is a bare ``scipy.signal.sosfilt`` over the same
sections (the filtering the chain cannot avoid); the ratio shows what the rest costs.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from .common import add_common, best_time, emit, positive_float, positive_int

__all__ = ["register", "run_bench"]


def register(benches: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = benches.add_parser("cursor", help="band-power cursor chain: real-time factor at 2 kHz, chunked == batch")
    add_common(p)
    p.add_argument("--seconds", type=positive_float, default=60.0, help="signal length (default 60 s)")
    p.add_argument("--repeats", type=positive_int, default=5, help="timed repeats; the best is reported (default 5)")
    p.set_defaults(func=_main)


def run_bench(seed: int, seconds: float = 60.0, repeats: int = 5, fs: float = 2000.0,
              one_sample_s: float = 2.0) -> dict[str, Any]:
    from scipy import signal

    from ..cursor.dsp import BandGains, BandPowerChain, ChainConfig, bandpass_sos, notch_sos
    from ..sim.fakes.emg import BandPowerSubject

    n = int(round(seconds * fs))
    subject = BandPowerSubject(seed, fs)
    subject.set_powers(seconds / 3, 0.8, 0.2)
    subject.set_powers(2 * seconds / 3, 0.2, 0.8)
    x = subject.generate(n)[:, 0]
    config = ChainConfig(sample_rate_hz=fs)
    gains = BandGains(4e-10, 4e-10)

    def batch() -> Any:
        return BandPowerChain(config, gains).process(x)

    ref = batch()
    identical: dict[str, bool] = {}
    for size in (1, 32, 1024):
        # sample-by-sample costs one Python call per sample: checked on the first
        # ``one_sample_s`` against one batch call over that same prefix
        m = n if size > 1 else min(n, int(round(one_sample_s * fs)))
        want = ref if m == n else BandPowerChain(config, gains).process(x[:m])
        chain = BandPowerChain(config, gains)
        outs = [chain.process(x[i:i + size]) for i in range(0, m, size)]
        identical[str(size)] = all(np.array_equal(np.concatenate([getattr(o, f) for o in outs]), getattr(want, f))
                                   for f in ("powers_v2", "raw_xy", "xy", "display_xy"))
    t_chain = best_time(batch, repeats)
    sections = np.vstack([notch_sos(config), bandpass_sos(config, 0), bandpass_sos(config, 1)])

    def bare() -> None:
        y = signal.sosfilt(notch_sos(config), x)
        signal.sosfilt(bandpass_sos(config, 0), y)
        signal.sosfilt(bandpass_sos(config, 1), y)

    t_bare = best_time(bare, repeats)
    chain = BandPowerChain(config, gains)
    t_32 = best_time(lambda: [chain.process(x[i:i + 32]) for i in range(0, n, 32)], max(1, repeats // 2))
    return {
        "sample_rate_hz": fs, "seconds": seconds, "updates": ref.n_updates, "sections": int(sections.shape[0]),
        "realtime_factor": seconds / t_chain, "realtime_factor_goal": 1000.0,
        "realtime_factor_chunks_32": seconds / t_32,
        "baseline_sosfilt_realtime_factor": seconds / t_bare, "chain_over_baseline_time": t_chain / t_bare,
        "chunked_equals_batch": all(identical.values()), "chunk_identical": identical,
        "chunk_1_checked_s": min(seconds, one_sample_s),
    }


def _human(r: dict[str, Any]) -> str:
    return (f"band-power chain at {r['sample_rate_hz']:g} Hz, {r['seconds']:g} s, {r['sections']} SOS sections:\n"
            f"  batch: {r['realtime_factor']:,.0f}x real time (goal >= 1,000x); fed 32 samples at a time: "
            f"{r['realtime_factor_chunks_32']:,.0f}x\n"
            f"  baseline (bare sosfilt of the same sections): {r['baseline_sosfilt_realtime_factor']:,.0f}x; "
            f"chain / baseline time = {r['chain_over_baseline_time']:.2f}\n"
            f"  chunks 1 / 32 / 1024 equal to one batch call, bit for bit: {r['chunked_equals_batch']} {r['chunk_identical']}")


def _main(args: argparse.Namespace) -> int:
    emit(args, run_bench(args.seed, args.seconds, args.repeats), _human)
    return 0
