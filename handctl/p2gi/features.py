"""Decoder inputs (seed 000, section II-D), for N sensors and M joints.

Posture input (``3 + 12 + N + 1``; 32 on the 16-sensor hand):

* the cloud's centre in the hand frame (mm), 3;
* its three principal vectors (unit, hand frame) each with its value (the standard
  deviation along it, mm), ``3 x 4``, largest first; a vector's sign is chosen so its
  component sum is >= 0 (PCA gives either sign, a decoder needs one);
* the N sensor distances (mm; a sensor with no target reads the range limit), N;
* the grasp phase, 0 open .. 1 closed, 1.

Shape input (``3 + 12 + N + 1 + M``; 48): the posture input then the M joint angles (rad).
The joint angles never enter the posture decoder: they follow its own earlier decisions,
so a posture decoder fed them learns to repeat itself (seed 000).

The cloud is the map's object cloud after the support rule (:mod:`handctl.p2gi.segment`):
schema version 2; version 1 models were trained on the uncut cloud and are refused.
An empty cloud gives a zero centre and zero principal values (so does a single point).
:class:`FeatureSchema` names every column; it is stored with every model and checked
against the hand it is used on.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field

__all__ = ["FeatureSchema", "cloud_pca", "posture_features", "shape_features", "FEATURE_SCHEMA_VERSION"]

F = NDArray[np.float64]
FEATURE_SCHEMA_VERSION = 2


class FeatureSchema(BaseModel):
    """The layout of a feature vector.

    :ivar kind: ``"posture"`` or ``"shape"``.
    :ivar sensors: sensor names, in frame order (N).
    :ivar joints: joint names (M; empty for the posture input).
    :ivar max_range_mm: the distance written for a sensor with no target, mm.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    version: int = FEATURE_SCHEMA_VERSION
    kind: Literal["posture", "shape"]
    sensors: tuple[str, ...] = Field(min_length=1)
    joints: tuple[str, ...] = ()
    max_range_mm: float = 100.0

    @property
    def names(self) -> tuple[str, ...]:
        """Column names, in order."""
        cols = ["centre_x_mm", "centre_y_mm", "centre_z_mm"]
        for k in (1, 2, 3):
            cols += [f"pc{k}_x", f"pc{k}_y", f"pc{k}_z", f"pc{k}_sd_mm"]
        cols += [f"d_{s}_mm" for s in self.sensors]
        cols.append("grasp_phase")
        if self.kind == "shape":
            cols += [f"q_{j}_rad" for j in self.joints]
        return tuple(cols)

    @property
    def size(self) -> int:
        return len(self.names)

    @classmethod
    def for_hand(cls, kind: Literal["posture", "shape"], sensors: tuple[str, ...], joints: tuple[str, ...],
                 max_range_mm: float = 100.0) -> FeatureSchema:
        return cls(kind=kind, sensors=tuple(sensors), joints=tuple(joints) if kind == "shape" else (),
                   max_range_mm=max_range_mm)


def cloud_pca(points_m: ArrayLike) -> tuple[F, F, F]:
    """``(centre (3,) mm, vectors (3, 3) rows largest first, sd (3,) mm)`` of a cloud.

    Fewer than two points give zero values (and the axes of the hand frame).
    """
    p = np.asarray(points_m, dtype=np.float64).reshape(-1, 3) * 1000.0
    n = len(p)
    if n == 0:
        return np.zeros(3), np.eye(3), np.zeros(3)
    # np.mean's own steps (a sum over the rows, divided by the count), without its dispatch
    centre = np.add.reduce(p, axis=0) / n
    if n < 2:
        return centre, np.eye(3), np.zeros(3)
    rel = p - centre
    cov = rel.T @ rel / n
    evals, evecs = np.linalg.eigh(cov)
    order = np.argsort(evals)[::-1]
    vecs = evecs[:, order].T.copy()
    signs = np.where(vecs.sum(axis=1) < 0, -1.0, 1.0)
    vecs *= signs[:, None]
    # np.clip(x, 0, None) is np.maximum(x, 0) (numpy's own _clip for a missing upper bound)
    return centre, vecs, np.sqrt(np.maximum(evals[order], 0.0))


def posture_features(points_hand_m: ArrayLike, distance_mm: ArrayLike, grasp_phase: float,
                     max_range_mm: float = 100.0) -> F:
    """The posture input (``16 + N``,) of one instant; see the module docstring.

    :param points_hand_m: (K, 3) object points in the hand frame, m.
    :param distance_mm: (N,) distances, ``nan`` where a sensor sees nothing.
    :param grasp_phase: 0 open .. 1 closed.
    """
    centre, vecs, sd = cloud_pca(points_hand_m)
    d = np.asarray(distance_mm, dtype=np.float64)
    n = d.shape[0]
    # the layout written in place: centre, the three (vector, sd) rows, distances, phase
    out = np.empty(16 + n)
    out[:3] = centre
    pcs = out[3:15].reshape(3, 4)
    pcs[:, :3] = vecs
    pcs[:, 3] = sd
    out[15:15 + n] = np.where(np.isfinite(d), np.minimum(d, max_range_mm), max_range_mm)
    # np.clip on one float, as Python: NaN and -0.0 come through as they do there
    out[15 + n] = min(max(float(grasp_phase), 0.0), 1.0)
    return out


def shape_features(posture_input: ArrayLike, joints_rad: ArrayLike) -> F:
    """The shape input: the posture input followed by the M joint angles (rad)."""
    return np.concatenate([np.asarray(posture_input, dtype=np.float64), np.asarray(joints_rad, dtype=np.float64)])
