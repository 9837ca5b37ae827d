"""Turning a P2GI plan and grasp phase into commands for either kind of hand.

* :class:`JointPositionOutput` (``CommandMode.JOINT_POSITION``, e.g. ``sim://hand/allegro``):
  the joints along the planned path at the current phase, clipped into the hand's limits
  as :meth:`~handctl.p2gi.planning.GraspPlan.joints_at` already keeps them.
* :class:`DigitVelocityOutput` (``CommandMode.DIGIT_VELOCITY``, e.g. the Robo-Limb): the
  posture becomes the nearest grip pre-shape of ``handctl.grips`` (:data:`POSTURE_GRIPS`),
  and the phase the closure of the grip's closing digits, from their pre-shape (phase 0)
  to closed (phase 1). Each digit is driven toward its target closure with open / close /
  stop commands against the closure the hand reports (``HandState.closure``, which the
  Robo-Limb's current listener estimates).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ..errors import UnsupportedCommandError
from ..grips.derivation import LIBRARY_SPECS, GripSpec
from ..hands import GraspPosture
from ..interfaces import Hand
from ..types import CommandMode, DigitMotion, HandState
from .planning import GraspPlan

__all__ = ["HandOutput", "JointPositionOutput", "DigitVelocityOutput", "POSTURE_GRIPS", "output_for"]

F = NDArray[np.float64]

#: the Robo-Limb grip realising each P2GI posture (grip taxonomy of the grips library)
POSTURE_GRIPS: Mapping[GraspPosture, str] = {
    GraspPosture.POWER: "cylindrical",
    GraspPosture.PRECISION: "standard_pinch_closed",
    GraspPosture.LATERAL: "lateral",
}


class HandOutput(Protocol):
    def command(self, plan: GraspPlan, phase: float, state: HandState) -> None:
        """Move the hand toward ``plan`` at grasp phase ``phase`` (0..1)."""
        ...


class JointPositionOutput:
    """Joint targets for a JOINT_POSITION hand whose joints are the plan's."""

    def __init__(self, hand: Hand) -> None:
        if CommandMode.JOINT_POSITION not in hand.info.command_modes:
            raise UnsupportedCommandError(f"{hand.info.backend} does not take joint positions; "
                                          "use DigitVelocityOutput for a digit-velocity hand")
        self.hand = hand

    def command(self, plan: GraspPlan, phase: float, state: HandState) -> None:
        self.hand.set_joint_positions(plan.joints_at(phase))


class DigitVelocityOutput:
    """Digit commands for a DIGIT_VELOCITY hand through the grips library's pre-shapes.

    :param hand: an open, enabled hand.
    :param tolerance: closure error under which a digit is stopped (0..1).
    """

    def __init__(self, hand: Hand, *, tolerance: float = 0.03, grips: Mapping[GraspPosture, str] | None = None) -> None:
        if CommandMode.DIGIT_VELOCITY not in hand.info.command_modes:
            raise UnsupportedCommandError(f"{hand.info.backend} does not take digit velocities; "
                                          "use JointPositionOutput for a joint-position hand")
        self.hand = hand
        self.tolerance = float(tolerance)
        specs = {s.name: s for s in LIBRARY_SPECS}
        self.grips: dict[GraspPosture, GripSpec] = {p: specs[g] for p, g in (grips or POSTURE_GRIPS).items()}
        self._motion: dict[str, DigitMotion] = {}

    def targets(self, posture: GraspPosture, phase: float, digits: tuple[str, ...]) -> F:
        """Target closure per digit (0..1) for ``posture`` at ``phase``."""
        spec = self.grips[GraspPosture(posture)]
        s = float(np.clip(phase, 0.0, 1.0))
        out = []
        for d in digits:
            pre = float(spec.preshape.get(d, 0.0))
            out.append(pre + s * (1.0 - pre) if d in spec.closes else pre)
        return np.asarray(out)

    def command(self, plan: GraspPlan, phase: float, state: HandState) -> None:
        target = self.targets(plan.posture, phase, state.digits)
        for i, d in enumerate(state.digits):
            err = float(target[i] - state.closure[i])
            motion = DigitMotion.STOP if abs(err) <= self.tolerance else (
                DigitMotion.CLOSE if err > 0 else DigitMotion.OPEN)
            if self._motion.get(d) is motion:
                continue
            self.hand.move_digit(d, motion)
            self._motion[d] = motion
        self.hand.heartbeat()


def output_for(hand: Hand) -> JointPositionOutput | DigitVelocityOutput:
    """The output adapter for ``hand``'s command mode (joint positions preferred).

    :raises UnsupportedCommandError: for a hand with neither mode.
    """
    modes = hand.info.command_modes
    if CommandMode.JOINT_POSITION in modes:
        return JointPositionOutput(hand)
    if CommandMode.DIGIT_VELOCITY in modes:
        return DigitVelocityOutput(hand)
    raise UnsupportedCommandError(f"{hand.info.backend}: P2GI drives JOINT_POSITION or DIGIT_VELOCITY hands, "
                                  f"this one accepts {sorted(m.value for m in modes)}")
