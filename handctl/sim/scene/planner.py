"""Planning a reach-to-grasp trial for any object: where the hand ends, which way it
comes in, how wide it opens and where each finger touches.

Per posture: the hand orientation from the approach azimuth and palm pitch, the grasp
site (the palm face for a power grasp, the point between the index and thumb tips for a
precision pinch, the radial face of the curled index for a lateral pinch) placed on the
object by ray casting its depth, a search over extra pitch and yaw until the hand clears
the table and the palm clears every body, the finger contacts (:mod:`.contact`), an
aperture opened until the fingers do not brush the object on the way in, and a per-finger
closure schedule that never pushes a finger into the object while the hand still moves.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ...hands.frames import rot_axis_angle
from ...hands.kinematics import AllegroKinematics, default_kinematics
from .contact import Contact, close_fingers, probe_points
from .reach import GraspPosture, ReachTrial, SubjectStyle
from .shapes import SceneObject

__all__ = ["plan_reach", "approach_penetration", "PINCH_DEPTH"]

F = NDArray[np.float64]
_UP = np.array([0.0, 0.0, 1.0])


def _q(rows: list[list[float]]) -> F:
    return np.array(rows, dtype=np.float64).ravel()


# Joint-space pre-shapes per posture: rest, widest pre-shape and the closing target.
# Fingers [abd, mcp, pip, dip]; thumb [rotation, abd, mcp, ip] (rad, within limits).
_REST = _q([[0, 0.5, 0.5, 0.4]] * 3 + [[0.5, 0.3, 0.3, 0.3]])
_SHAPES: dict[GraspPosture, tuple[F, F]] = {
    GraspPosture.POWER: (_q([[0, 0.05, 0.1, 0.05]] * 3 + [[1.35, 0.0, 0.0, 0.0]]),
                         _q([[0, 1.61, 1.709, 1.618]] * 3 + [[1.35, 1.0, 1.644, 1.719]])),
    GraspPosture.PRECISION: (_q([[0, 0.9, -0.174, -0.2], [0, 1.2, 1.2, 1.0], [0, 1.3, 1.3, 1.1],
                                 [1.396, -0.025, -0.1, -0.162]]),
                             _q([[0, 1.61, 0.35, 0.2], [0, 1.2, 1.2, 1.0], [0, 1.3, 1.3, 1.1],
                                 [1.396, -0.025, 1.0, 0.2]])),
    GraspPosture.LATERAL: (_q([[0, 1.525, 1.134, 1.0], [0, 1.4, 1.4, 1.2], [0, 1.4, 1.4, 1.2], [0.263, 0.2, 0.2, -0.1]]),
                           _q([[0, 1.525, 1.134, 1.0], [0, 1.4, 1.4, 1.2], [0, 1.4, 1.4, 1.2], [0.263, 1.163, 1.644, 0.5]])),
}
# Posture geometry: default azimuth of the approach (deg from world +x) and palm pitch
# (deg, palm normal tilted down); subjects add their own offsets.
_AZIMUTH = {GraspPosture.POWER: 45.0, GraspPosture.PRECISION: 10.0, GraspPosture.LATERAL: 0.0}
PINCH_DEPTH = 1.0  # precision: object centre beyond the pinch point, in units of its depth
_PITCH = {GraspPosture.POWER: 0.0, GraspPosture.PRECISION: 30.0, GraspPosture.LATERAL: 0.0}


def _orientation(posture: GraspPosture, azimuth_deg: float, pitch_deg: float) -> F:
    a = math.radians(azimuth_deg)
    ahead = np.array([math.cos(a), math.sin(a), 0.0])
    if posture is GraspPosture.LATERAL:
        # palm down, fingers along the approach, radial side (+y) to the left of it
        z = ahead
        y = np.cross(_UP, ahead)
        x = np.cross(y, z)
        r = np.column_stack([x, y, z])
        return np.asarray(rot_axis_angle(y, math.radians(pitch_deg)) @ r)
    x, y = ahead, _UP
    r = np.column_stack([x, y, np.cross(x, y)])
    # pitching the palm normal down: rotation about the finger direction
    return np.asarray(rot_axis_angle(r[:, 2], -math.radians(pitch_deg)) @ r)


def _depth(obj: SceneObject, centre: F, direction: F) -> float:
    """Distance from ``centre`` to the object's surface against ``direction`` (m)."""
    far = 1.0
    o = centre - far * direction
    ox, oy, oz = (np.array([v]) for v in o)
    dx, dy, dz = (np.array([v]) for v in direction)
    t = float(obj.cast(ox, oy, oz, dx, dy, dz)[0])
    return far - t if math.isfinite(t) else 0.0


def _site(posture: GraspPosture, kin: AllegroKinematics, rot: F, centre: F, obj: SceneObject,
          style: SubjectStyle, q_to: F) -> F:
    """Palm position that puts the grasp site of ``posture`` on the object."""
    if posture is GraspPosture.POWER:
        n = rot[:, 0]
        depth = _depth(obj, centre, n)
        # a large object sits between the middle and ring fingers (the index may wrap over
        # the top of a short one), a small one on the middle finger; against the palm below
        # the knuckles by half its depth
        lateral = -0.02 * float(np.clip((2 * depth - 0.02) / 0.03, 0.0, 1.0))
        face = np.array([kin.palm_center_m[0] + kin.palm_size_m[0] / 2, lateral, -float(np.clip(depth / 2, 0.0, 0.03))])
        return np.asarray(centre - n * (depth + style.palm_gap_m) - rot @ face)
    fr = kin.forward(q_to)
    if posture is GraspPosture.PRECISION:
        # between the index and thumb tips, pushed out (away from the index knuckle) by
        # most of the object's depth so that the fingertip pads, not the medial links, close on it
        pinch = 0.5 * (fr.pos[0, 0, 4] + fr.pos[0, 3, 4])
        out = pinch - fr.pos[0, 0, 1]
        out = out / np.linalg.norm(out)
        depth = _depth(obj, centre, -(rot @ out))
        jitter = style.depth_m * min(1.0, 2.0 * depth / 0.02)  # a thin object leaves little room
        return np.asarray(centre - rot @ (pinch + out * (PINCH_DEPTH * depth)) - rot[:, 0] * jitter)
    # lateral: beside the index's distal link, where the thumb pad closes and the lateral
    # sensor sits, as far out radially as the medial link (the most radial part of the
    # curled index); pinched 15 mm inside the object's edge toward the wrist and 20 mm
    # below its top, so the palm stays clear above it
    half = 0.5 * 0.0275
    r2, r3 = fr.rot[0, 0, 2], fr.rot[0, 0, 3]
    face2 = fr.pos[0, 0, 2] + r2 @ np.array([0.0, half, 0.5 * float(kin.link_lengths[0, 1])])
    face = fr.pos[0, 0, 3] + r3 @ np.array([0.0, half, 0.5 * float(kin.link_lengths[0, 2])])
    face[1] = max(face[1], face2[1])
    n, down, along = rot[:, 1], rot[:, 0], rot[:, 2]
    pinch = (centre - along * max(0.0, _depth(obj, centre, along) - 0.015 - style.depth_m)
             - down * max(0.0, _depth(obj, centre, down) - 0.02))
    depth = _depth(obj, pinch, n)
    return np.asarray(pinch - n * (depth + 0.0005) - rot @ face)


def _snug_index(kin: AllegroKinematics, rot: F, pos: F, q: F, obj: SceneObject) -> F:
    """Slide the hand along its radial axis until the curled index's box face (4 mm beyond
    its probe spheres) rests on the object (lateral pinch)."""
    out = pos.copy()
    for _ in range(3):
        centres, radii, _ = probe_points(kin, rot, out, q[None, :], 0)
        gap = float(np.min(obj.sdf(centres[0]) - radii))
        out = out + rot[:, 1] * (gap - _INDEX_FACE_M)
    return out


_INDEX_FACE_M = 0.5 * 0.0275 - 0.0098 + 0.0002  # box face beyond the probe spheres, plus 0.2 mm


def _palm_points(kin: AllegroKinematics, n: int = 6) -> F:
    """Points on the palm box's faces (palm frame), m."""
    u = np.linspace(-0.5, 0.5, n)
    a, b = np.meshgrid(u, u)
    pts = []
    for axis in range(3):
        for side in (-0.5, 0.5):
            p = np.zeros((n * n, 3))
            others = [i for i in range(3) if i != axis]
            p[:, axis] = side
            p[:, others[0]], p[:, others[1]] = a.ravel(), b.ravel()
            pts.append(p)
    return np.asarray(np.vstack(pts) * kin.palm_size_m + kin.palm_center_m)


def _lowest_point(kin: AllegroKinematics, rot: F, pos: F, qs: list[F]) -> float:
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * kin.palm_size_m / 2
    z = float(np.min((corners + kin.palm_center_m) @ rot.T @ _UP + pos[2]))
    for q in qs:
        for f in range(4):
            c, r, _ = probe_points(kin, rot, pos, q[None, :], f)
            z = min(z, float(np.min(c[0, :, 2] - r)))
    return z


def plan_reach(obj: SceneObject, posture: GraspPosture | str, *, style: SubjectStyle | None = None,
               table_z: float = 0.0, others: tuple[SceneObject, ...] = (), t0: float = 0.0,
               kinematics: AllegroKinematics | None = None) -> ReachTrial:
    """Plan a reach to ``obj`` with ``posture`` in the subject's ``style``.

    The approach azimuth is turned (up to +-45 degrees) and the palm pitch raised in 10
    degree steps (up to a top grasp) until the hand clears the table, the palm clears
    every body and the thumb and a finger touch the object; failing that, the clear
    candidate with the most touching digits is kept. ``ReachTrial.table_clear`` says
    whether the hand cleared.
    """
    kin = kinematics if kinematics is not None else default_kinematics()
    p = GraspPosture(posture)
    st = style if style is not None else SubjectStyle()
    q_wide, q_to = _SHAPES[p]
    # the subject's grasp-site offset, at most a quarter of the object's size
    offset = np.asarray(st.site_offset_m, dtype=np.float64)
    size = obj.size_m if math.isfinite(obj.size_m) else 0.05
    norm = float(np.linalg.norm(offset))
    if norm > 0.25 * size:
        offset = offset * (0.25 * size / norm)
    centre = obj.grasp_center + offset
    bodies = (obj,) + tuple(others)

    def sdf_all(x: F) -> F:
        d = np.asarray(x[..., 2] - table_z)
        for b in bodies:
            d = np.minimum(d, b.sdf(x))
        return d

    best: tuple[tuple[int, int], tuple[F, F, F, F, list[Contact]]] | None = None
    tries = [(pitch, yaw) for pitch in range(0, 100, 10) for yaw in (0, 15, -15, 30, -30, 45, -45)]
    for extra, yaw in tries:
        rot = _orientation(p, _AZIMUTH[p] + st.azimuth_deg + yaw, _PITCH[p] + st.pitch_deg + extra)
        grasp = _site(p, kin, rot, centre, obj, st, q_to)
        if p is GraspPosture.LATERAL:
            grasp = _snug_index(kin, rot, grasp, q_to, obj)
        start_free = _open_until_free(kin, rot, grasp, q_wide, sdf_all)
        q_grasp, contacts = close_fingers(kin, rot, grasp, start_free, q_to, sdf_all, obj.sdf,
                                          touch_m=0.005 if p is GraspPosture.LATERAL else 0.0)
        palm = _palm_points(kin) @ rot.T + grasp
        palm_clear = bool(np.all(sdf_all(palm) > -1e-4))
        clear = palm_clear and _lowest_point(kin, rot, grasp, [start_free, q_grasp]) >= table_z - 1e-4
        fingers = {c.finger for c in contacts}
        # a good grasp clears the table and opposes the thumb to at least one finger
        score = (int(clear), (len(fingers) if "thumb" in fingers else len(fingers) - 1) if fingers else -1)
        if best is None or score > best[0]:
            best = (score, (rot, grasp, start_free, q_grasp, contacts))
        if clear and "thumb" in fingers and len(fingers) >= 2:
            break
    assert best is not None
    clear = bool(best[0][0])
    rot, grasp, start_free, q_grasp, contacts = best[1]
    travel = _travel_direction(p, rot, st)
    start = grasp - st.distance_m * travel
    rest = _REST.copy()
    rest[12] = q_wide[12]  # the thumb is rotated into place from the start
    # open wider than the subject's habit when the hand would brush the object on the way in
    trial = None
    for aperture in [*np.arange(st.aperture, 1.0, 0.1), 1.0]:
        q_ap = q_grasp + aperture * (start_free - q_grasp)
        trial = ReachTrial(p, obj, st, rot, start, grasp, rest, q_ap, q_grasp, tuple(contacts),
                           t0=t0, reach_s=st.reach_s, close_s=0.35 * st.reach_s, table_clear=clear)
        if approach_penetration(trial, sdf_all, kin) < 5e-4:
            break
    assert trial is not None
    object.__setattr__(trial, "_closing", _schedule_closure(trial, sdf_all, kin))
    return trial


def _schedule_closure(trial: ReachTrial, sdf: object, kin: AllegroKinematics, samples: int = 24) -> tuple[F, F]:
    """Per-finger closure progress on a time grid over the closing phase: each finger
    follows the grasp phase but never closes into the object at the hand's current pose
    (progress only grows; at the end every finger reaches its contact)."""
    end = trial.close_start_s + trial.close_s
    times = np.linspace(trial.close_start_s, end, samples)
    prog = np.zeros((samples, 4))
    cands = np.linspace(0.0, 1.0, 41)
    for k, t in enumerate(times):
        c = trial.grasp_phase(float(t))
        pos = trial.wrist_path(float(t))[0]
        for f in range(4):
            lo = prog[k - 1, f] if k else 0.0
            if k == samples - 1:
                prog[k, f] = 1.0
                continue
            options = cands[(cands >= lo) & (cands <= c)]
            options = np.r_[options, c] if options.size == 0 or options[-1] < c else options
            qb = np.repeat(trial.q_aperture[None, :], len(options), axis=0)
            sl = slice(4 * f, 4 * f + 4)
            qb[:, sl] = trial.q_aperture[sl] + options[:, None] * (trial.q_grasp[sl] - trial.q_aperture[sl])
            centres, radii, _ = probe_points(kin, trial.rot, pos, qb, f)
            ok = (sdf(centres) - radii).min(axis=1) > 0.0  # type: ignore[operator]
            free = np.flatnonzero(~ok)
            best = options[-1] if free.size == 0 else options[max(int(free[0]) - 1, 0)]
            prog[k, f] = max(lo, float(best))
    return times, prog


def approach_penetration(trial: ReachTrial, sdf: object, kin: AllegroKinematics | None = None,
                         samples: int = 40, until: float | None = None) -> float:
    """Deepest penetration (m, >= 0) of the fingers' probe spheres into ``sdf`` (a signed
    distance function of world points) from the start of the trial until ``until`` s
    (default: when closure starts)."""
    k = kin if kin is not None else default_kinematics()
    times = np.linspace(trial.t0, trial.close_start_s if until is None else until, samples)
    qs = np.array([trial.joints(float(t)) for t in times])
    deepest = 0.0
    for f in range(4):
        centres, radii, _ = probe_points(k, trial.rot, np.zeros(3), qs, f)  # palm-frame-rotated
        pos = np.array([trial.wrist_path(float(t))[0] for t in times])
        gap = sdf(centres + pos[:, None, :]) - radii  # type: ignore[operator]
        deepest = max(deepest, float(-np.min(gap)))
    return deepest


def _travel_direction(p: GraspPosture, rot: F, st: SubjectStyle) -> F:
    """Unit world direction the palm travels in during the reach."""
    if p is GraspPosture.POWER:
        d = rot[:, 0]  # palm leads
    elif p is GraspPosture.PRECISION:
        d = rot[:, 0]  # the pinching fingertips point along the palm normal and lead
    else:
        # from the side: the radial side of the index leads, a little forward and down
        d = 0.2 * rot[:, 2] + 0.15 * rot[:, 0] + 0.97 * rot[:, 1]
    side = np.cross(d, _UP)
    # a pinch approach runs along the hand's own axes (its pitch already descends); tilting
    # it would sweep the leading thumb across the object
    if p is GraspPosture.POWER and np.linalg.norm(side) > 1e-9:
        # the hand never comes up from below the table: the approach line descends by
        # 3 deg plus the subject's elevation offset
        d = rot_axis_angle(side, -math.radians(3.0 + abs(st.elevation_deg))) @ d  # negative: downward
    return np.asarray(d / np.linalg.norm(d))


def _open_until_free(kin: AllegroKinematics, rot: F, pos: F, q: F, sdf: object) -> F:
    """``q`` with any finger that penetrates the object opened toward flat until free."""
    out = q.copy()
    flat = kin.zero_pose()
    for f in range(4):
        sl = slice(4 * f, 4 * f + 4)
        for c in np.linspace(0.0, 1.0, 11):
            trial = out.copy()
            trial[sl] = q[sl] + c * (flat[sl] - q[sl])
            centres, radii, _ = probe_points(kin, rot, pos, trial[None, :], f)
            if np.all(sdf(centres[0]) - radii > 0.0):  # type: ignore[operator]
                out = trial
                break
    return out
