"""``handctl bench core``: the controller demo against its reference chain in one run."""

from __future__ import annotations

import json

from handctl.cli.bench_core import run_bench
from handctl.cli.demo_controller import run_demo


def test_bench_core_reports_the_demo_against_the_reference_chain() -> None:
    r = run_bench(seed=2, frames=5, repeats=1)
    d = r["demo_controller"]
    assert d["identical_to_baseline"] is True
    assert d["speedup_cpu"] == d["baseline_cpu_s"] / d["cpu_s"]
    assert d["realtime_factor_cpu"] == d["sim_s"] / d["cpu_s"]
    assert set(r["fakes"]) >= {"sim://emg", "sim://hand", "sim://pose"}
    for key in ("sim_s", "wall_s", "realtime_factor", "baseline_realtime_factor"):  # the keys it always had
        assert key in d


def test_reference_chain_gives_the_same_session() -> None:
    # the demo's events come from the fakes, envelope and trigger: the reference versions
    # (per-block generators, public sosfilt, a sample loop) must reproduce them exactly
    for seed in (4, 9):
        fast, ref = run_demo(seed, 12.0), run_demo(seed, 12.0, reference=True)
        assert json.dumps(fast, sort_keys=True) == json.dumps(ref, sort_keys=True)
        assert fast["contractions"] > 0 and fast["detected"] > 0
