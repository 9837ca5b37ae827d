"""Across two processes on the real liblsl: ``handctl stream`` in one, inlets in the other."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import handctl
from handctl.errors import DeviceNotFoundError

ROOT = Path(__file__).resolve().parents[2]


def _env() -> dict[str, str]:
    env = os.environ.copy()  # carries LSLAPICFG (set by conftest): the child stays on this machine too
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def test_stream_command_is_mirrored_frame_for_frame(pylsl: Any, stream_name: str) -> None:
    url = "sim://fsr?sample_rate_hz=200&seed=4"
    # 20 s of stream: on a loaded machine the child can take several seconds to start publishing,
    # and the mirror must still find it with 100 frames to go (6 s left too little under load)
    child = subprocess.Popen([sys.executable, "-m", "handctl", "stream", url, "--name", stream_name, "--seconds", "20",
                              "--json"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=_env(), text=True)
    try:
        sid = "handctl:FSRBand:sim://fsr"  # derived from the device: known before the publisher runs
        mirror = None
        for _ in range(30):  # the child takes a moment to start publishing
            try:
                mirror = handctl.open_fsr(f"lsl+fsr://{stream_name}?source_id={sid}&resolve_timeout_s=0.5")
                break
            except DeviceNotFoundError:
                continue
        assert mirror is not None, "the publisher never appeared"
        with mirror:
            got = [mirror.read(timeout=5.0)]
            while sum(g.n_samples for g in got) < 100:
                got.append(mirror.read(timeout=5.0))
        out, _ = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == 0
    summary = json.loads(out)
    assert summary["source_id"] == sid and summary["frames"] >= 100
    # the same simulated device, built here from the same URL, is the reference
    with handctl.open_fsr(url) as local:
        ref = [local.read() for _ in range(summary["frames"])]
    ref_v, ref_e = np.vstack([f.voltage_v for f in ref]), np.vstack([_vin(f) for f in ref])
    got_v, got_e = np.vstack([g.voltage_v for g in got]), np.vstack([_vin(g) for g in got])
    first = next(i for i, row in enumerate(ref_v) if np.array_equal(row, got_v[0]))
    np.testing.assert_array_equal(ref_v[first:first + len(got_v)], got_v)
    np.testing.assert_array_equal(ref_e[first:first + len(got_v)], got_e)
    # the sender's 5 ms spacing survives the trip and the clock mapping (same host: no jitter to speak of)
    np.testing.assert_allclose(np.diff(np.concatenate([g.sample_times() for g in got])), 0.005, atol=1e-6)


def _vin(block: Any) -> np.ndarray:
    """The excitation of every sample of an FSR block."""
    return np.broadcast_to(block.excitation_v, block.voltage_v.shape)


@pytest.mark.slow
def test_two_machine_example_runs_and_loses_no_frame(pylsl: Any, stream_name: str) -> None:
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "two_machine_session.py"), "--prefix", stream_name,
                           "--speed", "4", "--json"], capture_output=True, text=True, env=_env(), timeout=240)
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    control, publish = result["control"], result["publish"]
    assert control["fsr_samples"] == publish["fsr_samples"]  # every published band sample reached the hand machine
    assert control["emg_samples"] == publish["emg_samples"]
    assert control["cues"] >= 10 and control["windows"] > 100
    assert control["labels"].get("grasp", 0) > 0 and control["peak_assist_level"] > 0
