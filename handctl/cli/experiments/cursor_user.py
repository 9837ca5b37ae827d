"""A seeded simulated user of the band-power cursor (for ``handctl cursor evaluate`` / demo).

The user sees the display as it is drawn, ``reaction_s`` late, and steers the subject's
muscle (``SimEMG.command_intent``) toward a goal point in cursor space: a feed-forward aim
(the calibrated mapping it has learnt) with a per-movement aim error, a slowly wandering
motor noise, and an integral correction of what it sees. Aim error and motor noise shrink
with practice (the selections made so far) and with ``skill``. A wrong selection is
noticed with probability ``notice_p``; a noticed one is cancelled the seed's way, by
staying out of the rest area until it times out.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...cursor.controller import DisplayFrame
from ...cursor.selectors import CONTINUOUS_INPUTS, FourTargetSelector, ScanningSelector, Selector

__all__ = ["UserSkill", "SimulatedUser"]


@dataclass(frozen=True)
class UserSkill:
    """Parameters of the simulated user (cursor units are calibrated Equation-1 units).

    :ivar skill: divides aim error and motor noise (1 = the default novice-to-moderate user).
    :ivar reaction_s: perception + motor delay, s.
    :ivar aim_sd: aim error per movement (sd, cursor units) before practice.
    :ivar motor_sd: motor noise (sd of a slow random walk per sqrt(s)).
    :ivar feedback_per_s: integral correction gain, 1/s.
    :ivar practice_tau: selections over which the extra novice error decays by e.
    :ivar novice_factor: extra error multiplier at zero practice (1 + novice_factor).
    :ivar notice_p: probability of noticing a wrong selection (and cancelling it).
    :ivar think_s: mean time to read the interface and decide, after each stage change, s.
    :ivar anticipation_s: how early a continuous input is released before the goal angle, s.
    """

    skill: float = 1.0
    reaction_s: float = 0.35
    aim_sd: float = 0.12
    motor_sd: float = 0.10
    feedback_per_s: float = 0.6
    practice_tau: float = 30.0
    novice_factor: float = 0.6
    notice_p: float = 0.85
    think_s: float = 2.0
    anticipation_s: float = 0.9


class SimulatedUser:
    """Drives one subject with one selector's display.

    :param emg: the ``sim://emg?mode=bandpower`` fake the user's muscle is.
    :param selector: the paradigm on screen. :param rng: the user's random stream.
    :param skill: parameters. :param practice: selections already made (carried between tasks).
    """

    #: the rest goal (the muscle relaxes)
    REST = (0.0, 0.0)

    def __init__(self, emg: Any, selector: Selector, rng: np.random.Generator, skill: UserSkill | None = None,
                 practice: int = 0) -> None:
        self.emg = emg
        self.selector = selector
        self.rng = rng
        self.p = skill or UserSkill()
        self.practice = practice
        self.want: int | None = None  # the input the user is trying to send
        self.hold_continuous = False  # keep a continuous input going
        self._seen: deque[tuple[float, float, float, int | None]] = deque()
        self._goal_key: Any = None
        self._bias = np.zeros(2)
        self._walk = np.zeros(2)
        self._integral = np.zeros(2)
        self._cancelling = False
        self._last_t: float | None = None
        self.ready_at_s = 0.0
        #: where the relaxed cursor sits (aims are made relative to it)
        self.rest_xy = (0.0, 0.0)

    # -- perception ----------------------------------------------------------------------------
    def observe(self, frame: DisplayFrame) -> None:
        """A frame was drawn; the user will see it ``reaction_s`` later."""
        sel = self.selector
        shown = sel.selected if isinstance(sel, FourTargetSelector) else None
        self._seen.append((frame.t_s, frame.x, frame.y, shown))

    def _perceived(self, now: float) -> tuple[float, float, int | None] | None:
        seen = None
        while self._seen and self._seen[0][0] <= now - self.p.reaction_s:
            seen = self._seen.popleft()
        if seen is not None:
            self._last_seen = seen
        last = getattr(self, "_last_seen", None)
        return None if last is None else (last[1], last[2], last[3])

    def _noise_scale(self) -> float:
        return (1.0 + self.p.novice_factor * math.exp(-self.practice / self.p.practice_tau)) / self.p.skill

    # -- acting -------------------------------------------------------------------------------------
    def act(self, now: float) -> None:
        """Set the muscle's intent for the coming frame."""
        dt = 0.0 if self._last_t is None else now - self._last_t
        self._last_t = now
        seen = self._perceived(now)
        goal = self._goal(seen, now)
        if goal is None:
            return
        if goal == self.REST:
            # relaxing is not an aiming task: the muscle simply lets go
            self._goal_key, self._integral = None, np.zeros(2)
            self.emg.command_intent(0.0, 0.0)
            return
        key = (round(goal[0], 6), round(goal[1], 6))
        if key != self._goal_key:
            self._goal_key = key
            self._bias = self.rng.normal(0.0, self.p.aim_sd * self._noise_scale(), 2)
            self._integral *= 0.5
        s = self._noise_scale()
        self._walk += self.rng.normal(0.0, self.p.motor_sd * s * math.sqrt(max(dt, 1e-6)), 2) - 2.0 * self._walk * dt
        if seen is not None and dt > 0:
            err = np.array(goal) - np.array(seen[:2])
            self._integral = np.clip(self._integral + self.p.feedback_per_s * err * dt, -0.4, 0.4)
        u = np.array(goal) - np.array(self.rest_xy) + self._bias + self._walk + self._integral
        self.emg.command_intent(float(u[0]), float(u[1]))

    def _goal(self, seen: tuple[float, float, int | None] | None, now: float) -> tuple[float, float] | None:
        sel = self.selector
        if isinstance(sel, ScanningSelector):
            return self._scan_goal(sel, now)
        assert isinstance(sel, FourTargetSelector)
        lay = sel.layout
        rest = self.REST
        shown = seen[2] if seen is not None else None
        if sel.phase.value == "continuous":
            if self.hold_continuous:
                return rest
            return self._exit_point(sel)
        if self.want is None or now < self.ready_at_s:
            return rest if not self._cancelling else None
        if shown is not None and shown != self.want:
            if self._cancelling or self.rng.random() < self.p.notice_p:
                self._cancelling = True
                return None  # hold where it is, out of rest, until the selection times out
            return rest  # not noticed: goes back to rest and activates the wrong input
        self._cancelling = False
        if shown == self.want:
            return rest
        t = lay.target(self.want)
        return (t.x, t.y)


    @staticmethod
    def _exit_point(sel: FourTargetSelector) -> tuple[float, float]:
        """Out of the rest area between targets 3 and 4 (no target on the way)."""
        lay = sel.layout
        a = math.radians(45.0)
        r = lay.rest_radius + 0.5 * (min(math.hypot(t.x, t.y) - t.radius for t in lay.targets) - lay.rest_radius) + 0.05
        return (lay.rest_x + r * math.cos(a), lay.rest_y + r * math.sin(a))

    def _scan_goal(self, sel: ScanningSelector, now: float) -> tuple[float, float]:
        rest = self.REST
        hold = (0.55, 0.55)  # x + y = 1.1: well above the contraction threshold
        phase = sel.phase.value
        if phase == "continuous":
            return rest if self.hold_continuous else hold
        if self.want is None or now < self.ready_at_s:
            return rest
        if phase == "selected":
            # release once the wanted option is seen highlighted (reaction_s late)
            seen_t = now - self.p.reaction_s
            if seen_t >= sel.onset_s and sel.highlighted(seen_t) == self.want:
                return rest
            return hold
        return hold if phase == "idle" else rest

    # -- bookkeeping ----------------------------------------------------------------------------
    def aim(self, inp: int | None, now: float, *, think: bool = True) -> None:
        """From now the user tries to send ``inp`` (``None``: stay at rest)."""
        if inp != self.want:
            self.want = inp
            self._cancelling = False
            if think:
                self.ready_at_s = now + self.rng.gamma(4.0, self.p.think_s / 4.0)

    def made_selection(self) -> None:
        self.practice += 1

    @staticmethod
    def continuous(inp: int) -> bool:
        return inp in CONTINUOUS_INPUTS
