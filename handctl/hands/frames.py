"""Rigid transforms as plain numpy: rotations, quaternions (scalar last) and poses.

A pose is a pair ``(R (3, 3), p (3,))`` mapping local coordinates ``x`` to parent
coordinates ``R @ x + p``. Quaternions follow :class:`handctl.types.Pose`: ``(x, y, z, w)``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError

__all__ = ["rot_x", "rot_y", "rot_z", "rot_rpy", "rot_axis_angle", "quat_from_matrix", "matrix_from_quat",
           "frame_from_axes", "Mat3", "Vec3"]

Mat3 = NDArray[np.float64]
Vec3 = NDArray[np.float64]


def rot_x(a: float) -> Mat3:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> Mat3:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> Mat3:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_rpy(roll: float, pitch: float, yaw: float) -> Mat3:
    """URDF fixed-axis roll-pitch-yaw: ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``."""
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def rot_axis_angle(axis: ArrayLike, angle: float) -> Mat3:
    """Rotation by ``angle`` rad about ``axis`` (normalised here; Rodrigues' formula)."""
    a = np.asarray(axis, dtype=np.float64)
    n = float(np.linalg.norm(a))
    if n == 0.0:
        raise ConfigError("rotation axis must be non-zero")
    a = a / n
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def frame_from_axes(x: ArrayLike, y_hint: ArrayLike) -> Mat3:
    """A rotation whose first column is ``x`` and whose second is ``y_hint`` made
    orthogonal to it (Gram-Schmidt); the third completes a right-handed frame.

    :raises ValueError: when the vectors are (nearly) parallel.
    """
    xv = np.asarray(x, dtype=np.float64)
    xv = xv / np.linalg.norm(xv)
    yv = np.asarray(y_hint, dtype=np.float64)
    yv = yv - xv * float(xv @ yv)
    n = float(np.linalg.norm(yv))
    if n < 1e-9:
        raise ConfigError("frame_from_axes: x and y_hint are parallel")
    yv = yv / n
    return np.column_stack([xv, yv, np.cross(xv, yv)])


def quat_from_matrix(r: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternion ``(x, y, z, w)`` with ``w >= 0`` of a rotation matrix."""
    m = np.asarray(r, dtype=np.float64)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = np.array([(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s])
    else:
        i = int(np.argmax([m[0, 0], m[1, 1], m[2, 2]]))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + m[i, i] - m[j, j] - m[k, k], 1e-300))
        q = np.zeros(4)
        q[i] = 0.25 * s
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
        q[3] = (m[k, j] - m[j, k]) / s
    q /= np.linalg.norm(q)
    return q if q[3] >= 0 else -q


def matrix_from_quat(q: ArrayLike) -> Mat3:
    """Rotation matrix of a quaternion ``(x, y, z, w)`` (normalised here)."""
    a = np.asarray(q)
    if a.dtype == np.float64:
        # np.linalg.norm's own steps (a dot product of the raveled vector, then its square
        # root), and the products in Python floats: the same doubles, a fifth of the time
        flat = a.ravel(order="K")
        n = math.sqrt(flat.dot(flat))
    else:
        n = float(np.linalg.norm(a))
    x, y, z, w = (np.asarray(a, dtype=np.float64) / n).tolist()
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
