"""Closed-loop P2GI trials on the simulated scene, and their labels from the true geometry.

One trial: a simulated subject (``SubjectStyle``) reaches for an object with an intended
posture; the **arm path** comes from that intent (``plan_reach``'s wrist path), the
**fingers** from P2GI (:class:`~handctl.p2gi.P2GIController` driving ``sim://hand/allegro``
through the ``Hand`` interface). The subject contracts (``sim://emg``) from the start of the
low-velocity phase (75 % of the reach, Jeannerod 1984) to the end of the hold, so P2GI's
grasp phase closes the hand along its own plan. The scripted joints of ``plan_reach`` are
never played: nothing of the task label reaches the sensors except through the arm path.

Labels (what the decoders learn and are scored against):

* posture: the intended posture;
* size: the object's diameter or thickness (``SceneObject.size_m``);
* offset: the grasp centre (the part's centre; on a cylinder's axis or a large box's
  mid-plane, the point nearest the hand's sensors) minus the centroid of the half of its
  surface facing the sensors (Supplementary Note 7), in the hand frame: ``r/2`` toward the sensors for a
  sphere, ``2r/pi`` across the axis for a cylinder, half the thickness along the facing
  face's normal for a box; the facing direction is from the object centre to the mean
  sensor position at that step.

Task success (``metric_definitions``): the posture executed at the end of the hold is the
intended one, the grasp phase reached 1, and at the final palm pose closing the fingers
along the final plan (``close_fingers``: each finger stops at its first contact) gives a
stable grasp: the thumb and at least one finger touch the object, two of the contacts
(the palm counts as one when it is within 20 mm of the object, as a power grasp pulls the
object onto it) oppose — their surface normals are at least ``180 - 2 atan(mu)`` degrees
apart with a skin friction coefficient ``mu = 0.8`` (about 103 degrees) — and no finger is
more than 5 mm inside the object at the planned aperture (the hand opened wide enough for
the object it closed on). Contacts come from ``close_fingers`` (fingers stop at first
contact; links are spheres on their axes), not from a physics engine: slip, object motion
and contact forces are not simulated, so "lifted" in seed 000's sense is approximated by
this geometric force-closure test.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from ... import open_emg, open_hand, open_pose, open_proximity
from ...hands import AllegroKinematics, GraspPosture
from ...hands.frames import matrix_from_quat
from ...p2gi import Decoders, EMGCloseOpen, P2GIController, StepRecord
from ...sim import SimWorld
from ...sim.scene import ReachTrial, Scene, SceneObject, SubjectStyle, parse_object, plan_reach
from ...sim.scene.contact import close_fingers, probe_points
from ...sim.scene.shapes import Box, Cylinder, Sphere
from ...sim.world import Contraction, SimSubject

__all__ = ["TrialResult", "run_trial", "offset_label", "grasp_centre", "reach_for", "grasp_success", "TOUCH_M"]

F = NDArray[np.float64]
TOUCH_M = 0.005
PALM_TOUCH_M = 0.02
#: friction coefficient of the silicone skin on the objects (the friction cone's half angle is atan(mu))
FRICTION_MU = 0.8
_CONE_COS_2 = math.cos(2.0 * math.atan(FRICTION_MU))


@lru_cache(maxsize=512)
def reach_for(spec: str, posture: str, subject: int, trial: int, seed: int) -> tuple[SceneObject, ReachTrial]:
    """The object and the subject's reach (cached: planning one costs ~0.25 s)."""
    obj = parse_object(spec)
    style = SubjectStyle.draw(subject=subject, trial=trial, seed=seed)
    return obj, plan_reach(obj, posture, style=style)


def grasp_centre(obj: SceneObject, towards_world: F) -> F:
    """The centre a grasp aims at (world, m): the grasped part's centre, moved along a
    cylinder's axis (clipped to its length) or within a large box's two long sides to the
    point nearest ``towards_world`` (the hand's sensors), since a hand grasps a bottle or a
    file where it is, not at its middle."""
    part = obj.parts[obj.grasp_part]
    c = np.asarray(part.center, dtype=np.float64)
    v = np.asarray(towards_world, dtype=np.float64) - c
    if isinstance(part, Cylinder):
        a = part.rot[:, 2]
        along = float(np.clip(v @ a, -part.height / 2, part.height / 2))
        return c + along * a
    if isinstance(part, Box):
        half = 0.5 * np.asarray(part.size)
        if half.max() > 2.0 * half.min():
            local = part.rot.T @ v
            thin = int(np.argmin(half))
            moved = np.clip(local, -half, half)
            moved[thin] = 0.0
            return c + part.rot @ moved
    return c


def offset_label(obj: SceneObject, towards_world: F) -> F:
    """World offset (3,) m from the centroid of the half surface facing ``towards_world``
    to the grasp centre (:func:`grasp_centre`; Supplementary Note 7): ``r/2`` for a
    sphere, ``2r/pi`` across a cylinder's axis, half the thickness along a box's facing
    face normal."""
    part = obj.parts[obj.grasp_part]
    c = grasp_centre(obj, towards_world)
    v = np.asarray(towards_world, dtype=np.float64) - c
    if isinstance(part, Sphere):
        u = v / (np.linalg.norm(v) or 1.0)
        return -u * part.radius / 2.0
    if isinstance(part, Cylinder):
        a = part.rot[:, 2]
        w = v - (v @ a) * a
        u = w / (np.linalg.norm(w) or 1.0)
        return -u * 2.0 * part.radius / math.pi
    if isinstance(part, Box):
        local = part.rot.T @ v
        half = 0.5 * np.asarray(part.size)
        k = int(np.argmax(np.abs(local) / half))
        n = part.rot[:, k] * math.copysign(1.0, float(local[k]))
        return -n * half[k]
    raise TypeError(f"no offset rule for {type(part).__name__}")


@dataclass
class TrialResult:
    """One closed-loop trial: the records and what they are scored against."""

    spec: str
    posture: GraspPosture
    subject: int
    trial: int
    size_true_mm: float
    records: list[StepRecord]
    offset_true_hand_mm: list[F]
    centre_true_hand_mm: list[F]
    success: bool
    success_detail: dict[str, object] = field(default_factory=dict)

    @property
    def moving(self) -> list[int]:
        return [i for i, r in enumerate(self.records) if r.moving]


def _sensor_mean_world(ctl: P2GIController, rot: F, pos: F, q: F) -> F:
    # the controller's map has just computed the sensors for these joints (its description
    # is the default allegro_p2gi(), as built here)
    org, _ = ctl.map.sensor_rays(q)
    return rot @ org.mean(axis=0) + pos


def run_trial(spec: str, posture: GraspPosture | str, decoders: Decoders, *, subject: int = 0, trial: int = 0,
              seed: int = 0, assigned: GraspPosture | str | None = None, rate_hz: float = 40.0,
              timer: Callable[[], float] | None = None, self_occlusion: bool = False,
              on_step: Callable[[P2GIController], None] | None = None,
              controller: type[P2GIController] = P2GIController) -> TrialResult:
    """Run one reach and grasp in closed loop (see the module docstring); ``on_step`` is
    called with the controller after every step (to look at its map); ``controller`` is
    the class to run (the straightforward reference of ``p2gi_reference``, for the bench
    and the exactness tests)."""
    p = GraspPosture(posture)
    obj, reach = reach_for(spec, p.value, subject, trial, seed)
    world = SimWorld(seed=(seed * 1_000_003 + subject * 7919 + trial * 104_729 + hash_spec(spec)) % (2**31))
    scene = Scene([obj], self_occlusion=self_occlusion).attach(world)
    world.wrist_path = reach.wrist_path
    end_s = reach.duration_s
    world.subject = SimSubject(world.rng("subject"),
                               contractions=[Contraction(reach.close_start_s, end_s + 10.0, 0.6)])
    hand = open_hand("sim://hand/allegro", world=world)
    prox = open_proximity("sim://proximity", world=world)
    pose = open_pose("sim://pose", world=world)
    emg = open_emg("sim://emg", world=world)
    try:
        hand.enable()
        trig = EMGCloseOpen(emg, on_v=8 * 5e-6 * 0.8, off_v=4 * 5e-6 * 0.8)
        ctl = controller(hand, prox, pose, trig, decoders=decoders, clock=world.clock, rate_hz=rate_hz,
                             assigned=assigned, timer=timer)
        offsets: list[F] = []
        centres: list[F] = []
        kin = scene.kinematics
        while world.now() < end_s:
            world.advance(ctl.period_s)
            ctl.step()
            if on_step is not None:
                on_step(ctl)
            rot, pos = scene.hand_pose(world.now())
            q = scene.joint_angles(world.now())
            toward = _sensor_mean_world(ctl, rot, pos, q)
            offsets.append(1e3 * (rot.T @ offset_label(obj, toward)))
            centres.append(1e3 * (rot.T @ (grasp_centre(obj, toward) - pos)))
        ok, detail = grasp_success(scene, obj, reach, ctl.records[-1], p)
        del kin
        return TrialResult(spec, p, subject, trial, 1e3 * obj.size_m, ctl.records, offsets, centres, ok, detail)
    finally:
        for dev in (emg, pose, prox, hand):
            dev.close()


def hash_spec(spec: str) -> int:
    """A stable small integer of a spec string (``hash()`` is salted per process)."""
    import zlib

    return zlib.crc32(spec.encode("utf-8")) % 100_003


def grasp_success(scene: Scene, obj: SceneObject, reach: ReachTrial, last: StepRecord,
                  intended: GraspPosture) -> tuple[bool, dict[str, object]]:
    """The stability criterion of the module docstring, at the final palm pose."""
    rot = matrix_from_quat(reach.wrist_path(reach.t0 + reach.reach_s)[1])
    pos = reach.grasp_m
    kin = scene.kinematics
    plan = last.plan

    def sdf_all(x: F) -> F:
        return np.minimum(obj.sdf(x), x[..., 2] - scene.table_z)

    worst = 0.0
    for f in range(4):
        centres, radii, _ = probe_points(kin, rot, pos, plan.q_open[None, :], f)
        worst = min(worst, float(np.min(obj.sdf(centres[0]) - radii)))
    _, contacts = close_fingers(kin, rot, pos, plan.q_open, plan.q_target, sdf_all, on_object=obj.sdf,
                                touch_m=TOUCH_M)
    thumb = [c for c in contacts if c.finger == "thumb"]
    fingers = [c for c in contacts if c.finger != "thumb"]
    points = [(c.point_m, c.normal) for c in contacts]
    palm_gap = _palm_gap(kin, rot, pos, obj)
    if palm_gap[0] <= PALM_TOUCH_M:  # the closing fingers pull the object onto the palm
        points.append((palm_gap[2], palm_gap[1]))
    opposed = any(_antipodal(a, b) for i, a in enumerate(points) for b in points[i + 1:])
    detail: dict[str, object] = {
        "posture_ok": last.posture == intended, "closed": last.phase >= 0.999,
        "touching": sorted({c.finger for c in contacts}), "opposed": opposed,
        "aperture_penetration_mm": round(-1e3 * worst, 2), "palm_gap_mm": round(1e3 * palm_gap[0], 1),
    }
    ok = bool(detail["posture_ok"] and detail["closed"] and thumb and fingers and opposed and -worst <= 0.005)
    return ok, detail


def _antipodal(a: tuple[F, F], b: tuple[F, F]) -> bool:
    """Two contacts can squeeze the object when their normals are at least
    ``180 - 2 atan(mu)`` degrees apart (each friction cone then contains a direction
    pointing at the other; soft finger pads tolerate the resulting torque)."""
    return float(a[1] @ b[1]) <= -_CONE_COS_2


def _palm_gap(kin: AllegroKinematics, rot: F, pos: F, obj: SceneObject) -> tuple[float, F, F]:
    """Gap (m) between the palm's palmar face and the object, and the object's outward
    normal at the nearest face point (world)."""
    centre = np.asarray(kin.palm_center_m)
    size = np.asarray(kin.palm_size_m)
    u = np.linspace(-0.4, 0.4, 5)
    yy, zz = np.meshgrid(u * size[1], u * size[2])
    face = np.stack([np.full(yy.size, centre[0] + size[0] / 2), centre[1] + yy.ravel(), centre[2] + zz.ravel()], -1)
    world = face @ rot.T + pos
    d = obj.sdf(world)
    i = int(np.argmin(d))
    n = obj.sdf_gradient(world[i][None, :])[0]
    n = np.asarray(n / (np.linalg.norm(n) or 1.0))
    return float(d[i]), n, world[i] - n * float(d[i])
