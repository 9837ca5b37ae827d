"""The hand-object scene shared by the scene-backed fakes of one :class:`~handctl.sim.SimWorld`.

World frame: x forward (away from the subject), y left, z up; the table is the solid below
``z = table_z``. The hand (palm) frame is placed in the world by ``world.wrist_path(t)``
(position, quaternion ``xyzw``), the joints come from the attached ``sim://hand/allegro`` hand,
else from a scripted trajectory (a reach-to-grasp trial), else a fixed posture. Every
sensor is a cone of rays (a central ray and a ring at half the cone angle); its distance
is the nearest hit over the cone, measured from the sensor face.

Attach a scene with :meth:`Scene.attach` (``world.extensions["scene"]``); the fakes
fetch it with :func:`scene_of`, which attaches :func:`default_scene` when none is there.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import ConfigError
from ...hands import SensorMount, p2gi_layout
from ...hands.frames import matrix_from_quat
from ...hands.kinematics import N_FRAMES, AllegroKinematics, HandFrames, default_kinematics
from .catalogue import parse_object
from .cone import cone_directions
from .occlusion import HandOccluders
from .raycast import ray_halfspace_z
from .shapes import PartCaster, SceneObject

if TYPE_CHECKING:
    from ..world import SimWorld

__all__ = ["Scene", "SensorRays", "scene_of", "default_scene", "EXTENSION_KEY"]

EXTENSION_KEY = "scene"
_CHUNK_RAYS = 8192  # rays cast per chunk of a long batch (about 70 frames of 16 x 7)
F = NDArray[np.float64]
JointSource = Callable[[float], ArrayLike]


class SensorRays:
    """Rays of every sensor cone for a batch of hand poses: arrays of shape (B, S, C)
    (batch, sensor, cone ray) for the origin and direction components, m.

    Built by :meth:`Scene.sensor_rays`, the rays keep a compact form from which these
    arrays are views made on first use: the origins by component (3, B, S), one per sensor
    (a cone's rays share it), and the directions by component (3, C, B, S).
    """

    def __init__(self, ox: F, oy: F, oz: F, dx: F, dy: F, dz: F, *, frames: HandFrames | None = None,
                 rot: F | None = None, pos: F | None = None) -> None:
        self._components: tuple[F, F, F, F, F, F] | None = (ox, oy, oz, dx, dy, dz)
        #: the hand's link frames and pose these rays came from (for self-occlusion)
        self.frames, self.rot, self.pos = frames, rot, pos
        #: compact form (set by :meth:`bundle`): origins (3, B, S) and directions (3, C, B, S)
        self.origins: F | None = None
        self.directions: F | None = None

    @classmethod
    def bundle(cls, origins: F, directions: F, *, frames: HandFrames | None = None, rot: F | None = None,
               pos: F | None = None) -> SensorRays:
        """Rays from origins (3, B, S) and directions (3, C, B, S) by component, m."""
        self = cls.__new__(cls)
        self._components = None
        self.frames, self.rot, self.pos = frames, rot, pos
        self.origins, self.directions = origins, directions
        return self

    def _arrays(self) -> tuple[F, F, F, F, F, F]:
        if self._components is None:
            assert self.origins is not None and self.directions is not None
            o, d = self.origins, self.directions
            shape = d.shape[2:] + d.shape[1:2]
            ox, oy, oz = (np.broadcast_to(o[i][..., None], shape) for i in range(3))
            dx, dy, dz = (d[i].transpose(1, 2, 0) for i in range(3))
            self._components = (ox, oy, oz, dx, dy, dz)
        return self._components

    ox = property(lambda self: self._arrays()[0], doc="origin x (B, S, C), m")
    oy = property(lambda self: self._arrays()[1], doc="origin y (B, S, C), m")
    oz = property(lambda self: self._arrays()[2], doc="origin z (B, S, C), m")
    dx = property(lambda self: self._arrays()[3], doc="direction x (B, S, C)")
    dy = property(lambda self: self._arrays()[4], doc="direction y (B, S, C)")
    dz = property(lambda self: self._arrays()[5], doc="direction z (B, S, C)")

    @property
    def shape(self) -> tuple[int, ...]:
        if self.directions is not None:
            d = self.directions
            return tuple(d.shape[2:] + d.shape[1:2])
        return tuple(self._arrays()[3].shape)

    def flat(self) -> tuple[F, F, F, F, F, F]:
        return tuple(np.ascontiguousarray(a).reshape(-1) for a in self._arrays())  # type: ignore[return-value]


class Scene:
    """Objects on a table, the Allegro hand with its 16 sensors, and how to cast them.

    :param objects: the objects (see :func:`~handctl.sim.scene.catalogue.parse_object`).
    :param table_z: height of the table top in the world, m.
    :param cone_angle_deg: full angle of each sensor's field-of-view cone (the VL6180X's is
        not in its datasheet; 25 degrees is a sibling part's figure).
    :param cone_rays: rays on the cone's ring besides the central ray (0: one ray).
    :param self_occlusion: the hand's own links and fingertips block (and are seen by) the
        sensors, as on the real hand. Off by default: with scripted reaches the hand's
        pre-shape is the posture label, and sensors that see their own fingers would leak
        it to a posture decoder trained on the data (see ``docs/scene.md``).
    :param posture: joint angles used when no hand and no script drive the joints (rad);
        the flat open hand by default (URDF zero pose, thumb rotation clamped to its limit,
        thumb spread 0.3 rad so that no sensor sees the hand itself within 100 mm).
    """

    def __init__(self, objects: Sequence[SceneObject] = (), *, table_z: float = 0.0,
                 cone_angle_deg: float = 25.0, cone_rays: int = 6,
                 kinematics: AllegroKinematics | None = None, layout: Sequence[SensorMount] | None = None,
                 posture: ArrayLike | None = None, self_occlusion: bool = False) -> None:
        if not 0.0 <= cone_angle_deg < 180.0:
            raise ConfigError(f"cone_angle_deg must be in [0, 180), got {cone_angle_deg!r}")
        if cone_rays < 0:
            raise ConfigError(f"cone_rays must be >= 0, got {cone_rays!r}")
        self.objects: list[SceneObject] = list(objects)
        self.table_z = float(table_z)
        self.kinematics = kinematics if kinematics is not None else default_kinematics()
        self.mounts: tuple[SensorMount, ...] = tuple(layout) if layout is not None else p2gi_layout(self.kinematics)
        self.cone_angle_deg = float(cone_angle_deg)
        self.cone_rays = int(cone_rays)
        if posture is None:
            flat = self.kinematics.zero_pose()
            flat[13] = 0.3  # thumb spread: in the zero pose its palmar face looks at the index base
            self.posture = flat
        else:
            self.posture = self.kinematics.check(np.asarray(posture, dtype=np.float64))
        #: the ``sim://hand/allegro`` hand driving the joints while it is open (set by the hand)
        self.hand: Any = None
        #: a scripted joint trajectory ``t -> q`` used when no hand is attached
        self.script: JointSource | None = None
        self.world: SimWorld | None = None
        m = self.mounts
        where = [self.kinematics.link_frame(s.link) for s in m]
        if any(f < 0 for f, _ in where):
            raise ConfigError("the simulated scene places sensors on finger links only, not on the palm")
        self._finger = np.array([f for f, _ in where])
        self._frame = np.array([k for _, k in where])
        self._mpos = np.array([s.position_m for s in m], dtype=np.float64)  # (S, 3) in link frames
        self._mpos_col = self._mpos[:, :, None]  # (S, 3, 1) column vectors
        self._link = self._finger * N_FRAMES + self._frame  # index into a hand's (4 x 5) frames
        cones = np.stack([cone_directions(np.array(s.beam_direction), self.cone_angle_deg, self.cone_rays)
                          for s in m])
        self._cone = cones  # (S, C, 3) in link frames
        self._cone_t = np.ascontiguousarray(cones.transpose(0, 2, 1))  # (S, 3, C)
        self.self_occlusion = bool(self_occlusion)
        self._caster: PartCaster | None = None
        # the newest single-frame results worth keeping (see _pose and _frames)
        self._rot_cache: tuple[bytes, F] | None = None
        self._fk_cache: tuple[bytes, HandFrames] | None = None
        self._occluders = HandOccluders(self.kinematics, self.mounts, cones.shape[1])  # rays per sensor (one for a 0-degree cone)

    # -- wiring -------------------------------------------------------------------------
    @property
    def sensor_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.mounts)

    def attach(self, world: SimWorld) -> Scene:
        """Make this the scene of ``world`` (``world.extensions["scene"]``); returns self."""
        world.extensions[EXTENSION_KEY] = self
        self.world = world
        return self

    def hand_pose(self, t: float) -> tuple[F, F]:
        """``(R (3, 3), p (3,))`` of the palm frame in the world at time ``t`` s (the world's
        wrist path; identity at the origin when the scene has no world)."""
        rot, pos = self._pose(t)
        return rot.copy(), pos

    def _pose(self, t: float) -> tuple[F, F]:
        # The rotation of the newest orientation is kept (read-only): a reach keeps the
        # hand's orientation, so most frames ask for the same quaternion again. The key is
        # the quaternion's bytes, so a hit returns exactly what matrix_from_quat would.
        if self.world is None:
            return np.eye(3), np.zeros(3)
        pos, quat = self.world.wrist_path(t)
        q = np.asarray(quat)
        key = q.tobytes() if q.dtype == np.float64 else None
        cached = self._rot_cache
        if key is not None and cached is not None and cached[0] == key:
            rot = cached[1]
        else:
            rot = matrix_from_quat(q)
            rot.setflags(write=False)
            if key is not None:
                self._rot_cache = (key, rot)
        return rot, np.asarray(pos, dtype=np.float64)

    def joint_angles(self, t: float) -> F:
        """(16,) joint angles at ``t`` s: the attached hand's, else the script's, else the posture."""
        if self.hand is not None:
            return np.asarray(self.hand.joint_angles_at(t), dtype=np.float64)
        if self.script is not None:
            return np.asarray(self.script(t), dtype=np.float64)
        return self.posture.copy()

    # -- geometry -----------------------------------------------------------------------
    def _bundle(self, r_wh: F, p_wh: F, q: ArrayLike) -> tuple[HandFrames, F, F]:
        """``(frames, origins (3, B, S), directions (3, C, B, S))`` by component for hand
        poses ``r_wh`` (B, 3, 3), ``p_wh`` (B, 3) and joints ``q`` ((16,) or (B, 16))."""
        frames = self._frames(q)
        bsz = frames.rot.shape[0]
        step = max(1, _CHUNK_RAYS // max(1, self._cone_t.shape[0] * self._cone_t.shape[2]))
        if bsz <= step:
            org, d = self._rays_of(frames.rot, frames.pos, r_wh, p_wh)
            # component-major copies: each component a contiguous block for the casting
            return frames, np.ascontiguousarray(org.transpose(2, 0, 1)), np.ascontiguousarray(d.transpose(2, 3, 0, 1))
        # a long batch in chunks of frames: small temporaries (every value is per frame)
        org3 = np.empty((3, bsz, self._cone_t.shape[0]))
        d3 = np.empty((3, self._cone_t.shape[2], bsz, self._cone_t.shape[0]))
        for b in range(0, bsz, step):
            e = b + step
            org, d = self._rays_of(frames.rot[b:e], frames.pos[b:e], r_wh[b:e], p_wh[b:e])
            org3[:, b:e] = org.transpose(2, 0, 1)
            d3[:, :, b:e] = d.transpose(2, 3, 0, 1)
        return frames, org3, d3

    def _frames(self, q: ArrayLike) -> HandFrames:
        """Forward kinematics of ``q``; one joint vector equal (byte for byte) to the previous
        one gets the previous frames (read-only), as a hand holding still does every frame."""
        qa = np.asarray(q)
        if qa.shape != (self.kinematics.n_joints,) or qa.dtype != np.float64:
            return self.kinematics.forward(qa)
        key = qa.tobytes()
        cached = self._fk_cache
        if cached is not None and cached[0] == key:
            return cached[1]
        frames = self.kinematics.forward(qa)
        frames.rot.setflags(write=False)
        frames.pos.setflags(write=False)
        self._fk_cache = (key, frames)
        return frames

    def _rays_of(self, f_rot: F, f_pos: F, r_wh: F, p_wh: F) -> tuple[F, F]:
        """Origins (B, S, 3) and directions (B, S, 3, C) from link frames (B, 4, 5, ...) and poses."""
        bsz = f_rot.shape[0]
        r_l = f_rot.reshape(bsz, -1, 3, 3)[:, self._link]  # (B, S, 3, 3) link in palm
        p_l = f_pos.reshape(bsz, -1, 3)[:, self._link]  # (B, S, 3)
        rw = r_wh[:, None]
        m = rw @ r_l  # (B, S, 3, 3) link in world
        org = (m @ self._mpos_col)[..., 0]  # (B, S, 3): mount offset, then link origin, then pose
        org += (rw @ p_l[..., None])[..., 0]
        org += p_wh[:, None, :]
        return org, m @ self._cone_t  # (B, S, 3, C): every cone ray of every sensor in one product

    def sensor_rays(self, rot: ArrayLike, pos: ArrayLike, q: ArrayLike) -> SensorRays:
        """Cone rays of every sensor for hand poses ``rot`` ((3, 3) or (B, 3, 3)), ``pos``
        ((3,) or (B, 3), m) and joints ``q`` ((16,) or (B, 16), rad)."""
        r_wh = np.asarray(rot, dtype=np.float64).reshape(-1, 3, 3)
        p_wh = np.asarray(pos, dtype=np.float64).reshape(-1, 3)
        frames, org, d = self._bundle(r_wh, p_wh, q)
        return SensorRays.bundle(org, d, frames=frames, rot=r_wh, pos=p_wh)

    def cast(self, ox: F, oy: F, oz: F, dx: F, dy: F, dz: F) -> F:
        """Nearest hit over the table and every object per ray, m (``inf``: nothing)."""
        t = ray_halfspace_z(oz, dz, self.table_z)
        for obj in self.objects:
            t = np.minimum(t, obj.cast(ox, oy, oz, dx, dy, dz))
        return t

    def _parts(self) -> PartCaster:
        objects = tuple(self.objects)
        if self._caster is None or self._caster.objects != objects:  # identity: objects compare by id
            self._caster = PartCaster(objects)
        return self._caster

    def _nearest(self, org: F, d: F) -> F:
        """Per-ray ``t`` (C, B, S) over the table and the objects for a ray bundle (origins
        (3, B, S), directions (3, C, B, S)), m: the values of :meth:`cast` on the same rays."""
        parts = self._parts()
        bsz = org.shape[1]
        step = max(1, _CHUNK_RAYS // max(1, d.shape[1] * d.shape[3]))
        if bsz <= step:
            return parts.nearest(ray_halfspace_z(org[2], d[2], self.table_z), org, d)
        # a long batch in chunks of frames: the temporaries stay in cache (element-wise
        # work, so the values do not depend on the chunking)
        t = np.empty(d.shape[1:])
        for b in range(0, bsz, step):
            o, dc = org[:, b:b + step], d[:, :, b:b + step]
            t[:, b:b + step] = parts.nearest(ray_halfspace_z(o[2], dc[2], self.table_z), o, dc)
        return t

    def cast_sensors(self, rays: SensorRays) -> tuple[F, F]:
        """``(distance (B, S), per-ray t (B, S, C))`` in m: each sensor's nearest cone hit."""
        if rays.origins is not None and rays.directions is not None:
            t = self._nearest(rays.origins, rays.directions).transpose(1, 2, 0)
        else:
            t = self.cast(*rays.flat()).reshape(rays.shape)
        if self.self_occlusion and rays.frames is not None and rays.rot is not None and rays.pos is not None:
            b = rays.shape[0]
            t_hand = self._occluders.cast(rays.frames, rays.rot, rays.pos, *(a.reshape(b, -1) for a in rays.flat()))
            np.minimum(t, t_hand.reshape(rays.shape), out=t)
        return t.min(axis=-1), t

    def true_distances(self, t: float) -> F:
        """(S,) noise-free distance of every sensor at time ``t`` s, m (``inf``: no target)."""
        rot, pos = self._pose(t)
        if self.self_occlusion:
            d, _ = self.cast_sensors(self.sensor_rays(rot, pos, self.joint_angles(t)))
            return d[0]
        _, org, dirs = self._bundle(rot[None], pos[None], self.joint_angles(t))
        return self._nearest(org, dirs).min(axis=0)[0]

    def sdf(self, points: ArrayLike) -> F:
        """Signed distance of world points to the objects (not the table), m."""
        p = np.asarray(points, dtype=np.float64)
        out = np.full(p.shape[:-1], np.inf)
        for obj in self.objects:
            out = np.minimum(out, obj.sdf(p))
        return out


def default_scene() -> Scene:
    """A 50 x 250 mm cylinder (a bottle) standing on a table in front of the world's default reach.

    The default wrist path (:class:`~handctl.sim.SimWorld`) carries the palm 0.3 m along
    +x with the palmar side forward and the fingers up; the cylinder's near side is then
    10 mm from the flat open hand's palmar face at the end of the reach, and the table top
    is 5 mm below the palm.
    """
    table_z = -0.10
    obj = parse_object("cylinder:d=50,h=250,px=346,py=0", table_z=table_z)
    return Scene([obj], table_z=table_z)


def scene_of(world: SimWorld, *, create: bool = True) -> Scene | None:
    """The scene attached to ``world``; attaches :func:`default_scene` first when there is
    none and ``create`` is true."""
    scene = world.extensions.get(EXTENSION_KEY)
    if scene is None and create:
        scene = default_scene().attach(world)
    if scene is not None and not isinstance(scene, Scene):
        raise TypeError(f"world.extensions[{EXTENSION_KEY!r}] holds {type(scene).__name__}, not a Scene")
    return scene
