"""``handctl bench fmg``: FMG feature extraction speed, streaming against batch.

12 channels (SBe + SBw), 150-sample windows advancing by 100 samples (the paper's 150 ms /
100 ms at 1 kHz), 60 s of seeded data. The batch path (:func:`handctl.fmg.features.extract`
over the whole recording) is the baseline; the streaming path (:class:`FeatureStream`) is
timed fed in 50-sample chunks (what the live session pushes) and sample by sample. Both
must give bit-identical features, which the benchmark checks.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from .common import add_common, best_time, emit, positive_float, positive_int

__all__ = ["register", "run_bench"]


def register(benches: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = benches.add_parser("fmg", help="FMG feature extraction windows per second (streaming vs batch)")
    add_common(p)
    p.add_argument("--seconds", type=positive_float, default=60.0, help="recording length at 1 kHz (default 60)")
    p.add_argument("--repeats", type=positive_int, default=5, help="timed repeats; the best is reported (default 5)")
    p.set_defaults(func=_main)


def run_bench(seed: int, seconds: float = 60.0, repeats: int = 5) -> dict[str, Any]:
    from ..fmg.features import FeatureBlock, FeatureStream, WindowSpec, extract

    spec = WindowSpec(sample_rate_hz=1000.0, window_s=0.150, step_s=0.100)
    n = int(round(seconds * spec.sample_rate_hz))
    rng = np.random.default_rng(seed)
    # FSR-like volts: a slow random walk per channel on a 1 V offset, with noise.
    data = 1.0 + np.cumsum(rng.normal(0.0, 0.002, (n, 12)), axis=0) + rng.normal(0.0, 0.003, (n, 12))
    batch = extract(data, spec)
    windows = len(batch)

    def streamed(chunk: int) -> FeatureBlock:
        s = FeatureStream(12, spec)
        return FeatureBlock.concat([s.push(data[i:i + chunk]) for i in range(0, n, chunk)], 12)

    identical = all(np.array_equal(batch.rms, f.rms) and np.array_equal(batch.slope, f.slope, equal_nan=True)
                    for f in (streamed(50), streamed(1)))
    t_batch = best_time(lambda: extract(data, spec), repeats)
    t_chunk = best_time(lambda: streamed(spec.block), repeats)
    t_sample = best_time(lambda: streamed(1), max(1, repeats // 2))
    return {
        "seed": seed, "channels": 12, "window_samples": spec.window, "step_samples": spec.step,
        "samples": n, "windows": windows, "identical_to_batch": identical,
        "windows_per_s": windows / t_chunk,
        "streaming_chunk_samples": spec.block,
        "streaming_sample_by_sample_windows_per_s": windows / t_sample,
        "baseline_batch_windows_per_s": windows / t_batch,
        "streaming_vs_batch": t_batch / t_chunk,
        "realtime_factor": seconds / t_chunk,
    }


def _text(r: dict[str, Any]) -> str:
    return "\n".join([
        f"FMG features: {r['channels']} channels, {r['window_samples']}-sample windows every {r['step_samples']} samples, "
        f"{r['samples']} samples -> {r['windows']} windows (streaming identical to batch: {r['identical_to_batch']})",
        f"  streaming, {r['streaming_chunk_samples']}-sample chunks: {r['windows_per_s']:,.0f} windows/s "
        f"({r['realtime_factor']:,.0f}x real time)",
        f"  streaming, sample by sample:  {r['streaming_sample_by_sample_windows_per_s']:,.0f} windows/s",
        f"  batch (baseline):             {r['baseline_batch_windows_per_s']:,.0f} windows/s",
    ])


def _main(args: argparse.Namespace) -> int:
    emit(args, run_bench(args.seed, args.seconds, args.repeats), _text)
    return 0
