"""When P2GI has a posture decision, and what the hand does before it has one.

Seed 000's decoder infers the posture from the hand-object relation seen in the point
cloud (section II-C); with no cloud there is nothing to infer it from. The decoder still
returns *some* class on an empty input (the zero centre and zero principal values are far
from every training sample), and acting on it is what went wrong in the closed-loop
evaluation (``p2gi_diagnose.posture_steps``, tuning seeds 21-22):

* before the object entered the map the decision was "power" on nothing, so the hand took
  the power pre-shape for most of the reach, whatever the user intended; on a lateral
  pinch the flat fingers then saw the card or the file from places the lateral pre-shape
  never reaches (60-70 points instead of 15), the decoder answered "precision", and the
  fingers closed along that path (card / file: 0.00-0.34 of the decisions right in closed
  loop, 0.95-1.00 on the same reaches with the pre-shape held at the intended posture);
* the fingers began to close on the empty-cloud decision, and the velocity ramp had
  already counted it up to full speed.

:class:`PostureDecision` therefore makes the decision a function of the cloud: with fewer
than ``min_points`` object points the controller is **undecided**, the plan is the neutral
pre-shape (``neutral``, by default the precision pre-shape: on the tuning seeds a flat
power or a curled lateral pre-shape kept some objects out of the sensors' view, so no
decision ever came; the paper does not say what the hand does before its first
decision, so this is our choice), and the closing speed is 0 (the EMG cannot close a hand that has not seen the
object; the ramp restarts when a decision exists). The same rule holds for pre-assigned
decisions (the staged protocol's first stage), so the training reaches show the sensors
the same early views as the reaches in use. Once decided, the class probabilities can be
smoothed over the reach (``smoothing``: an exponential average, ``0`` keeps the newest
step's probabilities alone), a plain form of the evidence accumulation that the decision
based velocity ramp (Supplementary Note 4) applies to the speed.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError
from ..hands import GraspPosture
from .planning import VelocityRamp

__all__ = ["PostureDecision", "POSTURES"]

F = NDArray[np.float64]
#: the posture decoder's class order (``training.py``'s default ``classes``)
POSTURES = (GraspPosture.POWER, GraspPosture.PRECISION, GraspPosture.LATERAL)


class PostureDecision:
    """The posture to plan for at each step (see the module docstring).

    :param min_points: object points the cloud needs before a decision exists (>= 1).
    :param neutral: the pre-shape planned while undecided.
    :param smoothing: 0..1, weight kept by the running average of the class
        probabilities per step (0: none).
    :param gate: ``False`` decides on any cloud, even an empty one, and lets the fingers
        close on it (the behaviour before this module; kept for the ablation).
    :raises ConfigError: for values outside those ranges.
    """

    def __init__(self, min_points: int = 3, *, neutral: GraspPosture = GraspPosture.PRECISION,
                 smoothing: float = 0.6, gate: bool = True) -> None:
        if min_points < 1:
            raise ConfigError(f"min_points must be >= 1, got {min_points}")
        if not 0.0 <= smoothing < 1.0:
            raise ConfigError(f"smoothing must be in [0, 1), got {smoothing}")
        self.min_points = int(min_points)
        self.neutral = GraspPosture(neutral)
        self.smoothing = float(smoothing)
        self.gate = bool(gate)
        self.reset()

    def reset(self) -> None:
        """Forget the reach (a new reach starts undecided)."""
        self._avg: F | None = None

    def decide(self, probabilities: F, n_points: int, assigned: GraspPosture | None = None) -> tuple[GraspPosture, bool]:
        """``(posture to plan for, decided)`` of one step.

        :param probabilities: (3,) decoder output (power, precision, lateral); ignored when
            ``assigned`` is given (it may then be nan).
        :param n_points: object points in the cloud the decoder saw.
        :param assigned: a pre-assigned decision, or None.
        """
        if self.gate and n_points < self.min_points:
            self._avg = None
            return self.neutral, False
        if assigned is not None:
            return assigned, True
        p = np.asarray(probabilities, dtype=np.float64)
        if not np.all(np.isfinite(p)):  # no decoder (an assigned stage without assignment)
            return POSTURES[0], True
        if self.smoothing > 0.0:
            self._avg = p.copy() if self._avg is None else self.smoothing * self._avg + (1.0 - self.smoothing) * p
            p = self._avg
        return POSTURES[int(np.argmax(p))], True

    @staticmethod
    def gain(ramp: VelocityRamp, posture: GraspPosture, decided: bool) -> float:
        """The closing-speed gain: the velocity ramp's for a decision, 0 while undecided
        (and the ramp starts again from its first step)."""
        if decided:
            return ramp.update(posture)
        ramp.reset()
        return 0.0
