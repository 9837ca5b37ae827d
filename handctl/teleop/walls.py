"""Planar virtual walls the teleoperated wrist never crosses (the table, the pedestal).

A :class:`PlanarWall` keeps the free side ``normal . x >= offset_m``. Near a wall the
target is pushed away (the repelling term): a point at signed distance ``s`` below the
influence distance ``rho`` moves to ``rho exp((s - rho) / rho)``, a smooth (C1) map that
leaves points beyond ``rho`` alone and sends everything else, however deep behind the
wall, to a strictly positive distance. :meth:`VirtualWalls.constrain` applies every wall
and then, as the hard constraint, projects onto any wall still violated (walls that are
not orthogonal can push a point back through each other) until none is.

Applied to the 20 Hz targets *before* the interpolator: the free region (an intersection
of half-spaces) is convex, so the straight path from one allowed set-point to the next
stays in it, and projection is non-expansive, so the walls never raise the set-point's
speed above the interpolator's limit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError

__all__ = ["PlanarWall", "VirtualWalls", "box_walls"]

F = NDArray[np.float64]


@dataclass(frozen=True)
class PlanarWall:
    """The half-space ``normal . x >= offset_m`` is free; ``influence_m`` is the repelling band.

    :raises ConfigError: for a zero normal or a negative influence.
    """

    name: str
    normal: tuple[float, float, float]
    offset_m: float
    influence_m: float = 0.05
    unit: F = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = np.asarray(self.normal, dtype=np.float64)
        norm = float(np.linalg.norm(n))
        if n.shape != (3,) or not norm > 0 or not math.isfinite(norm) or not self.influence_m >= 0:
            raise ConfigError(f"wall {self.name!r}: need a non-zero 3-D normal and influence_m >= 0")
        object.__setattr__(self, "unit", n / norm)

    def distance_m(self, position_m: ArrayLike) -> F:
        """Signed distance(s) to the wall, m (negative: behind it)."""
        return np.asarray(np.asarray(position_m, dtype=np.float64) @ self.unit - self.offset_m)


class VirtualWalls:
    """A set of planar walls applied to targets."""

    def __init__(self, walls: Sequence[PlanarWall]) -> None:
        self.walls = tuple(walls)

    def constrain(self, position_m: ArrayLike) -> F:
        """The target moved off the walls: repelled inside the bands, never behind a wall.

        :raises ConfigError: when the walls leave no free space near the point.
        """
        p = np.array(position_m, dtype=np.float64)
        for w in self.walls:
            s = float(w.distance_m(p))
            rho = w.influence_m
            if rho > 0 and s < rho:
                p = p + (rho * math.exp((s - rho) / rho) - s) * w.unit
            elif s < 0:
                p = p - s * w.unit
        for _ in range(100):  # hard constraint: project until no wall is violated
            worst = min(self.walls, key=lambda w: float(w.distance_m(p)), default=None)
            if worst is None or float(worst.distance_m(p)) >= 0:
                return p
            p = p - float(worst.distance_m(p)) * worst.unit
        raise ConfigError(f"the virtual walls {[w.name for w in self.walls]} leave no free space near {np.asarray(position_m).tolist()}")

    def violations(self, positions_m: ArrayLike, tol_m: float = 1e-9) -> int:
        """How many of the (n, 3) positions lie behind any wall (by more than ``tol_m``)."""
        p = np.atleast_2d(np.asarray(positions_m, dtype=np.float64))
        bad = np.zeros(p.shape[0], dtype=bool)
        for w in self.walls:
            bad |= w.distance_m(p) < -tol_m
        return int(bad.sum())


def box_walls(limits: dict[str, tuple[float, float]], margin_m: float = 0.01, influence_m: float = 0.02) -> list[PlanarWall]:
    """Six walls ``margin_m`` inside an arm's workspace box (``DeviceInfo.limits`` x_m, y_m, z_m)."""
    walls = []
    for axis, name in enumerate(("x_m", "y_m", "z_m")):
        lo, hi = limits[name]
        n = [0.0, 0.0, 0.0]
        n[axis] = 1.0
        walls.append(PlanarWall(f"{name[0]} min", (n[0], n[1], n[2]), lo + margin_m, influence_m))
        walls.append(PlanarWall(f"{name[0]} max", (-n[0], -n[1], -n[2]), -(hi - margin_m), influence_m))
    return walls
