"""The P2GI features as main computed them before the in-place rewrite (c819785): the
straightforward reference that ``test_speed_features.py`` holds the fast code to, bit for bit."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

F = NDArray[np.float64]


def cloud_pca_reference(points_m: ArrayLike) -> tuple[F, F, F]:
    """main's ``cloud_pca`` before its dispatch-free rewrite (c819785)."""
    p = np.asarray(points_m, dtype=np.float64).reshape(-1, 3) * 1000.0
    if len(p) == 0:
        return np.zeros(3), np.eye(3), np.zeros(3)
    centre = p.mean(axis=0)
    if len(p) < 2:
        return centre, np.eye(3), np.zeros(3)
    cov = (p - centre).T @ (p - centre) / len(p)
    evals, evecs = np.linalg.eigh(cov)
    order = np.argsort(evals)[::-1]
    vecs = evecs[:, order].T.copy()
    signs = np.where(vecs.sum(axis=1) < 0, -1.0, 1.0)
    vecs *= signs[:, None]
    return centre, vecs, np.sqrt(np.clip(evals[order], 0.0, None))


def posture_features_reference(points_hand_m: ArrayLike, distance_mm: ArrayLike, grasp_phase: float,
                               max_range_mm: float = 100.0) -> F:
    """main's ``posture_features`` before it wrote its layout in place (c819785)."""
    centre, vecs, sd = cloud_pca_reference(points_hand_m)
    d = np.asarray(distance_mm, dtype=np.float64)
    d = np.where(np.isfinite(d), np.minimum(d, max_range_mm), max_range_mm)
    pcs = np.concatenate([np.append(vecs[k], sd[k]) for k in range(3)])
    return np.concatenate([centre, pcs, d, [float(np.clip(grasp_phase, 0.0, 1.0))]])
