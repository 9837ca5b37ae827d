"""The cursor's grasp geometry as it was before it was made faster (issue 16 part 6)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray


def unit_reference(v: ArrayLike) -> NDArray[np.float64]:
    a = np.asarray(v, dtype=np.float64)
    return a / float(np.linalg.norm(a))


def angle_deg_reference(a: ArrayLike, b: ArrayLike) -> float:
    return math.degrees(math.acos(float(np.clip(np.dot(unit_reference(a), unit_reference(b)), -1.0, 1.0))))


def rotate_about_object_reference(direction: ArrayLike, rx_deg: float, rz_deg: float) -> NDArray[np.float64]:
    ax, az = math.radians(rx_deg), math.radians(rz_deg)
    rx = np.array([[1, 0, 0], [0, math.cos(ax), -math.sin(ax)], [0, math.sin(ax), math.cos(ax)]])
    rz = np.array([[math.cos(az), -math.sin(az), 0], [math.sin(az), math.cos(az), 0], [0, 0, 1]])
    return np.asarray(rz @ rx @ unit_reference(direction))


def rotation_plan_reference(base: tuple[float, float, float], demo_rx: float, demo_rz: float, desired: NDArray[np.float64],
                            step: float = 5.0) -> tuple[float, float]:
    best = None
    for rx in np.arange(0.0, 360.0, step):
        for rz in np.arange(0.0, 360.0, step):
            ang = angle_deg_reference(rotate_about_object_reference(base, rx, rz), desired)
            turn = (rx - demo_rx) % 360 + (rz - demo_rz) % 360
            key = (round(ang / 5.0), turn, float(rx), float(rz))
            if best is None or key < best:
                best = key
    assert best is not None
    return best[2], best[3]
