"""``handctl robolimb ...`` and ``handctl bench robolimb``: the JSON contract."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from handctl.listener import ListenerCalibration


def run(*args: str) -> str:
    out = subprocess.run([sys.executable, "-m", "handctl", *args], capture_output=True, text=True, check=True)
    return out.stdout


def test_evaluate_listener_json_contract_and_determinism() -> None:
    args = ("robolimb", "evaluate-listener", "--trials", "30", "--seed", "4", "--speed-change", "-0.17", "--json")
    first, again = run(*args), run(*args)
    assert first == again and first.count("\n") == 1
    r = json.loads(first)
    assert r["trials"] == 30 and r["seed"] == 4 and r["obstacle"] is None
    for d in ("thumb", "index", "middle", "ring", "little", "rotator"):
        v = r["digits"][d]
        assert 0 <= v["within_5deg"] <= 1 and v["mae_deg"] >= 0
    assert r["listener"] == "tracking" and set(r["listeners"]) == {"thesis", "adaptive", "tracking"}
    assert set(r["speed_change"]) == {"-0.17"}  # by default -0.10 and -0.17: the 10-17 % change
    assert set(r["speed_change"]["-0.17"]) == {"thesis", "adaptive", "tracking"}
    blocked = json.loads(run("robolimb", "evaluate-listener", "--trials", "30", "--obstacle", "index",
                             "--speed-change", "-0.1", "--json"))
    assert blocked["obstacle"] == "index"


def test_calibrate_writes_a_loadable_file(tmp_path: Path) -> None:
    out = tmp_path / "cal.json"
    r = json.loads(run("robolimb", "calibrate", "--out", str(out), "--json"))
    cal = ListenerCalibration.load(out)
    assert r["digits"]["index"]["close_s"] == cal.digits["index"].close_s
    assert "measured" in cal.source


def test_bench_reports_the_figures_by_name() -> None:
    r = json.loads(run("bench", "robolimb", "--frames", "2000", "--roundtrips", "5", "--sim-s", "1", "--json"))
    for key in ("codec_frames_per_s", "roundtrip_ms_p50", "driver_cpu_fraction", "bus_limit_frames_per_s",
                "emulated_roundtrip_ms_p50"):
        assert r[key] > 0, key
    assert 10_000 < r["bus_limit_frames_per_s"] < 13_000  # 4-byte standard frames at 1 Mbit/s
    # simulated time: bounded by one feedback period plus the 1 ms emulator poll and 0.5 ms steps
    assert r["emulated_roundtrip_ms_max"] <= 22.0
