"""Straightforward references for the scene's ray casting: the baselines of ``bench proximity``
and the oracle of the exactness tests.

This is the scene's code as it was before its speed work (main at 90cc152), copied here so
that the library can change under it: forward kinematics with the chain built one joint at
a time, every cone ray given its own origin, each primitive cast on its own through the
per-component world-to-local transform, the hand's boxes and fingertips as before. It reads
only the scene's public description (kinematics arrays, mounts, objects, table, world), never
the library's precomputed internals, and re-derives the cone rays and occluders itself.

* :func:`reference_true_distances` -- a frame vectorised over its sensors, as main did it;
* :func:`reference_true_distances_by_sensor` -- the same rays cast one sensor at a time
  (the per-primitive loop in Python), the slower baseline the bench has always printed;
* :func:`reference_cast_sensors` / :func:`reference_forward` -- batched, for the tests.

The library must give these distances bit for bit (``tests/scene/test_fast_paths.py``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["reference_true_distances", "reference_true_distances_by_sensor", "reference_forward",
           "reference_sensor_rays", "reference_cast", "reference_cast_sensors", "ReferenceScene"]

F = NDArray[np.float64]
_EPS = 1e-12
_INF = np.inf
_LINK_KEYS = ("base", "proximal", "medial", "distal")


# -- primitives (handctl.sim.scene.raycast as it was) ----------------------------------------
def _halfspace_z(oz: F, dz: F, top: float) -> F:
    inside = oz <= top
    down = dz < -_EPS
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (top - oz) / np.where(down, dz, -1.0)
    return np.where(inside, 0.0, np.where(down, t, _INF))


def _sphere(ox: F, oy: F, oz: F, dx: F, dy: F, dz: F, cx: float, cy: float, cz: float, r: float) -> F:
    px, py, pz = ox - cx, oy - cy, oz - cz
    b = px * dx + py * dy + pz * dz
    k = px * px + py * py + pz * pz - r * r
    disc = b * b - k
    root = np.sqrt(np.maximum(disc, 0.0))
    t_out = -b + root
    hit = (disc >= 0.0) & (t_out >= 0.0)
    return np.where(hit, np.maximum(-b - root, 0.0), _INF)


def _slab(o: F, d: F, lo: float, hi: float) -> tuple[F, F]:
    par = np.abs(d) < _EPS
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


def _capped_cylinder(px: F, py: F, pz: F, dx: F, dy: F, dz: F, r: float, h: float) -> F:
    a = dx * dx + dy * dy
    b = px * dx + py * dy
    k = px * px + py * py - r * r
    disc = b * b - a * k
    axial = a < _EPS
    root = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_a = 1.0 / np.where(axial, 1.0, a)
    s_enter = (-b - root) * inv_a
    s_leave = (-b + root) * inv_a
    miss_side = ~axial & (disc < 0.0)
    s_enter = np.where(axial, np.where(k <= 0.0, -_INF, _INF), np.where(miss_side, _INF, s_enter))
    s_leave = np.where(axial, np.where(k <= 0.0, _INF, -_INF), np.where(miss_side, -_INF, s_leave))
    c_enter, c_leave = _slab(pz, dz, 0.0, h)
    return _interval_hit(np.maximum(s_enter, c_enter), np.minimum(s_leave, c_leave))


def _box(px: F, py: F, pz: F, dx: F, dy: F, dz: F, lo: tuple[float, float, float],
         hi: tuple[float, float, float]) -> F:
    ex, lx = _slab(px, dx, lo[0], hi[0])
    ey, ly = _slab(py, dy, lo[1], hi[1])
    ez, lz = _slab(pz, dz, lo[2], hi[2])
    return _interval_hit(np.maximum(np.maximum(ex, ey), ez), np.minimum(np.minimum(lx, ly), lz))


def _local_rays(part: Any, ox: F, oy: F, oz: F, dx: F, dy: F, dz: F) -> tuple[F, F, F, F, F, F]:
    r, p = part.rot, part.pos
    ax, ay, az = ox - p[0], oy - p[1], oz - p[2]
    return (r[0, 0] * ax + r[1, 0] * ay + r[2, 0] * az,
            r[0, 1] * ax + r[1, 1] * ay + r[2, 1] * az,
            r[0, 2] * ax + r[1, 2] * ay + r[2, 2] * az,
            r[0, 0] * dx + r[1, 0] * dy + r[2, 0] * dz,
            r[0, 1] * dx + r[1, 1] * dy + r[2, 1] * dz,
            r[0, 2] * dx + r[1, 2] * dy + r[2, 2] * dz)


def _cast_part(part: Any, ox: F, oy: F, oz: F, dx: F, dy: F, dz: F) -> F:
    from handctl.sim.scene.shapes import Box, Cylinder, Sphere

    if isinstance(part, Sphere):
        c = part.pos + part.rot[:, 2] * part.radius
        return _sphere(ox, oy, oz, dx, dy, dz, float(c[0]), float(c[1]), float(c[2]), part.radius)
    if isinstance(part, Cylinder):
        return _capped_cylinder(*_local_rays(part, ox, oy, oz, dx, dy, dz), part.radius, part.height)
    if isinstance(part, Box):
        lx, ly, lz = (0.5 * part.size[0], 0.5 * part.size[1], part.size[2])
        return _box(*_local_rays(part, ox, oy, oz, dx, dy, dz), (-lx, -ly, 0.0), (lx, ly, lz))
    raise TypeError(f"the reference knows spheres, cylinders and boxes, not {type(part).__name__}")


def reference_cast(scene: Any, ox: F, oy: F, oz: F, dx: F, dy: F, dz: F) -> F:
    """Nearest hit over the table and every object per ray, m: part after part."""
    t = _halfspace_z(oz, dz, scene.table_z)
    for obj in scene.objects:
        t_obj = _cast_part(obj.parts[0], ox, oy, oz, dx, dy, dz)
        for part in obj.parts[1:]:
            t_obj = np.minimum(t_obj, _cast_part(part, ox, oy, oz, dx, dy, dz))
        t = np.minimum(t, t_obj)
    return t


# -- the hand (handctl.hands.kinematics / frames as they were) -------------------------------
def _skew(kin: Any) -> tuple[F, F]:
    a = kin.axes
    z = np.zeros(a.shape[:-1])
    k = np.stack([np.stack([z, -a[..., 2], a[..., 1]], -1),
                  np.stack([a[..., 2], z, -a[..., 0]], -1),
                  np.stack([-a[..., 1], a[..., 0], z], -1)], -2)
    return k, k @ k


def reference_forward(kin: Any, q: Any) -> tuple[F, F]:
    """``(rot (B, 4, 5, 3, 3), pos (B, 4, 5, 3))``: the chain one joint at a time."""
    k, kk = _skew(kin)
    qb = np.asarray(q, dtype=np.float64).reshape(-1, 4, 4)
    bsz = qb.shape[0]
    c = np.cos(qb)[..., None, None]
    s = np.sin(qb)[..., None, None]
    rj = np.eye(3) + s * k + (1.0 - c) * kk
    rot = np.empty((bsz, 4, 5, 3, 3))
    pos = np.empty((bsz, 4, 5, 3))
    r_acc = np.broadcast_to(kin.base_rot, (bsz, 4, 3, 3))
    p_acc = np.broadcast_to(kin.base_pos, (bsz, 4, 3))
    for j in range(4):
        if j > 0:
            p_acc = p_acc + (r_acc @ kin.origins[:, j, :, None])[..., 0]
        r_acc = r_acc @ rj[:, :, j]
        rot[:, :, j] = r_acc
        pos[:, :, j] = p_acc
    rot[:, :, 4] = r_acc
    pos[:, :, 4] = p_acc + (r_acc @ kin.tip_offset[:, :, None])[..., 0]
    return rot, pos


def _matrix_from_quat(q: Any) -> F:
    x, y, z, w = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _cone(direction: Any, full_angle_deg: float, ring: int) -> F:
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


class ReferenceScene:
    """What the reference derives once from a scene's public description."""

    def __init__(self, scene: Any) -> None:
        from handctl.hands.kinematics import FINGERS, load_allegro_data

        kin = scene.kinematics
        self.scene = scene
        where = [kin.link_frame(s.link) for s in scene.mounts]
        self.finger = np.array([f for f, _ in where])
        self.frame = np.array([k for _, k in where])
        self.mpos = np.array([s.position_m for s in scene.mounts], dtype=np.float64)
        cones = np.stack([_cone(np.array(s.beam_direction), scene.cone_angle_deg, scene.cone_rays)
                          for s in scene.mounts])
        self.cone_t = np.ascontiguousarray(cones.transpose(0, 2, 1))
        # the hand as an occluder
        boxes = load_allegro_data()["collision_boxes_link_frame"]
        finger, frame, centre, half = [], [], [], []
        for f, name in enumerate(FINGERS):
            table = boxes["thumb" if name == "thumb" else "finger"]
            for link, key in enumerate(_LINK_KEYS):
                finger.append(f)
                frame.append(link)
                centre.append(table[key]["center"])
                half.append(np.asarray(table[key]["size"]) / 2)
        self.box_finger = np.array(finger)
        self.box_frame = np.array(frame)
        self.box_centre = np.array(centre, dtype=np.float64)
        self.box_half = np.array(half, dtype=np.float64)
        self.palm_centre = kin.palm_center_m.copy()
        self.palm_half = kin.palm_size_m / 2
        self.tip_radius = kin.tip_radius_m
        # rays per sensor as the cones have them (main used 1 + cone_rays, which broke the
        # occluders' masks for a 0-degree cone: one ray, not 1 + cone_rays)
        cone = self.cone_t.shape[2]
        n_box = len(finger)
        vis_box = np.ones((n_box + 1, len(scene.mounts)), dtype=bool)
        vis_tip = np.ones((4, len(scene.mounts)), dtype=bool)
        for s, m in enumerate(scene.mounts):
            m_finger, m_frame = kin.link_frame(m.link)
            own = 3 if m_frame == 4 else m_frame
            vis_box[:n_box][(self.box_finger == m_finger) & (self.box_frame == own), s] = False
            if m_frame >= 3:
                vis_tip[m_finger, s] = False
        self.vis_box = np.repeat(vis_box, cone, axis=1)
        self.vis_tip = np.repeat(vis_tip, cone, axis=1)

    def occluders(self, frames: tuple[F, F], r_wh: F, p_wh: F, ox: F, oy: F, oz: F, dx: F, dy: F, dz: F) -> F:
        f_rot, f_pos = frames
        rot = f_rot[:, self.box_finger, self.box_frame]
        pos = f_pos[:, self.box_finger, self.box_frame] + (rot @ self.box_centre[:, :, None])[..., 0]
        bsz = rot.shape[0]
        rot = np.concatenate([rot, np.broadcast_to(np.eye(3), (bsz, 1, 3, 3))], axis=1)
        pos = np.concatenate([pos, np.broadcast_to(self.palm_centre, (bsz, 1, 3))], axis=1)
        half = np.vstack([self.box_half, self.palm_half])
        rw = r_wh[:, None] @ rot
        cw = (r_wh[:, None] @ pos[..., None])[..., 0] + p_wh[:, None, :]
        o = np.stack([ox, oy, oz], axis=1)[:, None]
        d = np.stack([dx, dy, dz], axis=1)[:, None]
        rt = np.swapaxes(rw, -1, -2)
        lo = rt @ (o - cw[..., None])
        ld = rt @ d
        inv = 1.0 / np.where(np.abs(ld) < 1e-12, 1e-12, ld)
        h = half[None, :, :, None]
        t1 = (-h - lo) * inv
        t2 = (h - lo) * inv
        enter = np.minimum(t1, t2).max(axis=2)
        leave = np.maximum(t1, t2).min(axis=2)
        t_box = np.where((enter <= leave) & (leave >= 0.0), np.maximum(enter, 0.0), np.inf)
        t_box = np.where(self.vis_box, t_box, np.inf).min(axis=1)
        tips = (r_wh[:, None] @ f_pos[:, :, 4, :, None])[..., 0] + p_wh[:, None, :]
        p = o[:, 0][:, None] - tips[..., None]
        b = (p * d[:, 0][:, None]).sum(axis=2)
        k = (p * p).sum(axis=2) - self.tip_radius**2
        disc = b * b - k
        root = np.sqrt(np.maximum(disc, 0.0))
        t_tip = np.where((disc >= 0) & (-b + root >= 0), np.maximum(-b - root, 0.0), np.inf)
        t_tip = np.where(self.vis_tip, t_tip, np.inf).min(axis=1)
        return np.asarray(np.minimum(t_box, t_tip))


def reference_sensor_rays(ref: ReferenceScene, rot: Any, pos: Any, q: Any) -> tuple[tuple[F, ...], tuple[F, F], F, F]:
    """``((ox, oy, oz, dx, dy, dz) each (B, S, C), frames, r_wh, p_wh)`` as main built them."""
    r_wh = np.asarray(rot, dtype=np.float64).reshape(-1, 3, 3)
    p_wh = np.asarray(pos, dtype=np.float64).reshape(-1, 3)
    frames = reference_forward(ref.scene.kinematics, q)
    r_l = frames[0][:, ref.finger, ref.frame]
    p_l = frames[1][:, ref.finger, ref.frame]
    m = r_wh[:, None] @ r_l
    org = (m @ ref.mpos[:, :, None])[..., 0] + (r_wh[:, None] @ p_l[..., None])[..., 0] + p_wh[:, None, :]
    d = m @ ref.cone_t
    dx, dy, dz = d[:, :, 0], d[:, :, 1], d[:, :, 2]
    shape = dx.shape
    ox = np.broadcast_to(org[:, :, 0, None], shape)
    oy = np.broadcast_to(org[:, :, 1, None], shape)
    oz = np.broadcast_to(org[:, :, 2, None], shape)
    return (ox, oy, oz, dx, dy, dz), frames, r_wh, p_wh


def reference_cast_sensors(ref: ReferenceScene, rot: Any, pos: Any, q: Any,
                           self_occlusion: bool | None = None) -> tuple[F, F]:
    """``(distance (B, S), per-ray t (B, S, C))`` in m, as main's ``Scene.cast_sensors``
    of ``Scene.sensor_rays`` (``self_occlusion``: the scene's setting unless given)."""
    rays, frames, r_wh, p_wh = reference_sensor_rays(ref, rot, pos, q)
    shape = rays[3].shape
    flat = tuple(np.ascontiguousarray(a).reshape(-1) for a in rays)
    t = reference_cast(ref.scene, *flat).reshape(shape)
    occl = ref.scene.self_occlusion if self_occlusion is None else self_occlusion
    if occl:
        b = shape[0]
        t_hand = ref.occluders(frames, r_wh, p_wh, *(a.reshape(b, -1) for a in flat))
        t = np.minimum(t, t_hand.reshape(shape))
    return t.min(axis=-1), t


def _pose_and_joints(scene: Any, t: float) -> tuple[F, F, F]:
    if scene.world is None:
        rot, pos = np.eye(3), np.zeros(3)
    else:
        p, quat = scene.world.wrist_path(t)
        rot, pos = _matrix_from_quat(quat), np.asarray(p, dtype=np.float64)
    return rot, pos, scene.joint_angles(t)


def reference_true_distances(ref: ReferenceScene, t: float) -> F:
    """(S,) distances at time ``t`` s, m (``inf``: nothing hit): one frame, vectorised over
    its sensors as main's ``Scene.true_distances`` was."""
    rot, pos, q = _pose_and_joints(ref.scene, t)
    d, _ = reference_cast_sensors(ref, rot, pos, q)
    return d[0]


def reference_true_distances_by_sensor(ref: ReferenceScene, t: float) -> F:
    """(S,) distances at time ``t`` s, m, sensor by sensor (the default model: table and
    objects, no self-occlusion): each sensor's cone rays cast against the table and each
    object in turn, the minimum taken in Python."""
    rot, pos, q = _pose_and_joints(ref.scene, t)
    rays, _, _, _ = reference_sensor_rays(ref, rot, pos, q)
    out = np.empty(rays[0].shape[1])
    for s in range(rays[0].shape[1]):
        one = [np.ascontiguousarray(a[0, s]) for a in rays]
        out[s] = float(np.min(reference_cast(ref.scene, *one)))
    return out
