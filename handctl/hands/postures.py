"""The grasp postures a hand description can be asked for (seed 000's three primary ones)."""

from __future__ import annotations

import enum

__all__ = ["GraspPosture"]


class GraspPosture(str, enum.Enum):
    """The three primary grasp postures of seed 000 (more than 70 % of human grasps)."""

    POWER = "power"
    PRECISION = "precision"
    LATERAL = "lateral"
