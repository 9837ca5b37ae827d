"""Moving a hand from whatever shape it is in to a grip's pre-shape: the thesis's three
strategies (section 3.4.1 and Experiment III).

The Robo-Limb has no position sensing, so a pre-shape file describes motion *times from a
fully open hand*. The strategies differ in what they assume about the starting shape:

1. :class:`OpenFirst` (open loop, what the manufacturer does): open every digit fully, then
   run the closing commands of the pre-shape file.
2. :class:`Preprocessed` (open loop): digits bound for fully open or fully closed get one
   overly long extreme command (they stall at the stop); only digits bound for an
   intermediate closure are opened fully first and then closed for their time.
3. :class:`ClosedLoop`: move each digit by the difference between its target and the
   current closure estimate, ``HandState.closure`` (on the Robo-Limb the current listener
   fills it from the motor-current feedback; the fakes report their exact closure).

Each strategy turns ``(grip, hand state)`` into a :class:`~handctl.grips.executor.MotionPlan`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

from ..errors import ConfigError
from ..types import DigitMotion, HandState
from .derivation import EXTREME_MARGIN, GAP_MS
from .executor import MotionPlan, TimedCommand
from .model import Grip
from .timing import DIGITS, V_MAX, DigitTravel

__all__ = ["TransitionStrategy", "OpenFirst", "Preprocessed", "ClosedLoop", "STRATEGIES", "make_strategy",
           "targets_of"]

_EPS = 1e-6


def targets_of(grip: Grip, travel: DigitTravel | None = None) -> dict[str, float]:
    """Closure every digit must reach for ``grip``'s pre-shape (digit -> 0..1)."""
    return grip.preshape_closures(travel)


class TransitionStrategy(Protocol):
    """Plans the motion from the current state to a grip's pre-shape."""

    name: str

    def plan(self, grip: Grip, state: HandState) -> MotionPlan: ...


class _Base:
    name = "base"

    def __init__(self, travel: DigitTravel | None = None, *, velocity: float = V_MAX,
                 extreme_margin: float = EXTREME_MARGIN, gap_s: float = GAP_MS / 1000.0) -> None:
        if extreme_margin < 1.0:
            raise ConfigError(f"extreme_margin must be >= 1 (a shorter command may not reach the stop), got {extreme_margin}")
        self.travel = travel or DigitTravel()
        self.velocity, self.extreme_margin, self.gap_s = float(velocity), float(extreme_margin), float(gap_s)

    def plan(self, grip: Grip, state: HandState) -> MotionPlan:
        raise NotImplementedError

    def _extreme(self, digit: str, motion: DigitMotion, start_s: float = 0.0, fraction: float = 1.0) -> TimedCommand:
        seconds = self.extreme_margin * fraction * self.travel.full_s(digit, motion, self.velocity)
        return TimedCommand(digit, motion, self.velocity, start_s, seconds)

    def _to(self, digit: str, delta: float, start_s: float) -> TimedCommand:
        motion = DigitMotion.CLOSE if delta > 0 else DigitMotion.OPEN
        return TimedCommand(digit, motion, self.velocity, start_s, self.travel.seconds_for(digit, delta, self.velocity))

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class OpenFirst(_Base):
    """Strategy 1: open every digit fully, wait ``gap_s``, then run the pre-shape file's
    closing commands."""

    name = "open_first"

    def plan(self, grip: Grip, state: HandState) -> MotionPlan:
        opening = [self._extreme(d, DigitMotion.OPEN) for d in DIGITS if d in state.digits]
        offset = max(c.end_s for c in opening) + self.gap_s
        # From a fully open hand only the closing commands of the file matter (thesis
        # 3.4.1); its opening commands would drive digits into the stop they rest on.
        shape = MotionPlan.from_step(grip.preshape, offset)
        return MotionPlan(tuple(opening) + tuple(c for c in shape.commands if c.motion == DigitMotion.CLOSE))


class Preprocessed(_Base):
    """Strategy 2: extreme commands for digits bound for an end stop; open-then-close only
    for digits bound for an intermediate closure."""

    name = "preprocessed"

    def plan(self, grip: Grip, state: HandState) -> MotionPlan:
        cmds: list[TimedCommand] = []
        for d, target in targets_of(grip, self.travel).items():
            if d in state.digits:
                cmds += self.digit_plan(d, target)
        return MotionPlan(tuple(cmds))

    def digit_plan(self, digit: str, target: float) -> list[TimedCommand]:
        """Commands taking ``digit`` from an unknown closure to ``target``."""
        if target >= 1 - _EPS:
            return [self._extreme(digit, DigitMotion.CLOSE)]
        if target <= _EPS:
            return [self._extreme(digit, DigitMotion.OPEN)]
        first = self._extreme(digit, DigitMotion.OPEN)
        return [first, self._to(digit, target, first.end_s + self.gap_s)]


class ClosedLoop(_Base):
    """Strategy 3: move each digit by ``target - estimate``.

    Digits bound for an end stop get ``extreme_margin`` times the estimated travel (plus
    ``end_stop_pad_s``) since over-travel into a stop is harmless and absorbs estimate
    error; digits within ``deadband`` of their target are left alone.

    :param deadband: closure difference below which a digit is not moved.
    :param end_stop_pad_s: extra time on commands bound for an end stop, s.
    """

    name = "closed_loop"

    def __init__(self, travel: DigitTravel | None = None, *, deadband: float = 0.01, end_stop_pad_s: float = 0.05,
                 **kwargs: float) -> None:
        super().__init__(travel, **kwargs)
        self.deadband, self.end_stop_pad_s = float(deadband), float(end_stop_pad_s)
        self._fallback = Preprocessed(self.travel, velocity=self.velocity, extreme_margin=self.extreme_margin,
                                      gap_s=self.gap_s)

    def plan(self, grip: Grip, state: HandState) -> MotionPlan:
        cmds: list[TimedCommand] = []
        for d, target in targets_of(grip, self.travel).items():
            if d not in state.digits:
                continue
            estimate = float(state.closure[state.digit(d)])
            if estimate != estimate:  # nan: no estimate for this digit, fall back to open loop
                cmds += self._fallback.digit_plan(d, target)
                continue
            delta = target - estimate
            if target >= 1 - _EPS or target <= _EPS:
                if abs(delta) > _EPS:
                    cmd = self._to(d, delta, 0.0)
                    cmds.append(TimedCommand(d, cmd.motion, cmd.velocity, 0.0,
                                             cmd.duration_s * self.extreme_margin + self.end_stop_pad_s))
            elif abs(delta) > self.deadband:
                cmds.append(self._to(d, delta, 0.0))
        return MotionPlan(tuple(cmds))


STRATEGIES: Mapping[str, type[_Base]] = {"open_first": OpenFirst, "preprocessed": Preprocessed, "closed_loop": ClosedLoop}


def make_strategy(name: str, travel: DigitTravel | None = None) -> TransitionStrategy:
    """A strategy by name (``open_first``, ``preprocessed``, ``closed_loop``).

    :raises ConfigError: naming the strategies.
    """
    try:
        return STRATEGIES[name](travel)
    except KeyError:
        raise ConfigError(f"unknown strategy {name!r}; expected one of {', '.join(STRATEGIES)}") from None
