"""The packaged baseline is what ``handctl p2gi train --seed 0`` builds.

The full build takes minutes, so the test rebuilds the documented ``--quick``
configuration and compares its weights hashes with the ones recorded when the package
data was built (``BUILD.json``), and checks that the shipped models are the recorded full
build (their arrays hash to the recorded values; loading re-checks them).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from handctl.p2gi import baseline_dir, load_baseline
from handctl.p2gi.mlp import weights_sha256

BUILD = json.loads((baseline_dir() / "BUILD.json").read_text())


def test_shipped_models_are_the_recorded_full_build() -> None:
    dec = load_baseline()
    assert dec.posture is not None and dec.shape is not None
    assert BUILD["full"]["seed"] == 0 and BUILD["full"]["quick"] is False
    assert weights_sha256(dec.posture.weights, dec.posture.biases) == BUILD["full"]["weights_sha256"]["posture"]
    assert weights_sha256(dec.shape.weights, dec.shape.biases) == BUILD["full"]["weights_sha256"]["shape"]


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_quick_rebuild_is_bit_for_bit(tmp_path: Path) -> None:
    pytest.importorskip("sklearn")
    out = subprocess.run([sys.executable, "-m", "handctl", "p2gi", "train", "--seed", "0", "--quick", "--out",
                          str(tmp_path), "--json"], capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["data_sha256"] == BUILD["quick"]["data_sha256"]
    assert result["weights_sha256"] == BUILD["quick"]["weights_sha256"]
