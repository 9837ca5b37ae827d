"""The object model the planner closes on: a ball, a rod of finite length, or a slab.

The planner (:mod:`handctl.p2gi.planning`) models the tracked object as a ball of the
estimated size or as a rod of that diameter along the cloud's first principal axis. Until
this module the rule was "a rod of *infinite* length whenever the cloud's first principal
spread is 1.8 times its second", and that was wrong for what the sensors see on a pinch:
a precision pinch of a sphere scans a strip across the sphere's facing side, the strip is
elongated (often along the pinch direction itself), and an infinite rod along it passes
through the index and the thumb of the precision pre-shape 50-100 mm from the sphere. The
planner then put their "contact" at the widest pre-shape (closure 0), planned no closing
for them, and the fingers never reached the real sphere although the tracked centre was
within ~10 mm of the truth (tuning seeds 21-22, subjects 1-3, trial 0: 35 of 96 training
trials failed, 12 of them precision pinches of the spheres and the 50 mm cylinder with no
finger touching; ``p2gi_diagnose.failure_causes``).

:func:`rod_of` makes the rod a matter of evidence:

* **length**: the rod's half-length is the largest distance of an object point from the
  cloud's centre along the axis (what the sensors actually saw), and the planner treats it
  as a capsule (that segment around the tracked centre, swept by the estimated radius), so
  nothing is assumed beyond the scanned stretch;
* **a rod at all**: only when that half-length is at least ``min_length_ratio`` (1) times
  the estimated diameter, i.e. the scan runs at least two diameters along the axis. A
  strip across a ball cannot be longer than the ball's chord plus the cone blur (~20 mm
  each side at 100 mm), so it stays a ball; a cylinder scanned along its length is a rod;
* **a slab**: a flat cloud (its second principal spread ``ELONGATION`` times its third)
  whose half-width along the second axis is at least ``slab_ratio`` (2) estimated
  thicknesses is a slab of that thickness, as long and as wide as the scan (the planner
  clips along both axes). As a ball of its 10 mm thickness the plate of a power grasp let
  the middle finger pre-close into the plate's broad face (5 of the 6 power grasps of the
  plate failed the aperture test, the other fingers 36-40 mm clear).

Measured on the tuning seeds (seeds 21-22 x subjects 1-3, trial 0, 96 training-task
trials; failures): infinite rods 35, balls only 20, capsules without the length test 25,
with it 17 (ratio 1 to 2 give 17, 0.75 gives 21, 3 gives 19; an infinite rod with the
length test 19), all with the previously shipped decoders; with the decoders retrained
on capsules, 17, and with the slab 12 (slab ratio 1: 13, 1.5: 14, 2: 12, 3: 14, 4: 18).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["rod_of", "minus_along", "ELONGATION", "MIN_LENGTH_RATIO", "SLAB_RATIO", "BALL"]

F = NDArray[np.float64]
#: a cloud may be a rod when its first principal spread is this many times its second
ELONGATION = 1.8
#: ... and when its half-length along that axis is at least this many estimated diameters
MIN_LENGTH_RATIO = 1.0
#: a flat cloud (second spread this ELONGATION times its third) is a slab when its
#: half-width along the second axis is at least this many estimated thicknesses
SLAB_RATIO = 2.0
#: the object model of a cloud that is neither a rod nor a slab
BALL: tuple[None, float, None, float] = (None, math.inf, None, math.inf)


def rod_of(points_hand_m: F, posture_input: F, size_m: float,
           min_length_ratio: float = MIN_LENGTH_RATIO,
           slab_ratio: float = SLAB_RATIO) -> tuple[F | None, float, F | None, float]:
    """``(axis, half_length_m, plane_axis, plane_half_m)`` of the object the planner should
    close on (see the module docstring): :data:`BALL`, a rod (``plane_axis`` None) or a slab.

    :param points_hand_m: (N, 3) the object points the features were computed from (hand
        frame, m), N >= 1.
    :param posture_input: the posture input of the same cloud
        (:func:`~handctl.p2gi.features.posture_features`: centre in mm at 0..2, the first
        principal axis at 3..5 and its spread, mm, at 6, the second at 7..9 and 10, the
        third spread at 14).
    :param size_m: the estimated (tracked) diameter or thickness, m.
    :param min_length_ratio: the half-length a rod needs along its axis, in sizes (>= 0).
    :param slab_ratio: the half-width a slab needs along its second axis, in sizes (>= 0).
    """
    pin = posture_input
    elongated = float(pin[6]) > ELONGATION * max(float(pin[10]), 1e-6)
    flat = float(pin[10]) > ELONGATION * max(float(pin[14]), 1e-6)
    if not (elongated or flat):
        return BALL
    rel = points_hand_m - pin[:3] * 1e-3
    size = max(float(size_m), 0.0)
    halves = []
    for k in (0, 1):
        axis = pin[3 + 4 * k:6 + 4 * k]
        along = rel @ (axis / (math.sqrt(float(axis.dot(axis))) or 1.0))
        halves.append(float(np.max(np.abs(along))))
    if halves[0] < min_length_ratio * size:
        return BALL
    if flat and halves[1] >= slab_ratio * size:
        return pin[3:6], halves[0], pin[7:10], halves[1]
    if not elongated:
        return BALL
    return pin[3:6], halves[0], None, math.inf


def minus_along(rx: F, ry: F, rz: F, axis: ArrayLike, half_m: float) -> tuple[F, F, F]:
    """The planner's probe-to-centre components ``rx, ry, rz`` (each (P, K, 4), m) minus
    their part along ``axis`` clipped to ``half_m`` m: the slab's second axis, with the same
    arithmetic as the rod's axis in :meth:`~handctl.p2gi.planning.FingerPlanner.plan`."""
    b = np.asarray(axis, dtype=np.float64)
    b = b / (math.sqrt(float(b.dot(b))) or 1.0)
    rel = np.stack([rx, ry, rz], axis=-1)
    proj = np.clip((rel.reshape(-1, 3) @ b).reshape(rel.shape[:-1]), -half_m, half_m)
    bx, by, bz = b.tolist()
    return rx - proj * bx, ry - proj * by, rz - proj * bz
