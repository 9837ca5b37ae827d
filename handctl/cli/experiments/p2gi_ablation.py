"""Supplementary Note 6's ablations of the posture decoder, replayed on recorded data.

The closed-loop sessions of ``evaluate --protocol paper`` record every step's posture
input. The ablations train posture decoders on the baseline sessions of all subjects but
the last and score them on the last subject's steps (every step with at least one object
point; replayed, so the hand does not react to the ablated decoder's decisions):

* ``full``: the 32 inputs;
* ``no_point_cloud``: without the cloud centre and principal axes (15 inputs zeroed);
* ``no_distances``: without the sensor distances (N inputs zeroed);
* ``rule_based``: no learning, thresholds on the hand-object relation that
  ``docs/scene.md`` describes for the three approaches: the object's cloud beside the
  index (``centre_y > 30 mm`` and the lateral sensor seeing it within 60 mm) is a lateral
  pinch, a cloud close to the palm (``centre_x < 45 mm``) a power grasp, anything else a
  precision pinch.

Seed 000 reports the cloud features worth ~16.5 points of accuracy and the distances ~9.1.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...p2gi import schemas_for
from ...p2gi.training import fit_posture_decoder
from .p2gi_data import Dataset

__all__ = ["ablations", "rule_based_posture"]

CLASSES = ("power", "precision", "lateral")


def rule_based_posture(x: np.ndarray, lateral_index: int = 4 + 15) -> np.ndarray:
    """The rule baseline on posture inputs (B, 32): class names."""
    cx, cy = x[:, 0], x[:, 1]
    lateral_seen = x[:, lateral_index] < 60.0
    out = np.where(cx < 45.0, "power", "precision").astype(object)
    out[(cy > 30.0) & lateral_seen] = "lateral"
    return out


def ablations(train: Dataset, test: Dataset, *, seed: int, max_iter: int = 80) -> dict[str, Any]:
    """Accuracy of each variant on ``test`` after training on ``train`` (see the module docstring)."""
    ps, _ = schemas_for()
    xtr, ytr, _, _ = train.arrays()
    xte, yte, _, _ = test.arrays()
    n = len(ps.sensors)
    cloud = np.zeros(ps.size, dtype=bool)
    cloud[:15] = True
    dist = np.zeros(ps.size, dtype=bool)
    dist[15:15 + n] = True
    out: dict[str, Any] = {"train_samples": len(xtr), "test_samples": len(xte)}
    for name, mask in (("full", None), ("no_point_cloud", cloud), ("no_distances", dist)):
        a, b = xtr.copy(), xte.copy()
        if mask is not None:
            a[:, mask] = 0.0
            b[:, mask] = 0.0
        model = fit_posture_decoder(a, ytr, ps, seed=seed, max_iter=max_iter)
        pred = np.array(CLASSES)[model.predict_proba(b).argmax(axis=1)]
        out[name] = {"posture_accuracy": round(float(np.mean(pred == np.array(yte))), 4)}
    out["rule_based"] = {"posture_accuracy": round(float(np.mean(rule_based_posture(xte) == np.array(yte))), 4)}
    out["paper_drop"] = {"no_point_cloud": 0.165, "no_distances": 0.091}
    return out
