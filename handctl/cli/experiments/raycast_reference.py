"""A straightforward reference for the scene's ray casting, the baseline of ``bench proximity``.

:func:`reference_true_distances` computes what :meth:`Scene.true_distances
<handctl.sim.scene.scene.Scene.true_distances>` does, one sensor at a time: the sensor's
cone rays cast against the table and each object in turn, the minimum taken in Python.
It uses the same primitives, so its distances are bit-identical
(``tests/scene/test_raycast.py`` checks it); what it lacks is the vectorisation over all
sensors of a frame. The bench times both in the same run and reports the ratio.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["reference_true_distances"]


def reference_true_distances(scene: Any, t: float) -> np.ndarray:
    """(S,) distances at time ``t`` s, m (``inf``: nothing hit), sensor by sensor (the
    default model: table and objects, no self-occlusion)."""
    rot, pos = scene.hand_pose(t)
    rays = scene.sensor_rays(rot, pos, scene.joint_angles(t))
    out = np.empty(rays.shape[1])
    for s in range(rays.shape[1]):
        one = [np.ascontiguousarray(a[0, s]) for a in (rays.ox, rays.oy, rays.oz, rays.dx, rays.dy, rays.dz)]
        out[s] = float(np.min(scene.cast(*one)))
    return out
