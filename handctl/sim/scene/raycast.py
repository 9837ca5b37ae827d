"""Exact ray casting against the scene's primitives, vectorised over rays.

Rays are ``o + t d`` with ``|d| = 1``; each function returns the nearest ``t >= 0`` per ray
(``inf`` for a miss, ``0`` when the ray starts inside the solid). Coordinates come as
separate ``x, y, z`` arrays rather than one ``(N, 3)`` array: element-wise arithmetic on
1-D arrays avoids the axis reductions that made an ``(N, 3)`` version 4-5x slower.
Primitives are solids, so "inside" is well defined; the table is the half-space below its
top plane. Every function is element-wise with numpy broadcasting, so origins may come once
per sensor against directions per cone ray, and sizes as arrays (several primitives of a
kind at once); the values do not depend on the shapes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["ray_halfspace_z", "ray_sphere", "ray_sphere_centred", "ray_spheres", "ray_capped_cylinders", "ray_boxes", "ray_capped_cylinder", "ray_box", "Rays", "EPS"]

F = NDArray[np.float64]
Rays = tuple[F, F, F, F, F, F]  # ox, oy, oz, dx, dy, dz
EPS = 1e-12  # below this a direction component counts as parallel
_INF = np.inf


def ray_halfspace_z(oz: F, dz: F, top: float) -> F:
    """Distance to the solid ``z <= top`` (the table): ``(top - oz) / dz`` going down."""
    down = dz < -EPS
    # not going down: divide by -1 instead (no division by zero), then replace by inf
    t = np.where(down, (top - oz) / np.where(down, dz, -1.0), _INF)
    inside = oz <= top
    if np.count_nonzero(inside):  # a ray starting in the table: rare, so tested first
        t = np.where(inside, 0.0, t)
    return t


def ray_sphere(ox: F, oy: F, oz: F, dx: F, dy: F, dz: F, cx: float, cy: float, cz: float, r: float | F) -> F:
    """Sphere of centre ``c`` and radius ``r``: ``t = -b - sqrt(b^2 - k)``."""
    return ray_sphere_centred(ox - cx, oy - cy, oz - cz, dx, dy, dz, r)


def ray_sphere_centred(px: F, py: F, pz: F, dx: F, dy: F, dz: F, r: float | F) -> F:
    """:func:`ray_sphere` with the origins already relative to the centre (``p = o - c``);
    any shapes that broadcast (a bundle's origin once per sensor, its cone rays per ray)."""
    b = px * dx + py * dy + pz * dz
    k = px * px + py * py + pz * pz - r * r
    disc = b * b - k
    root = np.sqrt(np.maximum(disc, 0.0))
    nb = -b
    hit = (disc >= 0.0) & (nb + root >= 0.0)
    return np.where(hit, np.maximum(nb - root, 0.0), _INF)


def _slab(o: F, d: F, lo: float | F, hi: float | F) -> tuple[F, F]:
    """Entry and exit ``t`` of the slab ``lo <= o + t d <= hi`` (parallel rays handled)."""
    par = np.abs(d) < EPS
    if not np.count_nonzero(par):  # the usual case: the same arithmetic without the masking
        inv = 1.0 / d  # no component is zero: nothing to silence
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


def ray_capped_cylinder(px: F, py: F, pz: F, dx: F, dy: F, dz: F, r: float | F, h: float | F) -> F:
    """Solid cylinder ``x^2 + y^2 <= r^2, 0 <= z <= h`` in its own frame (rays already
    transformed into it): the side interval intersected with the cap slab."""
    a = dx * dx + dy * dy
    b = px * dx + py * dy
    k = px * px + py * py - r * r
    disc = b * b - a * k
    axial = a < EPS
    root = np.sqrt(np.maximum(disc, 0.0))
    c_enter, c_leave = _slab(pz, dz, 0.0, h)
    if not np.count_nonzero(axial):  # the usual case: no ray along the axis, fewer masks, same values
        inv_a = 1.0 / a
        nb = -b
        # a ray missing the side (disc < 0) gets an empty side interval: here it is dropped
        # by the hit mask instead, which leaves every other ray's arithmetic as it was
        enter = np.maximum((nb - root) * inv_a, c_enter)
        leave = np.minimum((nb + root) * inv_a, c_leave)
        hit = (enter <= leave) & (leave >= 0.0) & (disc >= 0.0)
        return np.where(hit, np.maximum(enter, 0.0), _INF)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_a = 1.0 / np.where(axial, 1.0, a)
    s_enter = (-b - root) * inv_a
    s_leave = (-b + root) * inv_a
    miss_side = ~axial & (disc < 0.0)
    # a ray along the axis is inside the side surface for all t, or never
    s_enter = np.where(axial, np.where(k <= 0.0, -_INF, _INF), np.where(miss_side, _INF, s_enter))
    s_leave = np.where(axial, np.where(k <= 0.0, _INF, -_INF), np.where(miss_side, -_INF, s_leave))
    return _interval_hit(np.maximum(s_enter, c_enter), np.minimum(s_leave, c_leave))


def ray_box(px: F, py: F, pz: F, dx: F, dy: F, dz: F, lo: tuple[float | F, float | F, float | F],
            hi: tuple[float | F, float | F, float | F]) -> F:
    """Solid axis-aligned box ``lo <= p <= hi`` in its own frame: the slab method."""
    ex, lx = _slab(px, dx, lo[0], hi[0])
    ey, ly = _slab(py, dy, lo[1], hi[1])
    ez, lz = _slab(pz, dz, lo[2], hi[2])
    return _interval_hit(np.maximum(np.maximum(ex, ey), ez), np.minimum(np.minimum(lx, ly), lz))


# -- stacks of primitives of one kind against a ray bundle ---------------------------------
# Component-major arrays: origins (3, P, 1, B, S) in each primitive's frame (one per sensor:
# a cone's rays share it), directions (3, P, C, B, S) or (3, 1, C, B, S); sizes (P, 1, 1, 1).
# The x and y (and z) components sit in one block, so an operation common to them is one
# call. Each value is computed by the same operations, in the same order, as the per-ray
# functions above; a bundle with a ray parallel to a face or an axis goes through those.


def ray_spheres(p: F, d: F, r: F) -> F:
    """Spheres: ``p`` the origins relative to the centres (3, P, 1, B, S), ``d`` (3, 1, C, B, S)."""
    pd = p * d
    b = pd[0] + pd[1]
    b += pd[2]
    pp = p * p
    k = pp[0] + pp[1]
    k += pp[2]
    k -= r * r
    disc = b * b - k
    root = np.sqrt(np.maximum(disc, 0.0))
    nb = -b
    hit = (disc >= 0.0) & (nb + root >= 0.0)
    return np.where(hit, np.maximum(nb - root, 0.0), _INF)


def ray_capped_cylinders(p: F, d: F, r: F, caps: F) -> F:
    """Capped cylinders: local origins ``p`` (3, P, 1, B, S), directions ``d`` (3, P, C, B, S),
    radii ``r`` and ``caps`` (2, P, 1, 1, 1): the bottom (0) and top (the height) planes."""
    dxy = d[:2]
    sq = dxy * dxy
    a = sq[0] + sq[1]
    if np.count_nonzero(a < EPS) or np.count_nonzero(np.abs(d[2]) < EPS):
        return ray_capped_cylinder(p[0], p[1], p[2], d[0], d[1], d[2], r, caps[1])
    pxy = p[:2]
    pd = pxy * dxy
    b = pd[0] + pd[1]
    pp = pxy * pxy
    k = pp[0] + pp[1]
    k -= r * r
    disc = b * b - a * k
    root = np.sqrt(np.maximum(disc, 0.0))
    tz = (caps - p[2]) * (1.0 / d[2])  # (2, P, C, B, S): where the ray crosses each cap plane
    inv_a = 1.0 / a
    nb = -b
    enter = np.maximum((nb - root) * inv_a, np.minimum(tz[0], tz[1]))
    leave = np.minimum((nb + root) * inv_a, np.maximum(tz[0], tz[1]))
    t = np.maximum(enter, 0.0)
    # t <= leave is "enter <= leave and leave >= 0"; a ray missing the side has disc < 0
    return np.where((t <= leave) & (disc >= 0.0), t, _INF)


def ray_boxes(p: F, d: F, lo: F, hi: F) -> F:
    """Boxes ``lo <= x <= hi`` (3, P, 1, 1, 1) each in its frame: local origins ``p``
    (3, P, 1, B, S), directions ``d`` (3, P, C, B, S); the slab method on all axes at once."""
    if np.count_nonzero(np.abs(d) < EPS):
        return ray_box(p[0], p[1], p[2], d[0], d[1], d[2], (lo[0], lo[1], lo[2]), (hi[0], hi[1], hi[2]))
    inv = 1.0 / d
    t1 = (lo - p) * inv
    t2 = (hi - p) * inv
    near = np.minimum(t1, t2)
    far = np.maximum(t1, t2)
    enter = np.maximum(np.maximum(near[0], near[1]), near[2])
    leave = np.minimum(np.minimum(far[0], far[1]), far[2])
    t = np.maximum(enter, 0.0)
    return np.where(t <= leave, t, _INF)
