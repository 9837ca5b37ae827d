"""The object model the planner closes on: a ball, or a rod of finite length.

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
  each side at 100 mm), so it stays a ball; a cylinder scanned along its length is a rod.

Measured on the tuning seeds (same trials, shipped baseline decoders; training-task
failures of 96): infinite rods 35, balls only 20, capsules without the length test 25,
with it 17 (ratio 1 to 2 give 17, 0.75 gives 21, 3 gives 19; an infinite rod with the
length test 19).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["rod_of", "ELONGATION", "MIN_LENGTH_RATIO"]

F = NDArray[np.float64]
#: a cloud may be a rod when its first principal spread is this many times its second
ELONGATION = 1.8
#: ... and when its half-length along that axis is at least this many estimated diameters
MIN_LENGTH_RATIO = 1.0


def rod_of(points_hand_m: F, posture_input: F, size_m: float,
           min_length_ratio: float = MIN_LENGTH_RATIO) -> tuple[F | None, float]:
    """``(axis, half_length_m)`` of the rod the planner should close on, or ``(None, inf)``
    for a ball (see the module docstring).

    :param points_hand_m: (N, 3) the object points the features were computed from (hand
        frame, m), N >= 1.
    :param posture_input: the posture input of the same cloud
        (:func:`~handctl.p2gi.features.posture_features`: centre in mm at 0..2, the first
        principal axis at 3..5 and its spread, mm, at 6, the second spread at 10).
    :param size_m: the estimated (tracked) diameter, m.
    :param min_length_ratio: the half-length a rod needs, in diameters (>= 0).
    """
    pin = posture_input
    if not float(pin[6]) > ELONGATION * max(float(pin[10]), 1e-6):
        return None, math.inf
    axis = pin[3:6]
    rel = points_hand_m - pin[:3] * 1e-3
    along = rel @ (axis / (math.sqrt(float(axis.dot(axis))) or 1.0))
    half = float(np.max(np.abs(along)))
    if half < min_length_ratio * max(float(size_m), 0.0):
        return None, math.inf
    return axis, half
