"""A simulated subject who watches the arm and corrects: the demo's closed loop (seed 004).

The paper's subjects teleoperated "in sight of the robot's workspace" and, "after a few
failed attempts", grasped the ball and put it back. This subject does the same with the
arm it sees, not with a script:

* **Task**: go above the ball, down to it, squeeze (the decoded force closes the hand),
  lift, go above the place spot, down, let go, lift away. Each step has a goal in the
  *arm's* frame (the ball, the spot); the subject's intended wrist position is the goal
  mapped back through the 1:1 mapping plus a **correction** it learns while watching.
* **Visual feedback**: the subject sees the arm's measured position ``delay_s`` late
  (default 0.20 s, a human visuomotor reaction time), judges it over ``average_s`` (a
  running mean: the decoded arm jitters), and, once its own wrist has reached its
  intention and both it and the arm it sees are nearly still, integrates the seen error
  (goal minus seen arm) into the correction at
  ``gain_per_s`` (default 1.5 /s: a corrective-movement time constant of ~0.7 s). It does
  not integrate while either is moving (people wait for a slow, lagging robot to settle
  before correcting it; integrating the transit lag would wind up), and the correction is
  bounded to ``max_correction_m`` per axis (the wrist stays in its reach).
* **Success and retries**: it grasps when it has seen the arm within ``tolerance_m`` of
  the goal for ``settle_s``; it sees (late) whether the ball came with the hand; a missed
  grasp makes it let go and approach again; a ball dropped on the way lies where it fell
  and is approached there. Past ``give_up_s`` in one step it proceeds anyway (and will see
  the failure).
* **Body**: the wrist follows the intention like a critically damped second-order system
  (time constant ``0.15 s``) capped at 0.3 m/s (the TA sessions' speed), orientation the
  same at 1.2 rad/s; the grasp force ramps at 30 N/s. The EMG comes from the same
  gravity-compensation / synergy model, electrodes and noise law as the training session
  (:mod:`.teleop_subject`), sample by sample at 100 Hz, 40 ms ahead of the motion.

The delay, gain, tolerance and body constants are modelling choices stated here, set
from the human-motor-control ranges quoted above and checked on seeds 4-7 (the demo's
figures are reported on seeds 0-3); nothing makes the decoder's errors smaller than
they are in the open-loop replay: the subject can only move its own arm.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .teleop_subject import (
    EMG_RATE_HZ,
    GRASP_EULER,
    HOME_HUMAN_M,
    SubjectParams,
    _activations,
    _mixing,
    _reachable,
)

__all__ = ["ClosedLoopSubject", "BallWorld", "FeedbackParams"]

F = NDArray[np.float64]
_LEAD = 4  # samples at 100 Hz: muscles fire 40 ms before the motion


@dataclass(frozen=True)
class FeedbackParams:
    """The subject's visual-feedback loop (see the module docstring for the reasons)."""

    delay_s: float = 0.20
    gain_per_s: float = 1.5
    tolerance_m: float = 0.03
    settle_s: float = 0.4
    still_m_s: float = 0.03  # "nearly still": the seen arm's (averaged) speed and the wrist's, m/s
    average_s: float = 0.5  # the subject judges the jittering arm's position over about this long
    max_correction_m: float = 0.20
    give_up_s: float = 10.0
    grasp_force_n: float = 12.0
    squeeze_s: float = 1.0  # holds the squeeze this long before looking whether the ball came
    hover_m: float = 0.10  # above the ball / spot before going down


@dataclass
class BallWorld:
    """The ball: on its pedestal, in the hand, or where it was let go (arm frame, m)."""

    position_m: F
    place_m: F
    capture_m: float = 0.06
    in_hand: bool = False
    placed: bool = False
    drops: list[F] = field(default_factory=list)

    def on_grasp(self, arm_m: F) -> bool:
        """The hand closed at ``arm_m``: the ball comes along if it is within reach."""
        if not self.in_hand and float(np.linalg.norm(arm_m - self.position_m)) <= self.capture_m:
            self.in_hand = True
        return self.in_hand

    def on_release(self, arm_m: F) -> None:
        """The hand opened at ``arm_m``: a held ball falls straight down and lies there."""
        if self.in_hand:
            self.in_hand = False
            self.position_m = np.array([arm_m[0], arm_m[1], self.place_m[2]])
            self.drops.append(self.position_m.copy())
            self.placed = float(np.linalg.norm(self.position_m[:2] - self.place_m[:2])) <= self.capture_m

    def follow(self, arm_m: F) -> None:
        if self.in_hand:
            self.position_m = np.asarray(arm_m, dtype=np.float64).copy()


class ClosedLoopSubject:
    """The seeded subject of training session ``session`` (same electrodes), in closed loop.

    Call :meth:`step` once per 10 ms with what the arm and hand did; it returns the EMG
    sample (9,) the electrodes give for that instant.

    :param to_human: arm-frame position -> the human wrist position that maps onto it.
    """

    def __init__(self, seed: int, subject: int, session: int, ball: BallWorld, to_human: Callable[[F], F],
                 feedback: FeedbackParams | None = None) -> None:
        self.params = SubjectParams.draw(seed, subject)
        self.mix = _mixing(self.params, np.random.default_rng([seed, subject, session, 77]))
        self.rng = np.random.default_rng([seed, subject, session, 6])
        self.fb = feedback or FeedbackParams()
        self.ball = ball
        self.to_human = to_human
        self.dt = 1.0 / EMG_RATE_HZ
        self.pose = np.concatenate([HOME_HUMAN_M, np.zeros(3)])
        self.vel = np.zeros(6)
        self.force = 0.0
        self.correction = np.zeros(3)
        self.phase = "above_ball"
        self.phase_t = 0.0
        self.settled_t = 0.0
        self.t = 0.0
        self.seen: deque[F] = deque()
        self.seen_hand: deque[bool] = deque()
        self.seen_avg: F | None = None  # what the subject makes of the jittering arm: a 0.5 s running average
        self.pick_m = ball.position_m.copy()
        self.future: deque[F] = deque([self.pose.copy()] * (_LEAD + 3))  # planned poses, 40 ms ahead and more
        self.noise = self.rng.normal(0.0, 1.0, 9)
        self.attempts = 0
        self.done_t: float | None = None
        self.log_pose: list[F] = []
        self.log_force: list[float] = []
        self.log_phase: list[str] = []
        self.transitions: list[tuple[float, str]] = []  # (s, the step it went on to)

    # -- what the subject wants -----------------------------------------------------------
    def _goal(self) -> tuple[F, F, float]:
        """(arm-frame goal, euler, squeeze force) of the current step."""
        up = np.array([0.0, 0.0, self.fb.hover_m])
        if not self.ball.in_hand and self.phase not in ("squeeze", "lift"):
            self.pick_m = self.ball.position_m.copy()  # where the ball lies (it moves with the hand once held)
        ball, place = self.pick_m, self.ball.place_m
        e_ball = GRASP_EULER + np.array([0.25, 0.0, -0.3])
        e_place = GRASP_EULER + np.array([-0.2, 0.0, 0.3])
        f = min(20.0, self.fb.grasp_force_n + 3.0 * max(0, self.attempts - 1))  # squeezes harder after a miss
        table = {"above_ball": (ball + up, e_ball, 0.0), "at_ball": (ball, e_ball, 0.0),
                 "squeeze": (ball, e_ball, f), "lift": (ball + up, e_ball, f),
                 "above_place": (place + up, e_place, f), "at_place": (place, e_place, f),
                 "let_go": (place, e_place, 0.0), "retreat": (place + up, e_place, 0.0),
                 "missed": (ball + up, e_ball, 0.0)}
        goal, euler, force = table[self.phase]
        return np.asarray(goal, dtype=np.float64), euler, force

    def _next(self, phase: str) -> None:
        self.phase, self.phase_t, self.settled_t = phase, 0.0, 0.0
        self.transitions.append((round(self.t, 2), phase))

    def _decide(self, seen_m: F, seen_speed: float, seen_closed: bool, goal: F) -> None:
        """Step transitions from what the subject saw ``delay_s`` ago."""
        fb = self.fb
        near = float(np.linalg.norm(seen_m - goal)) <= fb.tolerance_m
        self.settled_t = self.settled_t + self.dt if near else 0.0
        arrived = self.settled_t >= fb.settle_s or self.phase_t >= fb.give_up_s
        p = self.phase
        if p in ("above_ball", "missed") and arrived and not seen_closed:
            self._next("at_ball")
        elif p == "at_ball" and arrived:
            self.attempts += 1
            self._next("squeeze")
        elif p == "squeeze" and self.phase_t >= fb.squeeze_s:
            self._next("lift")
        elif p == "lift":
            if self.phase_t >= fb.delay_s + 0.3 and not self.ball.in_hand:
                self._next("missed")  # the hand closed on nothing (or never closed): let go, try again
            elif arrived:
                self._next("above_place")
        elif p in ("above_place", "at_place") and not self.ball.in_hand:
            self._next("missed")  # dropped on the way: it lies where it fell
        elif p == "above_place" and arrived:
            self._next("at_place")
        elif p == "at_place" and arrived:
            self._next("let_go")
        elif p == "let_go" and self.phase_t >= fb.delay_s + 0.5 and not seen_closed:
            self._next("retreat")
        elif p == "retreat" and arrived and self.done_t is None:
            self.done_t = self.t
        if p == "retreat" and not self.ball.placed and self.phase_t >= fb.delay_s + 0.3:
            self._next("above_ball")  # let go beside the spot: pick it up where it lies

    # -- one 10 ms sample ---------------------------------------------------------------
    def step(self, arm_m: F, hand_closed: bool) -> F:
        """Advance 10 ms having the arm at ``arm_m`` (now) and the hand ``hand_closed``; return EMG (9,), V."""
        fb = self.fb
        self.seen.append(np.asarray(arm_m, dtype=np.float64).copy())
        self.seen_hand.append(hand_closed)
        lag = int(round(fb.delay_s / self.dt))
        while len(self.seen) > lag + 11:
            self.seen.popleft()
            self.seen_hand.popleft()
        i = max(0, len(self.seen) - 1 - lag)
        seen_raw, seen_closed = self.seen[i], self.seen_hand[i]  # what reaches the eye now
        prev = self.seen_avg if self.seen_avg is not None else seen_raw
        a = self.dt / fb.average_s
        seen_m = (1.0 - a) * prev + a * seen_raw
        self.seen_avg = seen_m
        seen_speed = float(np.linalg.norm(seen_m - prev)) / self.dt
        goal, euler, force = self._goal()
        self._decide(seen_m, seen_speed, seen_closed, goal)
        goal, euler, force = self._goal()
        # correct the intention once the wrist has got there and the arm it sees is nearly still
        home_p = np.asarray(self.to_human(goal), dtype=np.float64)
        wrist_speed = float(np.linalg.norm(self.vel[:3]))
        arrived = float(np.linalg.norm(home_p + self.correction - self.future[-1][:3])) < 0.02
        if arrived and seen_speed < fb.still_m_s and wrist_speed < fb.still_m_s:
            self.correction += fb.gain_per_s * self.dt * (goal - seen_m)
            np.clip(self.correction, -fb.max_correction_m, fb.max_correction_m, out=self.correction)
        intent_p = home_p + self.correction
        if not _reachable(intent_p, self.params):
            r = float(np.linalg.norm(intent_p))
            hi = 0.95 * (self.params.l_upper_m + self.params.l_fore_m) - 1e-3
            intent_p = intent_p * (min(max(r, 0.181), hi) / r)
        intent = np.concatenate([intent_p, euler])
        # the body: critically damped toward the intention, speed-capped, planned 40 ms ahead
        plan = self.future[-1]
        w0 = 1.0 / 0.15
        acc = w0 * w0 * (intent - plan) - 2.0 * w0 * self.vel
        self.vel = self.vel + self.dt * acc
        sp = float(np.linalg.norm(self.vel[:3]))
        if sp > 0.3:
            self.vel[:3] *= 0.3 / sp
        rot = float(np.max(np.abs(self.vel[3:])))
        if rot > 1.2:
            self.vel[3:] *= 1.2 / rot
        self.future.append(plan + self.dt * self.vel)
        step_f = 30.0 * self.dt
        self.force = float(np.clip(force, self.force - step_f, self.force + step_f))
        self.future.popleft()
        self.pose = self.future[0]  # where the wrist is now; the muscles already act for 40 ms later
        window = np.array(list(self.future)[_LEAD - 2:_LEAD + 3])  # centred on the pose 40 ms ahead
        tw = np.arange(window.shape[0], dtype=np.float64) * self.dt
        held = np.full(window.shape[0], 1.0 if self.ball.in_hand else 0.0)
        act = _activations(window, np.full(window.shape[0], self.force), held, self.params, tw)[2]
        phi = np.exp(-1.0 / (EMG_RATE_HZ * 0.03))
        self.noise = phi * self.noise + self.rng.normal(0.0, np.sqrt(1 - phi**2), 9)
        clean = 2.0 * (self.mix @ act)
        emg = clean * (1.0 + self.params.cv * self.noise) + self.rng.normal(0.0, 0.02, 9)
        self.t += self.dt
        self.phase_t += self.dt
        self.log_pose.append(self.pose.copy())
        self.log_force.append(self.force)
        self.log_phase.append(self.phase)
        return np.asarray(np.maximum(emg, 0.0))
