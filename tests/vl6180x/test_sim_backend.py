"""``sim://vl6180x``: the real driver on simulated chips ranging the scene, a drop-in for
``sim://proximity``."""

from __future__ import annotations

import numpy as np
import pytest

import handctl
from handctl.drivers.vl6180x import VL6180XArray
from handctl.errors import ConfigError
from handctl.interfaces import ProximityArray
from handctl.sim import SimWorld
from handctl.sim.scene.scene import scene_of


def closest_per_frame(prox: ProximityArray, seconds: float) -> list[float]:
    """A script written against sim://proximity: the nearest valid reading of each frame."""
    out: list[float] = []
    while True:
        f = prox.read()
        out.append(float(np.nanmin(f.distance_mm)) if f.valid.any() else float("inf"))
        if f.timestamp >= seconds:
            return out


def test_a_script_written_on_sim_proximity_runs_unchanged():
    results = {}
    for url in ("sim://proximity", "sim://vl6180x", "sim://vl6180x?wiring=mux&irq=true"):
        with handctl.open_proximity(url, world=SimWorld(seed=0)) as prox:
            assert isinstance(prox, ProximityArray)
            results[url] = (prox.info.channels, closest_per_frame(prox, 1.6))
    channels = {c for c, _ in results.values()}
    assert len(channels) == 1 and len(next(iter(channels))) == 16
    assert all(np.isfinite(r).any() for _, r in results.values())  # the reach brings the object in range


def test_it_is_the_real_driver_and_reads_the_scene_within_the_chip_noise():
    world = SimWorld(seed=1)
    prox = handctl.open_proximity("sim://vl6180x", world=world)
    try:
        assert isinstance(prox, VL6180XArray) and prox.info.backend == "sim://vl6180x"
        scene = scene_of(world)
        errors = []
        for _ in range(60):
            prox.read()
        for _ in range(40):
            f = prox.read()
            # each sample was measured within the last period (20 ms) before the frame
            window = np.array([1e3 * scene.true_distances(f.timestamp - dt) for dt in np.arange(0.0, 0.031, 0.005)])
            for i in np.flatnonzero(f.valid):
                finite = window[:, i][np.isfinite(window[:, i])]
                if finite.size:
                    errors.append(np.min(np.abs(finite - f.distance_mm[i])))
        assert len(errors) > 60
        assert np.percentile(errors, 95) < 4.0  # 1 mm noise, 1 mm steps, the target moving
        assert prox.sim_bus is not None and len(prox.sim_chips) == 16
    finally:
        prox.close()


def test_frames_are_the_same_for_the_same_seed():
    def run(seed):
        with handctl.open_proximity("sim://vl6180x?sensors=4", world=SimWorld(seed=seed)) as prox:
            return [prox.read().distance_mm.tolist() for _ in range(30)]

    np.testing.assert_array_equal(run(3), run(3))


def test_bad_options_are_config_errors():
    with pytest.raises(ConfigError):
        handctl.open_proximity("sim://vl6180x?sensors=17", world=SimWorld(seed=0))
    with pytest.raises(ConfigError):
        handctl.open_proximity("sim://vl6180x?period_ms=15", world=SimWorld(seed=0))
