"""Vin calibration through the FSRBand interface, the resolution figure, the JSON file."""

import json

import numpy as np
import pytest

import handctl
from handctl.errors import ConfigError, DataFileError
from handctl.fmg.calibration import FMGCalibration, calibrate_band, record, resolution
from handctl.sim import SimWorld
from handctl.sim.forearm import Forearm, ForearmSubject, TaskScript


def bands_holding(posture: str, seed: int = 0):  # type: ignore[no-untyped-def]
    world = SimWorld(seed=seed)
    subject = ForearmSubject()
    world.extensions["forearm"] = Forearm(subject, TaskScript().cue(posture, 30.0, subject),
                                          np.random.default_rng(seed))
    fsr = handctl.open_fsr("sim://fsr", world=world)
    record(fsr, 1.5)  # let the posture settle
    return fsr


@pytest.mark.parametrize(("band", "posture"), [("SBw", "open"), ("SBe", "close")])
def test_the_lowest_vin_with_three_sensors_at_target_is_chosen(band: str, posture: str) -> None:
    fsr = bands_holding(posture)
    res = calibrate_band(fsr, band, posture=posture, target_v=1.5, start_v=0.02, step_v=0.01)
    assert res.reached and res.sensors_at_target >= 3
    assert res.steps == round((res.excitation_v - 0.02) / 0.01) + 1
    cols = [i for i, b in enumerate(fsr.info.extra["band_of_channel"]) if fsr.info.extra["bands"][b] == band]
    _, volts = record(fsr, 0.1)
    assert np.sum(volts[:, cols].mean(axis=0) >= 1.5) >= 3  # the band now reads at target
    fsr.set_excitation(band, res.excitation_v - 0.01)
    _, volts = record(fsr, 0.1)
    assert np.sum(volts[:, cols].mean(axis=0) >= 1.5) < 3  # one step lower does not


def test_an_unreachable_target_stops_at_the_limit_and_says_so() -> None:
    fsr = bands_holding("open")
    # The ADC tops out at 5 V: a 6 V target is never met; the search stops at the 5 V limit.
    res = calibrate_band(fsr, "SBw", posture="open", target_v=6.0, start_v=4.8, step_v=0.1)
    assert not res.reached and res.excitation_v == fsr.info.limit("excitation_v")[1] and res.steps == 3
    with pytest.raises(ConfigError, match="fewer than min_sensors"):
        calibrate_band(fsr, "SBw", posture="open", min_sensors=5)


def test_resolution_is_eq_2_on_the_net_voltage() -> None:
    rng = np.random.default_rng(0)
    v_open = rng.normal(0.25, 0.01, (500, 4))  # net mean 1.0, net std 0.02
    v_closed = rng.normal(0.5, 0.005, (500, 4))
    nets_o, nets_c = v_open.sum(axis=1), v_closed.sum(axis=1)
    expected = abs(nets_o.mean() - nets_c.mean()) / max(nets_o.std(), nets_c.std())
    assert resolution(v_open, v_closed) == pytest.approx(expected)
    assert resolution(v_open * 2, v_closed * 2) == pytest.approx(expected)  # gain alone does not change it


def test_calibration_file_round_trips_and_bad_files_name_the_field(tmp_path) -> None:  # type: ignore[no-untyped-def]
    fsr = bands_holding("open")
    res = calibrate_band(fsr, "SBw", posture="open")
    cal = FMGCalibration(backend="sim://fsr", channels=list(fsr.info.channels), bands=["SBe", "SBw"],
                         band_of_channel=list(fsr.info.extra["band_of_channel"]), target_v=1.5, min_sensors=3,
                         results={"SBw": res})
    path = cal.save(tmp_path / "cal.json")
    back = FMGCalibration.load(path)
    assert back == cal and back.schema_version == 1 and back.excitation() == {"SBw": res.excitation_v}
    back.apply(fsr)
    assert fsr.read().excitation_v[-1] == res.excitation_v
    raw = json.loads(path.read_text())
    raw["results"]["SBw"]["excitation_v"] = -1
    path.write_text(json.dumps(raw))
    with pytest.raises(DataFileError, match="excitation_v"):
        FMGCalibration.load(path)
    raw["schema_version"] = 99
    path.write_text(json.dumps(raw))
    with pytest.raises(DataFileError, match="schema_version"):
        FMGCalibration.load(path)


def test_calibration_compensates_strap_tightness() -> None:
    """A looser strap presses less: calibration answers with a higher Vin (paper, section 5)."""
    chosen = {}
    for tightness in (0.7, 1.3):
        world = SimWorld(seed=5)
        subject = ForearmSubject()
        world.extensions["forearm"] = Forearm(subject, TaskScript().cue("close", 30.0, subject),
                                              np.random.default_rng(5), tightness=tightness)
        with handctl.open_fsr("sim://fsr", world=world) as fsr:
            record(fsr, 1.5)
            chosen[tightness] = calibrate_band(fsr, "SBe", posture="close").excitation_v
    assert chosen[0.7] > chosen[1.3]
