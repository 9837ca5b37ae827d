"""Closing fingers onto an object: where each finger first touches it.

Each link is approximated by spheres on its axis (radius = half the link thickness, so
their palmar side is the link's palmar face) and the fingertip by its 12 mm sphere. A
finger closes along the straight joint-space line from ``q_from`` to ``q_to``; when a
link touches, the joints proximal to it lock and the distal joints keep closing (the
finger wraps), until the fingertip touches or the target is reached. Contact instants are
found on a grid and refined on ever finer grids bracketing the first touch, so a reported
contact lies on the surface to well under 0.1 mm.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...hands.kinematics import FINGERS, AllegroKinematics

__all__ = ["Contact", "close_fingers", "probe_points"]

F = NDArray[np.float64]
SDF = Callable[[F], F]
_GRID = 33
_REFINE = 4  # grid rounds: the contact instant to (1/32)^5 of the closing path


@dataclass(frozen=True)
class Contact:
    """A finger touching the object.

    :ivar finger: ``"index"`` .. ``"thumb"``.
    :ivar frame: the touching link's frame (1..3, 4 = fingertip sphere).
    :ivar point_m: (3,) world contact point on the object's surface.
    :ivar normal: (3,) outward surface normal there.
    """

    finger: str
    frame: int
    point_m: F
    normal: F


def _probes(kin: AllegroKinematics) -> list[tuple[NDArray[np.int64], F, F]]:
    """Per finger: frames, offsets along the links' z (m) and radii (m) of the probe spheres."""
    cached = _PROBE_CACHE.get(id(kin))
    if cached is not None and cached[0] is kin:
        return cached[1]
    out = []
    r_link, r_tip = kin.link_half_thickness_m, kin.tip_radius_m
    for f in range(4):
        probes = []
        for frame in (1, 2, 3):
            length = float(kin.link_lengths[f, frame - 1])
            fracs = (0.3,) if frame == 3 else (0.25, 0.5, 0.75, 1.0)
            probes += [(frame, fr * length, r_link) for fr in fracs]
        probes.append((4, 0.0, r_tip))
        out.append((np.array([p[0] for p in probes]), np.array([p[1] for p in probes]),
                    np.array([p[2] for p in probes])))
    _PROBE_CACHE[id(kin)] = (kin, out)
    return out


_PROBE_CACHE: dict[int, tuple[AllegroKinematics, list[tuple[NDArray[np.int64], F, F]]]] = {}


def probe_points(kin: AllegroKinematics, rot: F, pos: F, q: F, finger: int) -> tuple[F, F, NDArray[np.int64]]:
    """World centres (B, P, 3), radii (P,) and frames (P,) of a finger's probe spheres for
    joint vectors ``q`` (B, 16) and a hand pose ``(rot, pos)``."""
    frames, offs, radii = _probes(kin)[finger]
    f_rot, f_pos = kin.finger_frames(q, finger)  # forward(q) of this finger only, same bits
    r = f_rot[:, frames]  # (B, P, 3, 3)
    c_palm = f_pos[:, frames] + r[..., :, 2] * offs[None, :, None]
    return c_palm @ rot.T + pos, radii, frames


def close_fingers(kin: AllegroKinematics, rot: F, pos: F, q_from: F, q_to: F, sdf: SDF,
                  on_object: SDF | None = None, touch_m: float = 0.0) -> tuple[F, list[Contact]]:
    """Close every finger from ``q_from`` toward ``q_to`` until it touches.

    :param rot: (3, 3) and ``pos`` (3,): the palm frame in the world (fixed while closing).
    :param sdf: signed distance of world points to everything a finger can touch (objects
        and table), m.
    :param touch_m: a finger that found no contact while closing still counts as touching
        when a probe is this close to the object (m; for links whose box face sticks out
        beyond the probe spheres, e.g. the 13.75 mm radial face over 9.8 mm probes).
    :param on_object: signed distance to the grasped object only; contacts elsewhere (the
        table) stop the finger but are not reported. ``sdf`` when ``None``.
    :returns: the joint vector at contact (16,) and the contacts on the object.
    """
    obj = on_object if on_object is not None else sdf
    q = np.array(q_from, dtype=np.float64)
    contacts: list[Contact] = []
    grid = np.linspace(0.0, 1.0, _GRID)
    for f in range(4):
        sl = slice(4 * f, 4 * f + 4)
        first = 0
        for _stage in range(4):
            start = q[sl].copy()
            delta = np.where(np.arange(4) >= first, q_to[sl] - start, 0.0)
            if not np.any(delta):
                break

            def pen(c: F, start: F = start, delta: F = delta, sl: slice = sl, f: int = f) -> tuple[F, F, NDArray[np.int64]]:
                qb = np.repeat(q[None, :], len(c), axis=0)
                qb[:, sl] = start + c[:, None] * delta
                centres, radii, frames = probe_points(kin, rot, pos, qb, f)
                return sdf(centres) - radii, centres, frames

            p, _, frames = pen(grid)
            moving = frames >= first
            hit = np.flatnonzero((p[:, moving] <= 0.0).any(axis=1))
            if hit.size == 0:
                q[sl] = start + delta
                break
            i = int(hit[0])
            lo, hi = (grid[i - 1], grid[i]) if i > 0 else (0.0, 0.0)
            for _ in range(_REFINE if i > 0 else 0):
                # a finer grid inside the bracketing interval: 32x narrower per round
                sub = np.linspace(lo, hi, _GRID)
                ps = pen(sub)[0]
                k = int(np.flatnonzero((ps[:, moving] <= 0.0).any(axis=1))[0])
                lo, hi = (sub[k - 1], sub[k]) if k > 0 else (lo, sub[0])
            pc, centres, _ = pen(np.array([hi]))
            q[sl] = start + hi * delta
            j = int(np.flatnonzero(moving)[np.argmin(pc[0, moving])])
            frame = int(frames[j])
            centre = centres[0, j]
            d_obj = float(obj(centre[None, :])[0])
            d_all = float(sdf(centre[None, :])[0])
            if abs(d_obj - d_all) < 1e-9:  # the touching surface is the object, not the table
                n = _normal(obj, centre)
                contacts.append(Contact(FINGERS[f], frame, centre - n * d_obj, n))
            first = frame + 1 if frame < 4 else 4
            if first >= 4:
                break
        if not any(c.finger == FINGERS[f] for c in contacts) and touch_m > 0:
            # a finger that does not close (the curled index of a lateral pinch) touches
            # when its link surface is within touch_m of the object
            centres, radii, frames = probe_points(kin, rot, pos, q[None, :], f)
            gap = obj(centres[0]) - radii
            j = int(np.argmin(gap))
            if gap[j] <= touch_m:
                n = _normal(obj, centres[0, j])
                d = float(obj(centres[0, j][None, :])[0])
                contacts.append(Contact(FINGERS[f], int(frames[j]), centres[0, j] - n * d, n))
    return q, contacts


def _normal(sdf: SDF, p: F, h: float = 1e-6) -> F:
    g = np.array([float(sdf((p + h * e)[None, :])[0] - sdf((p - h * e)[None, :])[0]) for e in np.eye(3)])
    n = float(np.linalg.norm(g))
    return g / n if n > 0 else g
