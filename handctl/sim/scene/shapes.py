"""Objects of the scene: spheres, capped cylinders, boxes/plates and composites of them.

Every primitive has its own frame whose origin is the centre of its bottom face and whose
+z is "up" for the object standing on a table: a sphere's centre is at ``(0, 0, r)``, a
cylinder spans ``0 <= z <= h`` about the z axis, a box spans ``|x| <= l/2, |y| <= w/2,
0 <= z <= h``. ``rot``/``pos`` place that frame in the world, so any pose is allowed.

Each primitive offers exact ray casting (:mod:`.raycast`) and a signed distance (used to
find finger contacts and to project them onto the surface).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import ConfigError
from .raycast import F, ray_box, ray_boxes, ray_capped_cylinder, ray_capped_cylinders, ray_sphere, ray_spheres

__all__ = ["Primitive", "Sphere", "Cylinder", "Box", "SceneObject", "PartCaster"]


@dataclass(frozen=True, eq=False)
class Primitive:
    """Base of the solids. ``rot`` (3, 3) and ``pos`` (3,) map the local frame to the world (m)."""

    rot: NDArray[np.float64] = field(default_factory=lambda: np.eye(3))
    pos: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))

    def placed(self, rot: ArrayLike, pos: ArrayLike) -> Primitive:
        """This primitive moved by the transform ``(rot, pos)`` (applied after its own)."""
        r = np.asarray(rot, dtype=np.float64)
        return replace(self, rot=r @ self.rot, pos=r @ self.pos + np.asarray(pos, dtype=np.float64))

    def _local_rays(self, ox: F, oy: F, oz: F, dx: F, dy: F, dz: F) -> tuple[F, F, F, F, F, F]:
        # p_local = R^T (o - pos), d_local = R^T d, written out per component
        r = self.rot
        ax, ay, az = ox - self.pos[0], oy - self.pos[1], oz - self.pos[2]
        return (r[0, 0] * ax + r[1, 0] * ay + r[2, 0] * az,
                r[0, 1] * ax + r[1, 1] * ay + r[2, 1] * az,
                r[0, 2] * ax + r[1, 2] * ay + r[2, 2] * az,
                r[0, 0] * dx + r[1, 0] * dy + r[2, 0] * dz,
                r[0, 1] * dx + r[1, 1] * dy + r[2, 1] * dz,
                r[0, 2] * dx + r[1, 2] * dy + r[2, 2] * dz)

    def local_points(self, points: ArrayLike) -> NDArray[np.float64]:
        """(..., 3) world points in the primitive's frame."""
        return (np.asarray(points, dtype=np.float64) - self.pos) @ self.rot

    def cast(self, ox: F, oy: F, oz: F, dx: F, dy: F, dz: F) -> F:
        """Nearest hit distance ``t >= 0`` per ray (``inf`` for a miss), m."""
        raise NotImplementedError

    def sdf(self, points: ArrayLike) -> NDArray[np.float64]:
        """Signed distance of (..., 3) world points (negative inside), m."""
        raise NotImplementedError

    @property
    def center(self) -> NDArray[np.float64]:
        """World position of the solid's centre (the default grasp centre), m."""
        raise NotImplementedError


@dataclass(frozen=True, eq=False)
class Sphere(Primitive):
    """Sphere of ``radius`` m resting on its local origin."""

    radius: float = 0.025

    @property
    def center(self) -> NDArray[np.float64]:
        return self.pos + self.rot[:, 2] * self.radius

    def cast(self, ox: F, oy: F, oz: F, dx: F, dy: F, dz: F) -> F:
        c = self.center
        return ray_sphere(ox, oy, oz, dx, dy, dz, float(c[0]), float(c[1]), float(c[2]), self.radius)

    def sdf(self, points: ArrayLike) -> NDArray[np.float64]:
        return np.asarray(np.linalg.norm(np.asarray(points, dtype=np.float64) - self.center, axis=-1) - self.radius)


@dataclass(frozen=True, eq=False)
class Cylinder(Primitive):
    """Capped cylinder of ``radius`` and ``height`` m, axis along local z from 0 to ``height``."""

    radius: float = 0.025
    height: float = 0.12

    @property
    def center(self) -> NDArray[np.float64]:
        return self.pos + self.rot[:, 2] * (0.5 * self.height)

    def cast(self, ox: F, oy: F, oz: F, dx: F, dy: F, dz: F) -> F:
        return ray_capped_cylinder(*self._local_rays(ox, oy, oz, dx, dy, dz), self.radius, self.height)

    def sdf(self, points: ArrayLike) -> NDArray[np.float64]:
        p = self.local_points(points)
        q0 = np.hypot(p[..., 0], p[..., 1]) - self.radius
        q1 = np.abs(p[..., 2] - 0.5 * self.height) - 0.5 * self.height
        outside = np.hypot(np.maximum(q0, 0.0), np.maximum(q1, 0.0))
        return np.asarray(np.minimum(np.maximum(q0, q1), 0.0) + outside)


@dataclass(frozen=True, eq=False)
class Box(Primitive):
    """Box of ``size`` (length x, width y, height z) m standing on its local origin."""

    size: tuple[float, float, float] = (0.05, 0.05, 0.05)

    @property
    def center(self) -> NDArray[np.float64]:
        return self.pos + self.rot[:, 2] * (0.5 * self.size[2])

    def cast(self, ox: F, oy: F, oz: F, dx: F, dy: F, dz: F) -> F:
        lx, ly, lz = (0.5 * self.size[0], 0.5 * self.size[1], self.size[2])
        return ray_box(*self._local_rays(ox, oy, oz, dx, dy, dz), (-lx, -ly, 0.0), (lx, ly, lz))

    def sdf(self, points: ArrayLike) -> NDArray[np.float64]:
        p = self.local_points(points)
        half = np.array([0.5 * self.size[0], 0.5 * self.size[1], 0.5 * self.size[2]])
        q = np.abs(p - np.array([0.0, 0.0, half[2]])) - half
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
        return np.asarray(np.minimum(q.max(axis=-1), 0.0) + outside)


@dataclass(frozen=True, eq=False)
class SceneObject:
    """A named object made of one or more primitives (a composite when more than one).

    :ivar name: e.g. ``"cylinder:d=50,h=120"`` or ``"jar"``.
    :ivar parts: the solids, in world coordinates.
    :ivar grasp_part: index of the part a grasp aims at (the pencil, not its holder).
    :ivar size_m: the size the P2GI shape estimator reports (diameter or thickness), m.
    """

    name: str
    parts: tuple[Primitive, ...]
    grasp_part: int = 0
    size_m: float = float("nan")

    def __post_init__(self) -> None:
        if not self.parts:
            raise ConfigError("a scene object needs at least one part")
        if not 0 <= self.grasp_part < len(self.parts):
            raise ConfigError(f"grasp_part {self.grasp_part} out of range for {len(self.parts)} parts")

    def cast(self, ox: F, oy: F, oz: F, dx: F, dy: F, dz: F) -> F:
        """Nearest hit over every part, m (``inf`` for a miss)."""
        t = self.parts[0].cast(ox, oy, oz, dx, dy, dz)
        for part in self.parts[1:]:
            t = np.minimum(t, part.cast(ox, oy, oz, dx, dy, dz))
        return t

    def sdf(self, points: ArrayLike) -> NDArray[np.float64]:
        """Signed distance to the union of the parts, m."""
        d = self.parts[0].sdf(points)
        for part in self.parts[1:]:
            d = np.minimum(d, part.sdf(points))
        return d

    def sdf_gradient(self, points: ArrayLike, h: float = 1e-5) -> NDArray[np.float64]:
        """(..., 3) unit outward normal estimate by central differences."""
        p = np.asarray(points, dtype=np.float64)
        g = np.stack([self.sdf(p + h * e) - self.sdf(p - h * e) for e in np.eye(3)], axis=-1)
        n = np.linalg.norm(g, axis=-1, keepdims=True)
        return np.asarray(g / np.where(n > 0, n, 1.0))

    @property
    def grasp_center(self) -> NDArray[np.float64]:
        """World point a grasp aims at (centre of the grasped part), m."""
        return self.parts[self.grasp_part].center

    def placed(self, rot: ArrayLike, pos: ArrayLike) -> SceneObject:
        """The object moved rigidly by ``(rot, pos)``."""
        return replace(self, parts=tuple(p.placed(rot, pos) for p in self.parts))


def _local_bundle(rot: F, pos: F, org: F, d: F) -> tuple[F, F]:
    """Ray bundles in the frames of P primitives at once.

    :param rot: (P, 3, 3) and ``pos`` (P, 3): the primitives' frames in the world.
    :param org: origins by component, (3, B, S): one per sensor (a cone's rays share it).
    :param d: directions by component, (3, C, B, S).
    :returns: local origins (3, P, B, S) and directions (3, P, C, B, S). Component ``i``
        is ``(r0i a0 + r1i a1) + r2i a2`` with ``a = o - pos``: the roundings of
        :meth:`Primitive._local_rays`, evaluated on contiguous blocks.
    """
    coef = rot.transpose(1, 2, 0)  # (k, i, P): r[k, i] of each primitive
    a = org[:, None] - pos.T[:, :, None, None]  # (k, P, B, S)
    ta = a[:, None] * coef[..., None, None]  # (k, i, P, B, S)
    lo = ta[0] + ta[1]
    lo += ta[2]
    td = d[:, None, None] * coef[..., None, None, None]  # (k, i, P, C, B, S)
    ld = td[0] + td[1]
    ld += td[2]
    return lo, ld


class PartCaster:
    """Every part of some objects grouped by kind, with the kind's parameters stacked, so
    that a bundle of rays meets all spheres in one broadcast, all cylinders in another and
    all boxes in a third (the fast path of :meth:`Scene.cast_sensors
    <handctl.sim.scene.scene.Scene.cast_sensors>`). The distances are those of each part's
    :meth:`~Primitive.cast`, bit for bit: the same formulas evaluated on the same numbers,
    each ray origin once per sensor rather than once per cone ray.

    Arrays are component-major with the cone ray before batch and sensor, ``(3, C, B, S)``,
    so that every operand is contiguous and an origin (one per sensor) meets its cone's
    rays along an outer axis.

    Parts are taken as immutable (frozen dataclasses); a new object list needs a new caster.
    A part of an unknown kind is cast through its own :meth:`~Primitive.cast`.
    """

    def __init__(self, objects: tuple[SceneObject, ...]) -> None:
        self.objects = objects
        #: (kind, index within the kind) of every part, in object and part order
        self.order: list[tuple[str, int]] = []
        sph: list[Sphere] = []
        cyl: list[Cylinder] = []
        box: list[Box] = []
        other: list[Primitive] = []
        for part in (p for o in objects for p in o.parts):
            if type(part) is Sphere:
                self.order.append(("sphere", len(sph)))
                sph.append(part)
            elif type(part) is Cylinder:
                self.order.append(("cylinder", len(cyl)))
                cyl.append(part)
            elif type(part) is Box:
                self.order.append(("box", len(box)))
                box.append(part)
            else:  # a kind of its own (or a subclass): cast through its own method
                self.order.append(("other", len(other)))
                other.append(part)
        col = (slice(None), None, None, None)  # a (P,) parameter against (P, C, B, S)
        self._sph = None
        if sph:
            centre = np.array([p.center for p in sph])  # (P, 3), as Sphere.center computes it
            self._sph = (np.ascontiguousarray(centre.T)[:, :, None, None], np.array([p.radius for p in sph])[col])
        self._cyl = None
        if cyl:
            h = np.array([p.height for p in cyl])
            self._cyl = (np.array([p.rot for p in cyl]), np.array([p.pos for p in cyl]),
                         np.array([p.radius for p in cyl])[col], np.stack([np.zeros_like(h), h])[:, :, None, None, None])
        self._box = None
        if box:
            half = np.array([(0.5 * p.size[0], 0.5 * p.size[1]) for p in box]).T  # (2, P)
            top = np.array([p.size[2] for p in box])
            self._box = (np.array([p.rot for p in box]), np.array([p.pos for p in box]),
                         np.stack([-half[0], -half[1], np.zeros_like(top)])[:, :, None, None, None],
                         np.stack([half[0], half[1], top])[:, :, None, None, None])
        self._other = other

    def nearest(self, t: F, org: F, d: F) -> F:
        """``t`` (C, B, S) lowered in place to the nearest part hit of each ray, m.

        :param org: ray origins by component (3, B, S), one per sensor, m.
        :param d: unit directions by component (3, C, B, S).
        """
        hits: dict[str, F] = {}
        if self._sph is not None:
            centre, r = self._sph
            hits["sphere"] = ray_spheres((org[:, None] - centre)[:, :, None], d[:, None], r)  # (3, P, 1, B, S)
        if self._cyl is not None:
            rot, pos, r, caps = self._cyl
            lo, ld = _local_bundle(rot, pos, org, d)
            hits["cylinder"] = ray_capped_cylinders(lo[:, :, None], ld, r, caps)
        if self._box is not None:
            rot, pos, lo_b, hi_b = self._box
            lo, ld = _local_bundle(rot, pos, org, d)
            hits["box"] = ray_boxes(lo[:, :, None], ld, lo_b, hi_b)
        if self._other:
            shape = d.shape[1:]
            flat = [np.broadcast_to(org[i], shape).reshape(-1) for i in range(3)] + [c.reshape(-1) for c in d]
            hits["other"] = np.stack([p.cast(*flat).reshape(shape) for p in self._other])
        for kind, i in self.order:  # in part order, as SceneObject.cast and Scene.cast take them
            np.minimum(t, hits[kind][i], out=t)
        return t
