"""``handctl bench serial`` prints figures that mean what they say."""

from __future__ import annotations

import json

import pytest

from handctl.cli import main
from handctl.cli.bench_serial import run_bench


def test_bench_fault_figures_match_the_emulator_log() -> None:
    r = run_bench(seed=2, frames=400, corrupt_p=0.2)
    f = r["fsrband_driver"]
    assert f["delivered"] == f["deliverable"] == 400 and f["delivered_not_deliverable"] == 0
    assert f["damaged"] > 40 and f["crc_errors"] + f["malformed"] > 40
    g = r["semglove_watchdog"]
    assert g["trip_after_s"] == pytest.approx(0.5) and g["zero_after_trip_s"] == pytest.approx(0.4, abs=0.002)


def test_bench_json_is_one_object(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "serial", "--json", "--frames", "200", "--seed", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["fsrband_driver"]["delivered"] == 200 and out["decoder"]["frames_per_s"] > 0
