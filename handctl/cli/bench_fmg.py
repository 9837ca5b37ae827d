"""``handctl bench fmg``: FMG feature extraction speed, streaming against batch.

12 channels (SBe + SBw), 150-sample windows advancing by 100 samples (the paper's 150 ms /
100 ms at 1 kHz), 60 s of seeded data. Timed: the batch path
(:func:`handctl.fmg.features.extract` over the whole recording), the streaming path
(:class:`FeatureStream`) fed in 50-sample chunks (what the live session pushes) and sample by
sample, and, as the baseline measured in the same run, the straightforward code these
replaced (:mod:`handctl.cli.experiments.fmg_features_reference`, handctl's features before the
speed-ups). Every path must give features bit-identical to the reference's batch output,
which the benchmark checks. Times are CPU time (``time.process_time``), the least of the
repeats, so other jobs on a shared machine inflate them less than wall time.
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
    from .experiments import fmg_features_reference as reference

    spec = WindowSpec(sample_rate_hz=1000.0, window_s=0.150, step_s=0.100)
    n = int(round(seconds * spec.sample_rate_hz))
    rng = np.random.default_rng(seed)
    # FSR-like volts: a slow random walk per channel on a 1 V offset, with noise.
    data = 1.0 + np.cumsum(rng.normal(0.0, 0.002, (n, 12)), axis=0) + rng.normal(0.0, 0.003, (n, 12))
    ref_spec = reference.WindowSpec(sample_rate_hz=1000.0, window_s=0.150, step_s=0.100)
    want = reference.extract(data, ref_spec)
    windows = len(want)

    # The pieces a source hands over (a driver delivers each read as its own array), cut
    # before the clock starts so the time is the stream's, not the slicing's; the same
    # pieces feed the reference.
    pieces = {c: [data[i:i + c] for i in range(0, n, c)] for c in {1, spec.block}}

    def streamed(chunk: int) -> FeatureBlock:
        s = FeatureStream(12, spec)
        return FeatureBlock.concat([s.push(x) for x in pieces[chunk]], 12)

    def ref_streamed(chunk: int) -> Any:
        s = reference.FeatureStream(12, ref_spec)
        return reference.FeatureBlock.concat([s.push(x) for x in pieces[chunk]], 12)

    identical = all(np.array_equal(want.rms, f.rms) and np.array_equal(want.slope, f.slope, equal_nan=True)
                    and np.array_equal(want.end_sample, f.end_sample)
                    for f in (extract(data, spec), streamed(spec.block), streamed(1)))
    t_ref = best_time(lambda: reference.extract(data, ref_spec), repeats, cpu=True)
    t_batch = best_time(lambda: extract(data, spec), repeats, cpu=True)
    t_chunk = best_time(lambda: streamed(spec.block), repeats, cpu=True)
    t_ref_chunk = best_time(lambda: ref_streamed(spec.block), max(1, repeats // 2), cpu=True)
    t_sample = best_time(lambda: streamed(1), max(1, repeats // 2), cpu=True)
    t_ref_sample = best_time(lambda: ref_streamed(1), max(1, repeats // 2), cpu=True)
    return {
        "seed": seed, "channels": 12, "window_samples": spec.window, "step_samples": spec.step,
        "samples": n, "windows": windows, "identical_to_batch": identical, "timer": "process_time",
        "windows_per_s": windows / t_chunk,
        "streaming_chunk_samples": spec.block,
        "streaming_sample_by_sample_windows_per_s": windows / t_sample,
        "batch_windows_per_s": windows / t_batch,
        "baseline_batch_windows_per_s": windows / t_ref,
        "batch_vs_baseline": t_ref / t_batch,
        "baseline_streaming_windows_per_s": windows / t_ref_chunk,
        "baseline_streaming_sample_by_sample_windows_per_s": windows / t_ref_sample,
        "streaming_vs_baseline": t_ref_chunk / t_chunk,
        "sample_by_sample_vs_baseline": t_ref_sample / t_sample,
        "streaming_vs_batch": t_batch / t_chunk,
        "realtime_factor": seconds / t_chunk,
        "targets": {"windows_per_s": 50_000, "streaming_sample_by_sample_windows_per_s": 9_000, "batch_vs_baseline": 2.0},
    }


def _text(r: dict[str, Any]) -> str:
    return "\n".join([
        f"FMG features: {r['channels']} channels, {r['window_samples']}-sample windows every {r['step_samples']} samples, "
        f"{r['samples']} samples -> {r['windows']} windows (all paths identical to the reference batch: "
        f"{r['identical_to_batch']}); CPU time",
        f"  streaming, {r['streaming_chunk_samples']}-sample chunks: {r['windows_per_s']:,.0f} windows/s "
        f"(reference {r['baseline_streaming_windows_per_s']:,.0f}: {r['streaming_vs_baseline']:.2f}x; "
        f"{r['realtime_factor']:,.0f}x real time; target 50,000)",
        f"  streaming, sample by sample:  {r['streaming_sample_by_sample_windows_per_s']:,.0f} windows/s "
        f"(reference {r['baseline_streaming_sample_by_sample_windows_per_s']:,.0f}: "
        f"{r['sample_by_sample_vs_baseline']:.2f}x; target 9,000)",
        f"  batch:                        {r['batch_windows_per_s']:,.0f} windows/s "
        f"(reference {r['baseline_batch_windows_per_s']:,.0f}: {r['batch_vs_baseline']:.2f}x; target 2x)",
    ])


def _main(args: argparse.Namespace) -> int:
    emit(args, run_bench(args.seed, args.seconds, args.repeats), _text)
    return 0
