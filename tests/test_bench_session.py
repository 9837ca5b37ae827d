"""``handctl bench session``: the replayed drivers see exactly what they saw on the emulators."""

from __future__ import annotations

import json

import numpy as np
import pytest

from handctl.cli import main
from handctl.cli.experiments.session_bench import ReplayI2CBus, Tape, _frames_equal, fmg_session, proximity_session
from handctl.clock import SimClock
from handctl.errors import ConfigError


def test_fmg_replay_delivers_the_live_frames_bit_for_bit() -> None:
    live = fmg_session(3, 0.5)
    replay = fmg_session(3, 0.5, tapes=live["tapes"])
    assert sum(f.n_samples for f in live["frames"]) >= 500 and len(live["states"]) >= 5  # 1 kHz bands, 100 Hz glove
    assert all(f.n_samples == 50 for f in live["frames"])  # the bands are read in 50-sample blocks
    assert _frames_equal(live["frames"], replay["frames"])
    assert _frames_equal(live["states"], replay["states"])
    assert live["labels"] == replay["labels"]
    assert live["written"] == replay["written"]  # the same commands, byte for byte
    assert replay["span_s"] == live["span_s"]
    for name in ("fsrband", "semglove"):
        assert isinstance(live["tapes"][name], Tape) and live["tapes"][name].bytes > 0


def test_the_comparison_sees_one_changed_sample() -> None:
    live = fmg_session(4, 0.2)
    frames = list(live["frames"])
    f = frames[2]
    volts = np.array(f.voltage_v)
    volts[10, 3] = np.nextafter(volts[10, 3], np.inf)
    frames[2] = type(f)(**{**vars(f), "voltage_v": volts})
    assert not _frames_equal(live["frames"], frames)
    assert _frames_equal(live["frames"], list(live["frames"]))


def test_json_has_the_figures(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["bench", "session", "--json", "--seconds", "0.3", "--seed", "1", "--repeats", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    for name in ("fmg", "proximity"):
        frac = out[f"{name}_session_cpu_fraction"]
        assert 0.0 <= frac and out[f"{name}_replay_identical"] is True
        assert out[f"{name}_baseline_live_emulated_cpu_fraction"] > 0
    assert set(out["fmg_session_components"]) >= {"fsrband_driver", "semglove_driver", "classifier"}
    assert set(out["proximity_session_components"]) >= {"vl6180x_driver", "emg_driver", "pose", "controller"}
    # the stated rates over 0.3 s of session time: 1 kHz bands, 40 Hz decisions
    assert out["fmg_band_samples"] >= 300 and out["proximity_decisions"] == 12
    # the band driver with runs and frame by frame, in the same run, on the same tape
    assert out["fmg_band_driver_runs_identical"] is True
    assert out["fmg_band_driver_cpu_fraction"] > 0 and out["fmg_band_driver_frame_by_frame_cpu_fraction"] > 0
    if out.get("proximity_i2c_transport") == "smbus2":  # the I2C transport against the smbus2 path, same run
        assert out["i2c_transport_cpu_us_per_transaction"] > 0 and out["i2c_transport_speedup"] > 0


def test_proximity_replay_delivers_the_live_frames_bit_for_bit() -> None:
    live = proximity_session(5, 0.3)
    replay = proximity_session(5, 0.3, tapes=live["tapes"])
    assert len(live["frames"]) >= 14  # 16 VL6180X frames every 20 ms
    assert len(live["emg"]) >= 15  # 16-sample packets at 1 kHz
    assert len(live["decisions"]) == 12  # 40 Hz
    assert _frames_equal(live["frames"], replay["frames"])
    assert _frames_equal(live["emg"], replay["emg"])
    assert live["decisions"] == replay["decisions"]
    assert live["written"] == replay["written"] and live["written"]


def test_i2c_replay_refuses_a_transaction_it_did_not_record() -> None:
    live = proximity_session(6, 0.05)
    bus = ReplayI2CBus(live["tapes"]["i2c"], SimClock(), 400_000.0)
    first = live["tapes"]["i2c"][0]
    with pytest.raises(ConfigError, match="diverged"):
        bus.write(first.address, first.written + b"\x00")


def test_the_replayed_array_runs_on_the_real_i2c_dev_transport_with_the_kernel_stood_in() -> None:
    pytest.importorskip("smbus2")
    from handctl.cli.experiments.session_bench import TapeI2CKernel
    from handctl.drivers.i2c.bus import SMBus2Bus

    live = proximity_session(6, 0.1)
    replay = proximity_session(6, 0.1, tapes=live["tapes"])
    assert replay["i2c_transport"] == "smbus2" and replay["i2c_transactions"] > 100
    assert replay["i2c_kernel_cpu_s"] > 0 and _frames_equal(live["frames"], replay["frames"])
    log = live["tapes"]["i2c"]
    bus = SMBus2Bus(1, ioctl=TapeI2CKernel(ReplayI2CBus(log, SimClock(), 400_000.0)))
    first = log[0]
    bus.write(first.address, first.written) if first.kind == "write" else bus.write_read(first.address, first.written,
                                                                                         len(first.read))
    with pytest.raises(ConfigError, match="diverged"):  # the kernel stand-in checks what the block asks
        bus.write(0x70, b"\x55")
