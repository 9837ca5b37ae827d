"""``sim://hand``: a fake velocity-mode hand with the Robo-Limb's six digits.

Closure is integrated exactly (:mod:`handctl.sim.digits`) with the full-travel times of
the thesis's Table 3.2 at maximum velocity, speed proportional to the velocity command.
It stalls on ``world.obstacles`` and at its end stops (the digit is stopped and the
stall latched, as the Robo-Limb driver does: see ``Hand.clear_faults``), stops every digit
and disables itself when the watchdog expires, honours timed motions and reports a simple current signature (zero at rest, an inrush then a low
running current, a high current while stalled) with seeded noise, sampled on a 20 ms
feedback grid. The wire-level Robo-Limb firmware emulator is a separate, fuller model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from ...clock import Clock
from ...errors import ConfigError
from ...lifecycle import HandBase
from ...registry import url_form_of
from ...robolimb_table import DIGITS, RANGE_DEG, TRAVEL_S, VELOCITY_MAX, VELOCITY_MIN
from ...types import CommandMode, DeviceInfo, DigitMotion, DigitStatus, DigitTravel, FaultKind, HandState
from ..digits import DigitKinematics
from ..world import SimWorld
from .base import CounterStreams, SimBackend, SimConfig

__all__ = ["SimHand", "SimHandConfig", "ROBOLIMB_DIGITS", "ROBOLIMB_TRAVEL_S", "ROBOLIMB_RANGE_DEG"]

ROBOLIMB_DIGITS = DIGITS
#: (open_s, close_s) full travel at velocity 297 and range of motion, thesis Table 3.2
ROBOLIMB_TRAVEL_S, ROBOLIMB_RANGE_DEG = TRAVEL_S, RANGE_DEG
V_MIN, V_MAX = float(VELOCITY_MIN), float(VELOCITY_MAX)
FEEDBACK_PERIOD_S = 0.02


class SimHandConfig(SimConfig):
    watchdog_s: float = Field(0.5, gt=0, le=10, description="stop everything after this long without a command, s")
    name: str = Field("hand", min_length=1, description="key of this hand in world.hands")


class SimHand(SimBackend, HandBase):
    """Fake six-digit hand; see the module docstring. Construct with ``world=`` to share a world."""

    interface: ClassVar[str] = "Hand"
    url_form: ClassVar[str] = url_form_of("sim://hand")
    description: ClassVar[str] = "fake 6-digit velocity-mode hand"
    Config = SimHandConfig

    def __init__(self, config: SimHandConfig | None = None, *, world: SimWorld | None = None,
                 clock: Clock | None = None, **options: Any) -> None:
        self.config = config if config is not None else SimHandConfig(**options)
        self.world = self._world(self.config, world, clock)
        super().__init__(clock=self.world.clock)
        self._info = DeviceInfo(
            interface="Hand", backend="sim://hand", model="simulated Robo-Limb-like hand",
            channels=ROBOLIMB_DIGITS, units="closure", sample_rate_hz=1 / FEEDBACK_PERIOD_S,
            digits=ROBOLIMB_DIGITS, command_modes=frozenset({CommandMode.DIGIT_VELOCITY}),
            limits={"velocity": (V_MIN, V_MAX), "closure": (0.0, 1.0)},
            extra={"watchdog_s": self.config.watchdog_s, "feedback_period_s": FEEDBACK_PERIOD_S},
            travel=DigitTravel(),  # the dynamics below integrate exactly these times
        )
        self._noise_key = int(self.world.rng(f"sim://hand/{self.config.name}/{self.config.seed}").integers(2**63))
        self._noise = CounterStreams(self._noise_key)  # tick k's current noise: counter_rng(key, k)
        self._digits = {d: DigitKinematics(close_s=c, open_s=o, v_max=V_MAX) for d, (o, c) in ROBOLIMB_TRAVEL_S.items()}
        self._stop_at: dict[str, float] = {}
        self._synced_s = 0.0

    # -- lifecycle -----------------------------------------------------------------------
    def _open(self) -> None:
        if self.config.name in self.world.hands:
            raise ConfigError(f"the world already has a hand named {self.config.name!r}; pass name=...")
        self._synced_s = self.clock.now()
        self.world.hands[self.config.name] = self

    def _close(self) -> None:
        self._sync()
        self.world.hands.pop(self.config.name, None)

    # -- truth, for other fakes and tests -----------------------------------------------
    def closure(self) -> dict[str, float]:
        """True closure per digit now (the fakes' ground truth)."""
        self._sync()
        return {d: k.closure for d, k in self._digits.items()}

    # -- hooks -----------------------------------------------------------------------------
    def _catch_up(self) -> None:
        # The dynamics run lazily (on read and command): integrate up to now before a
        # heartbeat or command moves the watchdog deadline, or a hang followed by a late
        # call would erase the lapse and the digits would have run through it.
        self._sync()

    def _move_digit(self, digit: str, motion: DigitMotion, velocity: float, duration_s: float | None) -> None:
        self._sync()
        now = self.clock.now()
        kin = self._digits[digit]
        kin.obstacle = self.world.obstacles.get(digit)
        kin.command(motion, velocity, now)
        if self._stalled(digit, now):  # commanded into the stop it already rests against
            return
        if duration_s is not None and motion != DigitMotion.STOP:
            self._stop_at[digit] = now + duration_s
        else:
            self._stop_at.pop(digit, None)

    def _stop(self, digits: Sequence[str]) -> None:
        self._sync()
        now = self.clock.now()
        for d in digits:
            self._digits[d].command(DigitMotion.STOP, 0.0, now)
            self._stop_at.pop(d, None)

    def _read(self, timeout: float | None) -> HandState:
        self._sync()
        now = self.clock.now()
        k = int(math.floor(now / FEEDBACK_PERIOD_S + 1e-9))
        tick = k * FEEDBACK_PERIOD_S
        noise = self._noise.at(k).normal(0.0, 0.002, len(ROBOLIMB_DIGITS))
        current = np.array([self._current(self._digits[d], tick) for d in ROBOLIMB_DIGITS])
        current = np.where(current > 0, np.maximum(current + noise, 0.0), 0.0)
        faults, latched = self._take_faults()
        return HandState(
            timestamp=now,
            digits=ROBOLIMB_DIGITS,
            status=np.array([int(self._digits[d].status) for d in ROBOLIMB_DIGITS], dtype=np.uint8),
            current_a=current,
            closure=np.array([self._digits[d].closure for d in ROBOLIMB_DIGITS]),
            feedback_age_s=np.full(len(ROBOLIMB_DIGITS), now - tick),
            enabled=self.is_enabled,
            faults=faults,
            latched=latched,
        )

    # -- simulation --------------------------------------------------------------------------
    @staticmethod
    def _current(kin: DigitKinematics, t: float) -> float:
        if kin.status in (DigitStatus.STALLED_CLOSED, DigitStatus.STALLED_OPEN):
            return 0.20 if kin.motion != DigitMotion.STOP else 0.0
        if kin.status in (DigitStatus.CLOSING, DigitStatus.OPENING):
            since = max(0.0, t - kin.motion_start_s)
            return 0.025 + 0.12 * math.exp(-since / 0.03)
        return 0.0

    def _moving(self) -> bool:
        return any(k.status in (DigitStatus.CLOSING, DigitStatus.OPENING) for k in self._digits.values())

    def _sync(self) -> None:
        """Integrate every digit up to now, applying timed stops and the watchdog in order."""
        now = self.clock.now()
        while True:
            events: list[tuple[float, str | None]] = [(t, d) for d, t in self._stop_at.items()]
            if self.is_enabled and self._moving():
                events.append((self._last_command_s + self.config.watchdog_s, None))
            due = [e for e in events if e[0] <= now]
            if not due:
                break
            t_evt, digit = min(due, key=lambda e: (e[0], e[1] or ""))
            self._advance(t_evt)
            if digit is None:
                for kin in self._digits.values():
                    kin.command(DigitMotion.STOP, 0.0, t_evt)
                self._stop_at.clear()
                self._report(FaultKind.WATCHDOG, None, f"no command for {self.config.watchdog_s:g} s: stopped every"
                             " digit and disabled the hand; enable() to resume", t_evt)
            else:
                self._digits[digit].command(DigitMotion.STOP, 0.0, t_evt)
                self._stop_at.pop(digit, None)  # (a stall on the way may have ended it already)
        self._advance(now)

    def _advance(self, t: float) -> None:
        if t <= self._synced_s:
            return
        if all(kin.status is DigitStatus.STOPPED for kin in self._digits.values()):
            self._synced_s = t  # nothing moves and nothing can stall: the loop below is a no-op
            return
        for d, kin in self._digits.items():
            kin.advance(self._synced_s, t)
            self._stalled(d, t)
        self._synced_s = t

    def _stalled(self, digit: str, t: float) -> bool:
        """If ``digit`` has just stalled, stop it there and latch the stall (as the Robo-Limb
        driver does on its firmware's stall status); True if it had."""
        kin = self._digits[digit]
        if kin.status not in (DigitStatus.STALLED_CLOSED, DigitStatus.STALLED_OPEN):
            return False
        direction = kin.motion
        when = kin.stalled_since_s if kin.stalled_since_s is not None else t
        where = "its end stop" if kin.closure in (0.0, 1.0) else f"an obstacle at closure {kin.closure:.3f}"
        kin.command(DigitMotion.STOP, 0.0, when)
        self._stop_at.pop(digit, None)
        self._report(FaultKind.STALL, digit, f"{digit} stalled {'closing' if direction == DigitMotion.CLOSE else 'opening'}"
                     f" against {where}: stopped", when, direction=direction)
        return True
