"""Exact ray casting against the scene's primitives, vectorised over rays.

Rays are ``o + t d`` with ``|d| = 1``; each function returns the nearest ``t >= 0`` per ray
(``inf`` for a miss, ``0`` when the ray starts inside the solid). Coordinates come as
separate ``x, y, z`` arrays rather than one ``(N, 3)`` array: element-wise arithmetic on
1-D arrays avoids the axis reductions that made an ``(N, 3)`` version 4-5x slower.
Primitives are solids, so "inside" is well defined; the table is the half-space below its
top plane.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["ray_halfspace_z", "ray_sphere", "ray_capped_cylinder", "ray_box", "Rays", "EPS"]

F = NDArray[np.float64]
Rays = tuple[F, F, F, F, F, F]  # ox, oy, oz, dx, dy, dz
EPS = 1e-12  # below this a direction component counts as parallel
_INF = np.inf


def ray_halfspace_z(oz: F, dz: F, top: float) -> F:
    """Distance to the solid ``z <= top`` (the table): ``(top - oz) / dz`` going down."""
    inside = oz <= top
    down = dz < -EPS
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (top - oz) / np.where(down, dz, -1.0)
    return np.where(inside, 0.0, np.where(down, t, _INF))


def ray_sphere(ox: F, oy: F, oz: F, dx: F, dy: F, dz: F, cx: float, cy: float, cz: float, r: float) -> F:
    """Sphere of centre ``c`` and radius ``r``: ``t = -b - sqrt(b^2 - k)``."""
    px, py, pz = ox - cx, oy - cy, oz - cz
    b = px * dx + py * dy + pz * dz
    k = px * px + py * py + pz * pz - r * r
    disc = b * b - k
    root = np.sqrt(np.maximum(disc, 0.0))
    t_out = -b + root
    hit = (disc >= 0.0) & (t_out >= 0.0)
    return np.where(hit, np.maximum(-b - root, 0.0), _INF)


def _slab(o: F, d: F, lo: float, hi: float) -> tuple[F, F]:
    """Entry and exit ``t`` of the slab ``lo <= o + t d <= hi`` (parallel rays handled)."""
    par = np.abs(d) < EPS
    if not par.any():  # the usual case: the same arithmetic without the masking
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d
        t1 = (lo - o) * inv
        t2 = (hi - o) * inv
        return np.minimum(t1, t2), np.maximum(t1, t2)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.where(par, 1.0, d)
    t1 = (lo - o) * inv
    t2 = (hi - o) * inv
    inside = (o >= lo) & (o <= hi)
    enter = np.where(par, np.where(inside, -_INF, _INF), np.minimum(t1, t2))
    leave = np.where(par, np.where(inside, _INF, -_INF), np.maximum(t1, t2))
    return enter, leave


def _interval_hit(enter: F, leave: F) -> F:
    return np.where((enter <= leave) & (leave >= 0.0), np.maximum(enter, 0.0), _INF)


def ray_capped_cylinder(px: F, py: F, pz: F, dx: F, dy: F, dz: F, r: float, h: float) -> F:
    """Solid cylinder ``x^2 + y^2 <= r^2, 0 <= z <= h`` in its own frame (rays already
    transformed into it): the side interval intersected with the cap slab."""
    a = dx * dx + dy * dy
    b = px * dx + py * dy
    k = px * px + py * py - r * r
    disc = b * b - a * k
    axial = a < EPS
    root = np.sqrt(np.maximum(disc, 0.0))
    c_enter, c_leave = _slab(pz, dz, 0.0, h)
    if not axial.any():  # the usual case: no ray along the axis, fewer masks, same values
        inv_a = 1.0 / a
        miss_side = disc < 0.0
        s_enter = np.where(miss_side, _INF, (-b - root) * inv_a)
        s_leave = np.where(miss_side, -_INF, (-b + root) * inv_a)
        return _interval_hit(np.maximum(s_enter, c_enter), np.minimum(s_leave, c_leave))
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_a = 1.0 / np.where(axial, 1.0, a)
    s_enter = (-b - root) * inv_a
    s_leave = (-b + root) * inv_a
    miss_side = ~axial & (disc < 0.0)
    # a ray along the axis is inside the side surface for all t, or never
    s_enter = np.where(axial, np.where(k <= 0.0, -_INF, _INF), np.where(miss_side, _INF, s_enter))
    s_leave = np.where(axial, np.where(k <= 0.0, _INF, -_INF), np.where(miss_side, -_INF, s_leave))
    return _interval_hit(np.maximum(s_enter, c_enter), np.minimum(s_leave, c_leave))


def ray_box(px: F, py: F, pz: F, dx: F, dy: F, dz: F, lo: tuple[float, float, float],
            hi: tuple[float, float, float]) -> F:
    """Solid axis-aligned box ``lo <= p <= hi`` in its own frame: the slab method."""
    ex, lx = _slab(px, dx, lo[0], hi[0])
    ey, ly = _slab(py, dy, lo[1], hi[1])
    ez, lz = _slab(pz, dz, lo[2], hi[2])
    return _interval_hit(np.maximum(np.maximum(ex, ey), ez), np.minimum(np.minimum(lx, ly), lz))
