"""The field-of-view cone of a simulated proximity sensor as a bundle of rays."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["cone_directions"]


def cone_directions(direction: NDArray[np.float64], full_angle_deg: float, ring: int) -> NDArray[np.float64]:
    """(1 + ring, 3) unit rays of a sensor's cone: the central ray, then ``ring`` rays on the
    cone's edge (half the full angle off the centre), evenly spaced around it."""
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    if ring <= 0 or full_angle_deg <= 0:
        return d[None, :]
    helper = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(d, helper)
    u /= np.linalg.norm(u)
    v = np.cross(d, u)
    half = math.radians(full_angle_deg) / 2.0
    phi = 2.0 * math.pi * np.arange(ring) / ring
    edge = math.cos(half) * d + math.sin(half) * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v)
    return np.vstack([d[None, :], edge])
