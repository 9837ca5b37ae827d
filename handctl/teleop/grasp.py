"""The hand side of teleoperation: a pre-programmed grasp triggered by the decoded force.

As in the paper: when the decoded grasp force exceeds ``close_above_n`` the hand performs
its pre-programmed grasp; while it holds, its grip grows in proportion to the decoded
force (the DLR-HIT Hand II raised its joint stiffness); when the force falls below
``open_below_n`` the hand releases. ``open_below_n < close_above_n`` is the hysteresis
that keeps a noisy force near the threshold from chattering the hand.

What "grip in proportion to the force" means per command mode
(:class:`~handctl.types.CommandMode`), with ``f = min(1, force / full_force_n)``:

* ``ASSIST_FORCE`` (a soft exoskeleton): assistance level ``lo + f (hi - lo)`` of the
  hand's ``assist_level`` range; release sets ``lo``;
* ``JOINT_POSITION`` (a position-controlled hand has no stiffness input; closing further
  into the object squeezes it harder): joints at ``open + c (closed - open)`` with closure
  ``c = min_closure + (1 - min_closure) f``; release returns to ``open``;
* ``DIGIT_VELOCITY`` (no proportional input): ``close_all`` on grasp, ``open_all`` on release.

The saturation at ``full_force_n`` is this controller's choice, made before the hand is
commanded; every command stays inside the hand's declared limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError, UnsupportedCommandError
from ..interfaces import Hand
from ..types import CommandMode

__all__ = ["GraspController", "GraspEvent"]


@dataclass(frozen=True)
class GraspEvent:
    """A grasp (``"grasp"``) or release (``"release"``) at ``timestamp`` s, with the decoded force that caused it."""

    kind: str
    timestamp: float
    force_n: float


class GraspController:
    """Close / hold / release a :class:`~handctl.interfaces.Hand` from a force estimate.

    :param hand: an open, enabled hand with ASSIST_FORCE, JOINT_POSITION or DIGIT_VELOCITY.
    :param close_above_n: decoded force that starts the grasp, N.
    :param open_below_n: decoded force under which a held grasp releases, N (< close_above_n).
    :param full_force_n: force at which the grip is fullest, N.
    :param min_closure: joint-position closure at the grasp threshold, 0..1.
    :param open_posture: joint angles of the open hand, rad (default: 0 clipped into the limits).
    :param closed_posture: joint angles of the pre-programmed grasp, rad (default: 70 % of each range).
    :raises ConfigError: for inconsistent thresholds or postures.
    :raises UnsupportedCommandError: for a hand with none of the three modes.
    """

    def __init__(self, hand: Hand, *, close_above_n: float = 5.0, open_below_n: float = 3.0, full_force_n: float = 20.0,
                 min_closure: float = 0.6, open_posture: ArrayLike | None = None,
                 closed_posture: ArrayLike | None = None) -> None:
        if not (0 <= open_below_n < close_above_n < full_force_n) or not all(
                math.isfinite(v) for v in (open_below_n, close_above_n, full_force_n)):
            raise ConfigError(f"need 0 <= open_below_n < close_above_n < full_force_n, got "
                              f"{open_below_n}, {close_above_n}, {full_force_n}")
        if not 0 <= min_closure <= 1:
            raise ConfigError(f"min_closure must be in 0..1, got {min_closure}")
        self.hand = hand
        self.close_above_n, self.open_below_n, self.full_force_n = close_above_n, open_below_n, full_force_n
        self.min_closure = min_closure
        modes = hand.info.command_modes
        if CommandMode.ASSIST_FORCE in modes:
            self.mode = CommandMode.ASSIST_FORCE
        elif CommandMode.JOINT_POSITION in modes:
            self.mode = CommandMode.JOINT_POSITION
        elif CommandMode.DIGIT_VELOCITY in modes:
            self.mode = CommandMode.DIGIT_VELOCITY
        else:
            raise UnsupportedCommandError(f"{hand.info.backend} has no assist-force, joint-position or velocity mode")
        self._open: NDArray[np.float64] | None = None
        self._closed: NDArray[np.float64] | None = None
        if self.mode is CommandMode.JOINT_POSITION:
            lo = np.array([hand.info.limits[j][0] for j in hand.info.joints])
            hi = np.array([hand.info.limits[j][1] for j in hand.info.joints])
            self._open = np.clip(np.zeros(lo.size), lo, hi) if open_posture is None else np.asarray(open_posture, float)
            self._closed = lo + 0.7 * (hi - lo) if closed_posture is None else np.asarray(closed_posture, float)
            for name, q in (("open_posture", self._open), ("closed_posture", self._closed)):
                if q.shape != lo.shape or np.any(q < lo) or np.any(q > hi):
                    raise ConfigError(f"{name} must have one angle per joint, inside the joint limits")
        self.holding = False
        self.level = 0.0  # grip 0..1 last commanded
        self.events: list[GraspEvent] = []

    def grip_fraction(self, force_n: float) -> float:
        """``min(1, force / full_force_n)`` for a non-negative force (negative decodes count as 0)."""
        return min(1.0, max(0.0, force_n) / self.full_force_n)

    def update(self, force_n: float, timestamp: float) -> GraspEvent | None:
        """Feed one decoded force (N) at ``timestamp`` s; command the hand; return an event or ``None``."""
        event = None
        if not self.holding and force_n > self.close_above_n:
            self.holding = True
            event = GraspEvent("grasp", timestamp, force_n)
        elif self.holding and force_n < self.open_below_n:
            self.holding = False
            event = GraspEvent("release", timestamp, force_n)
        if event is not None:
            self.events.append(event)
        self._command(force_n, event)
        return event

    def _command(self, force_n: float, event: GraspEvent | None) -> None:
        hand = self.hand
        f = self.grip_fraction(force_n) if self.holding else 0.0
        if self.mode is CommandMode.ASSIST_FORCE:
            lo, hi = hand.info.limit("assist_level")
            hand.set_assist_level(lo + f * (hi - lo))
        elif self.mode is CommandMode.JOINT_POSITION:
            assert self._open is not None and self._closed is not None
            c = self.min_closure + (1.0 - self.min_closure) * f if self.holding else 0.0
            hand.set_joint_positions(self._open + c * (self._closed - self._open))
        elif event is not None:
            (hand.close_all if self.holding else hand.open_all)()
        else:
            hand.heartbeat()
        self.level = f
