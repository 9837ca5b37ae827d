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
4. :class:`Overlapped` (closed loop, issue 17): as 3, but every digit moves only the
   remaining distance plus a pad sized to the estimate's uncertainty (no 1.2x margin on
   end-stop moves), all digits start at once, and the one pair whose paths can cross (the
   thumb flexing while the rotator swings it across the palm) is timed so that the thumb's
   flexion never runs ahead of the rotator (:func:`thumb_lead`).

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

__all__ = ["TransitionStrategy", "OpenFirst", "Preprocessed", "ClosedLoop", "Overlapped", "STRATEGIES",
           "make_strategy", "targets_of", "thumb_lead"]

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


class Overlapped(ClosedLoop):
    """Strategy 4 (issue 17): closed loop with exact remaining distances and overlapped motions.

    Every digit with an estimate starts at once and moves ``target - estimate``; a move
    bound for an end stop gets ``pad`` closure of extra travel instead of
    :class:`ClosedLoop`'s ``extreme_margin`` x travel + ``end_stop_pad_s`` (over-travel into
    a stop is harmless, so the pad only has to cover the estimate's error, not a multiple of
    the whole path). Collision rule: the four fingers flex in parallel planes side by side
    and cannot touch one another; the only digit whose path crosses another's is the thumb,
    which the rotator swings across the palm towards the fingers. So when the rotator
    moves and the thumb *closes* in the same transition, the thumb's close is started late
    enough that it arrives no earlier than the rotator: at every instant the thumb's
    fraction of its flexion is at most the rotator's fraction of its swing
    (:func:`thumb_lead` <= 0). A thumb that opens starts at once (opening moves it away
    from the palm). Digits without an estimate fall back to the pre-processed plan.

    :param pad: extra travel on moves bound for an end stop, closure (0..1); the default
        0.05 is the correctness tolerance, a bound on the listener's estimate error
        measured on ``sim://robolimb`` (max 0.040 without objects).
    """

    name = "overlapped"
    #: run with ``GripExecutor(stop_at_stall=True)``: a digit that reached its stop is
    #: stopped when the hand reports the stall, so the pad costs no time once it is not needed
    stop_at_stall = True

    def __init__(self, travel: DigitTravel | None = None, *, pad: float = 0.05, deadband: float = 0.01,
                 **kwargs: float) -> None:
        super().__init__(travel, deadband=deadband, **kwargs)
        if not 0.0 <= pad <= 1.0:
            raise ConfigError(f"pad must be a closure in 0..1, got {pad}")
        self.pad = float(pad)

    def plan(self, grip: Grip, state: HandState) -> MotionPlan:
        cmds: dict[str, list[TimedCommand]] = {}
        for d, target in targets_of(grip, self.travel).items():
            if d not in state.digits:
                continue
            estimate = float(state.closure[state.digit(d)])
            if estimate != estimate:  # nan: no estimate for this digit, fall back to open loop
                cmds[d] = self._fallback.digit_plan(d, target)
                continue
            delta = target - estimate
            end_stop = target >= 1 - _EPS or target <= _EPS
            if end_stop and abs(delta) > _EPS:
                cmd = self._to(d, delta, 0.0)
                extra = self.pad * self.travel.full_s(d, cmd.motion, self.velocity)
                cmds[d] = [TimedCommand(d, cmd.motion, cmd.velocity, 0.0, cmd.duration_s + extra)]
            elif not end_stop and abs(delta) > self.deadband:
                cmds[d] = [self._to(d, delta, 0.0)]
        rot, thumb = cmds.get("rotator"), cmds.get("thumb")
        if rot and thumb and len(rot) == 1 and len(thumb) == 1 and thumb[0].motion == DigitMotion.CLOSE:
            # arrive with the rotator's command end: its pad only makes the real swing end
            # sooner, so the thumb's lag behind the real swing is larger still (conservative)
            t = thumb[0]
            delay = max(0.0, rot[0].end_s - t.duration_s)
            cmds["thumb"] = [TimedCommand(t.digit, t.motion, t.velocity, delay, t.duration_s)]
        return MotionPlan(tuple(c for d in DIGITS if d in cmds for c in cmds[d]))


def thumb_lead(plan: MotionPlan, *, samples: int = 200) -> float:
    """Largest amount by which the thumb's flexion progress leads the rotator's swing progress.

    Both progresses are fractions (0..1) of the plan's thumb *closing* and rotator command
    durations, sampled over the rotator's command (a rotator command bound for a stop ends
    with over-travel, so its real swing progress is at least the command's: conservative). A
    value <= 0 means the thumb never flexes ahead of the rotator (the collision rule of
    :class:`Overlapped`); 0 when the plan does not close the thumb while moving the rotator.
    """
    rot = [c for c in plan.commands if c.digit == "rotator" and c.motion != DigitMotion.STOP]
    thumb = [c for c in plan.commands if c.digit == "thumb" and c.motion == DigitMotion.CLOSE]
    if len(rot) != 1 or len(thumb) != 1:
        return 0.0
    r, f = rot[0], thumb[0]
    lead = -1.0
    for i in range(samples + 1):
        t = r.start_s + r.duration_s * i / samples
        p_rot = min(1.0, max(0.0, (t - r.start_s) / r.duration_s))
        p_thumb = min(1.0, max(0.0, (t - f.start_s) / f.duration_s)) if f.duration_s > 0 else 1.0
        lead = max(lead, p_thumb - p_rot)
    return lead


STRATEGIES: Mapping[str, type[_Base]] = {"open_first": OpenFirst, "preprocessed": Preprocessed, "closed_loop": ClosedLoop,
                                         "overlapped": Overlapped}


def make_strategy(name: str, travel: DigitTravel | None = None) -> TransitionStrategy:
    """A strategy by name (``open_first``, ``preprocessed``, ``closed_loop``, ``overlapped``).

    :raises ConfigError: naming the strategies.
    """
    try:
        return STRATEGIES[name](travel)
    except KeyError:
        raise ConfigError(f"unknown strategy {name!r}; expected one of {', '.join(STRATEGIES)}") from None
