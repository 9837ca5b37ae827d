"""Grasp candidates, reachability and the five-nearest-neighbour vote (seed 002, Sec. V).

handctl's candidates replace GraspIt!'s: each is a pre-shape of the grip library
(:mod:`handctl.grips`) with an approach direction (the palm normal, pointing from the
hand to the object). A *database* of pre-planned candidates per object comes from the
grips whose taxonomy suits the object's shape, over a fan of approach directions; the
*on-line planner* adds candidates at the demonstrated approach. (Where a grasp planner
such as P2GI on the Allegro scene is available, its candidates can be added through
:class:`CandidateSource`; this package does not depend on it.)

Reachability replaces the seed's CBiRRT check by the scene's clearance checks
(:class:`TableScene`): the wrist must stay above the table, within the arm's reach from
its base, and the approach corridor must clear every other object. The seed's vote
flags the demonstrated pose when at least half of the five known grasps whose palm
normals are closest to it are unreachable (:func:`demonstration_unreachable`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError

__all__ = ["SceneObject", "TableScene", "GraspCandidate", "CandidateSource", "GripDatabase",
           "demonstration_unreachable", "demonstration_rotation", "rotate_about_object", "angle_deg", "SHAPE_GRIPS"]

#: which library grips suit which object shape (the grips' taxonomy, thesis Table 3.1)
SHAPE_GRIPS: dict[str, tuple[str, ...]] = {
    "cylinder": ("cylindrical", "lateral", "standard_tripod_opened"),
    "box": ("cylindrical", "standard_pinch_opened", "chuck_closed"),
    "small": ("standard_pinch_opened", "standard_tripod_opened", "lateral"),
}


def _unit(v: ArrayLike) -> NDArray[np.float64]:
    a = np.asarray(v, dtype=np.float64)
    # np.linalg.norm's own steps for the 2-norm of a flattened array, sqrt(x . x), without
    # its dispatch (this runs tens of thousands of times per grasp; same bits)
    flat = a.ravel(order="K")
    n = math.sqrt(float(flat.dot(flat)))
    if n == 0:
        raise ConfigError("an approach direction must be non-zero")
    return a / n


def _angle_of_units(ua: NDArray[np.float64], ub: NDArray[np.float64]) -> float:
    """:func:`angle_deg` of two directions already through :func:`_unit`."""
    c = float(ua.dot(ub))
    c = 1.0 if c > 1.0 else (-1.0 if c < -1.0 else c)  # np.clip's result, NaN passed through
    return math.degrees(math.acos(c))


def angle_deg(a: ArrayLike, b: ArrayLike) -> float:
    """Angle between two directions, degrees."""
    return _angle_of_units(_unit(a), _unit(b))


@lru_cache(maxsize=512)
def _rotation_x(deg: float) -> NDArray[np.float64]:
    ax = math.radians(deg)
    out = np.array([[1, 0, 0], [0, math.cos(ax), -math.sin(ax)], [0, math.sin(ax), math.cos(ax)]])
    out.flags.writeable = False
    return out


@lru_cache(maxsize=512)
def _rotation_z(deg: float) -> NDArray[np.float64]:
    az = math.radians(deg)
    out = np.array([[math.cos(az), -math.sin(az), 0], [math.sin(az), math.cos(az), 0], [0, 0, 1]])
    out.flags.writeable = False
    return out


def _rotate_unit(unit: NDArray[np.float64], rx_deg: float, rz_deg: float) -> NDArray[np.float64]:
    """:func:`rotate_about_object` of a direction already through :func:`_unit`."""
    return np.asarray(_rotation_z(rz_deg) @ _rotation_x(rx_deg) @ unit)


def rotate_about_object(direction: ArrayLike, rx_deg: float, rz_deg: float) -> NDArray[np.float64]:
    """``direction`` rotated by ``rx_deg`` about the object's x axis, then ``rz_deg`` about
    its z axis (the demonstration hand's two guides, seed Fig. 4b)."""
    return _rotate_unit(_unit(direction), rx_deg, rz_deg)


def demonstration_rotation(base: ArrayLike, desired: ArrayLike, *, current_rx_deg: float = 0.0,
                           current_rz_deg: float = 0.0, step_deg: float = 5.0) -> tuple[float, float]:
    """The demonstration hand's two guide rotations, degrees, that bring its palm normal
    ``base`` closest to ``desired``, turning the least from where the guides are now.

    The guides turn one way only (inputs 3 / 4 of the cursor), so a rotation is reached by
    going forward from ``current_rx_deg`` / ``current_rz_deg``. Candidates lie on a
    ``step_deg`` grid over [0, 360); among those within the same 5-degree band of angle to
    ``desired``, the one with the least forward turning wins (ties: the smaller angles).

    :returns: ``(rx_deg, rz_deg)`` for :func:`rotate_about_object`.
    :raises ConfigError: when ``base`` or ``desired`` is the zero vector.
    """
    best: tuple[float, float, float, float] | None = None
    # angle_deg(rotate_about_object(base, rx, rz), desired) with both directions normalised
    # once for the whole grid instead of once per cell (the same bits)
    unit_base, unit_desired = _unit(base), _unit(desired)
    for rx in np.arange(0.0, 360.0, step_deg):
        for rz in np.arange(0.0, 360.0, step_deg):
            ang = _angle_of_units(_unit(_rotate_unit(unit_base, rx, rz)), unit_desired)
            turn = (rx - current_rx_deg) % 360 + (rz - current_rz_deg) % 360
            key = (round(ang / 5.0), turn, float(rx), float(rz))
            if best is None or key < best:
                best = key
    assert best is not None
    return best[2], best[3]


@dataclass(frozen=True)
class SceneObject:
    """An object standing on the table: :ivar name: label. :ivar x_m, y_m: centre of its
    footprint in the table frame, m. :ivar radius_m: footprint radius, m.
    :ivar height_m: height, m. :ivar shape: ``"cylinder"``, ``"box"`` or ``"small"``."""

    name: str
    x_m: float
    y_m: float
    radius_m: float
    height_m: float
    shape: str = "cylinder"

    @property
    def centre_m(self) -> NDArray[np.float64]:
        return np.array([self.x_m, self.y_m, self.height_m / 2])


@dataclass(frozen=True)
class TableScene:
    """Objects on a table (z = 0 up) in front of an arm, with clearance checks.

    :ivar objects: the recognised objects. :ivar base_m: the arm's shoulder, m.
    :ivar reach_m: farthest wrist position from the shoulder, m.
    :ivar standoff_m: palm-to-object-centre distance at the grasp, beyond the object's radius, m.
    :ivar corridor_m: length of the approach corridor behind the wrist that must be free, m.
    :ivar hand_radius_m: the hand's half width (corridor radius), m.
    :ivar table_clearance_m: lowest wrist height, m.
    """

    objects: tuple[SceneObject, ...]
    base_m: tuple[float, float, float] = (0.0, -0.45, 0.35)
    reach_m: float = 0.85
    standoff_m: float = 0.06
    corridor_m: float = 0.2
    hand_radius_m: float = 0.05
    table_clearance_m: float = 0.03

    def wrist_m(self, obj: SceneObject, palm_normal: ArrayLike) -> NDArray[np.float64]:
        """Wrist position for a grasp of ``obj`` whose palm faces ``palm_normal``."""
        n = _unit(palm_normal)
        return obj.centre_m - n * (obj.radius_m + self.standoff_m)

    def reachable(self, obj: SceneObject, palm_normal: ArrayLike) -> bool:
        """Whether the arm can bring the hand to ``obj`` along ``palm_normal``."""
        n = _unit(palm_normal)
        wrist = self.wrist_m(obj, n)
        if wrist[2] < self.table_clearance_m:
            return False
        if float(np.linalg.norm(wrist - np.asarray(self.base_m))) > self.reach_m:
            return False
        # the corridor from the wrist back along -n must clear the table and the others
        for s in np.linspace(0.0, self.corridor_m, 9):
            p = wrist - n * s
            if p[2] < self.table_clearance_m:
                return False
            for other in self.objects:
                if other is obj or other.name == obj.name:
                    continue
                d = math.hypot(p[0] - other.x_m, p[1] - other.y_m)
                if d < other.radius_m + self.hand_radius_m and p[2] < other.height_m + self.hand_radius_m:
                    return False
        return True

    def object(self, name: str) -> SceneObject:
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(f"no object {name!r} in the scene; objects: {[o.name for o in self.objects]}")


@dataclass(frozen=True)
class GraspCandidate:
    """A grasp offered to the user.

    :ivar object: the object's name. :ivar grip: a grip library name.
    :ivar palm_normal: (3,) unit approach direction (hand -> object).
    :ivar quality: 0..1, higher is better (pre-planned score).
    :ivar reachable: the scene's verdict (``None`` until checked).
    :ivar source: ``"database"`` or ``"planner"``.
    """

    object: str
    grip: str
    palm_normal: tuple[float, float, float]
    quality: float
    reachable: bool | None = None
    source: str = "database"


class CandidateSource(Protocol):
    """Something that proposes grasps: a database lookup or an on-line planner."""

    def database(self, obj: SceneObject) -> list[GraspCandidate]:
        """Pre-planned grasps of ``obj``."""
        ...

    def plan_near(self, obj: SceneObject, palm_normal: NDArray[np.float64]) -> list[GraspCandidate]:
        """New grasps seeded by a demonstrated approach."""
        ...


def _approach_quality(shape: str, n: NDArray[np.float64]) -> float:
    """How well an approach suits a shape: side grasps for cylinders and boxes, top
    grasps for small objects (a smooth score in 0..1)."""
    side = math.sqrt(max(0.0, 1.0 - n[2] ** 2))  # 1 for horizontal, 0 for vertical
    top = max(0.0, -n[2])  # palm facing down
    return {"cylinder": 0.4 + 0.6 * side, "box": 0.5 + 0.5 * max(side, top), "small": 0.4 + 0.6 * top}.get(shape, 0.5)


@dataclass(frozen=True)
class GripDatabase:
    """Candidates from the grip library: suitable grips x a fan of approach directions.

    :ivar grips: grip names by object shape (default :data:`SHAPE_GRIPS`).
    :ivar azimuths_deg: approach azimuths of the pre-planned fan, degrees.
    :ivar elevations_deg: approach elevations (0 horizontal, -90 from straight above).
    """

    grips: dict[str, tuple[str, ...]] | None = None
    azimuths_deg: tuple[float, ...] = tuple(range(0, 360, 30))
    elevations_deg: tuple[float, ...] = (0.0, -45.0, -90.0)

    def _grips(self, shape: str) -> tuple[str, ...]:
        return (self.grips or SHAPE_GRIPS).get(shape, SHAPE_GRIPS["cylinder"])

    def database(self, obj: SceneObject) -> list[GraspCandidate]:
        out = []
        for rank, grip in enumerate(self._grips(obj.shape)):
            for el in self.elevations_deg:
                for az in (self.azimuths_deg if el > -90 else (0.0,)):
                    n = _direction(az, el)
                    q = _approach_quality(obj.shape, n) * (1.0 - 0.1 * rank)
                    out.append(GraspCandidate(obj.name, grip, _tuple3(n), round(q, 6)))
        return sorted(out, key=lambda c: -c.quality)

    def plan_near(self, obj: SceneObject, palm_normal: NDArray[np.float64]) -> list[GraspCandidate]:
        n = _unit(palm_normal)
        return [GraspCandidate(obj.name, grip, _tuple3(n), round(_approach_quality(obj.shape, n) * (1.0 - 0.1 * rank), 6),
                               source="planner")
                for rank, grip in enumerate(self._grips(obj.shape))]


def _direction(azimuth_deg: float, elevation_deg: float) -> NDArray[np.float64]:
    """Palm normal pointing toward the object: from azimuth (about z, 0 = +x) and
    elevation (negative: from above, pointing down)."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def _tuple3(v: NDArray[np.float64]) -> tuple[float, float, float]:
    return (round(float(v[0]), 9), round(float(v[1]), 9), round(float(v[2]), 9))


def check_reachability(scene: TableScene, candidates: Sequence[GraspCandidate]) -> list[GraspCandidate]:
    """Candidates with ``reachable`` filled in from the scene's clearance checks."""
    return [c if c.reachable is not None else replace(c, reachable=scene.reachable(scene.object(c.object), c.palm_normal))
            for c in candidates]


def demonstration_unreachable(palm_normal: ArrayLike, known: Sequence[GraspCandidate], *, k: int = 5,
                              fraction: float = 0.5) -> bool:
    """The seed's vote: among the ``k`` checked grasps whose palm normals are closest to
    the demonstrated one, are at least ``fraction`` of them unreachable?

    ``False`` when fewer than ``k`` grasps have been checked (no evidence yet).
    """
    checked = [c for c in known if c.reachable is not None]
    if len(checked) < k:
        return False
    n = _unit(palm_normal)
    normals = np.array([c.palm_normal for c in checked])
    closeness = normals @ n  # cosine: larger is closer
    order = np.argsort(-closeness, kind="stable")[:k]
    unreachable = sum(1 for i in order if not checked[i].reachable)
    return unreachable >= fraction * k


__all__ += ["check_reachability"]
