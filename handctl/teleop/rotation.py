"""Orientation helpers: the paper's (alpha, beta, gamma) angles and scalar-last quaternions.

The tracker gives the wrist orientation as three angles (alpha, beta, gamma), rad; here
they are intrinsic rotations about z, then y, then x (``R = Rz(alpha) Ry(beta) Rx(gamma)``,
the ZYX/yaw-pitch-roll convention, scipy's ``Rotation.from_euler("ZYX", ...)``).
Quaternions are ``(x, y, z, w)``, scalar last, as everywhere in handctl.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["quat_from_euler", "euler_from_quat", "quat_angle", "quat_slerp", "quat_mul", "quat_conj"]

F = NDArray[np.float64]


def quat_from_euler(alpha: float, beta: float, gamma: float) -> F:
    """Unit quaternion (x, y, z, w) of ``Rz(alpha) Ry(beta) Rx(gamma)``, angles in rad."""
    ca, sa = math.cos(alpha / 2), math.sin(alpha / 2)
    cb, sb = math.cos(beta / 2), math.sin(beta / 2)
    cg, sg = math.cos(gamma / 2), math.sin(gamma / 2)
    return np.array([ca * cb * sg - sa * sb * cg,
                     ca * sb * cg + sa * cb * sg,
                     sa * cb * cg - ca * sb * sg,
                     ca * cb * cg + sa * sb * sg])


def euler_from_quat(q: ArrayLike) -> F:
    """(alpha, beta, gamma), rad, of a unit quaternion; beta in [-pi/2, pi/2]."""
    x, y, z, w = np.asarray(q, dtype=np.float64)
    alpha = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    beta = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    gamma = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    return np.array([alpha, beta, gamma])


def quat_mul(a: ArrayLike, b: ArrayLike) -> F:
    """Hamilton product ``a b`` of scalar-last quaternions."""
    ax, ay, az, aw = np.asarray(a, dtype=np.float64)
    bx, by, bz, bw = np.asarray(b, dtype=np.float64)
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


def quat_conj(q: ArrayLike) -> F:
    x, y, z, w = np.asarray(q, dtype=np.float64)
    return np.array([-x, -y, -z, w])


def quat_angle(a: ArrayLike, b: ArrayLike) -> float:
    """Rotation angle between two unit quaternions, rad, in [0, pi]."""
    # atan2 of the relative rotation, not acos of the dot product: exact for tiny angles
    rel = quat_mul(b, quat_conj(a))
    return 2.0 * math.atan2(float(np.linalg.norm(rel[:3])), abs(float(rel[3])))


def quat_slerp(a: ArrayLike, b: ArrayLike, fraction: float) -> F:
    """The rotation ``fraction`` (0..1) of the way from ``a`` to ``b`` along the shorter arc."""
    qa = np.asarray(a, dtype=np.float64)
    qb = np.asarray(b, dtype=np.float64)
    d = float(np.dot(qa, qb))
    if d < 0:
        qb, d = -qb, -d
    if d > 1.0 - 1e-12:
        q = qa + fraction * (qb - qa)
        return np.asarray(q / np.linalg.norm(q))
    theta = math.acos(d)
    s = math.sin(theta)
    q = (math.sin((1 - fraction) * theta) / s) * qa + (math.sin(fraction * theta) / s) * qb
    return np.asarray(q / np.linalg.norm(q))
