"""Grip data: timed digit commands, the steps of a grip and the grip itself.

A Robo-Limb pre-grasp file holds timed commands, one XML element per command::

    <Digit1 iState="1" iVelocity="250" iStartTime="0" iSendTime="100"/>

``DigitN`` is the digit (1 thumb .. 6 thumb rotator), ``iState`` 0 stop / 1 close / 2 open
(the CAN ``state`` byte), ``iVelocity`` 10..297, ``iStartTime`` when the motion starts and
``iSendTime`` how long it lasts before the digit is stopped, both in milliseconds from the
start of the step. A grip is three such steps (pre-shape, close, open) plus its category
(thesis section 3.2.3); a triple-step grip has a fourth, the later close of a subset of
its digits (the mouse "click").
"""

from __future__ import annotations

import enum
import re
from collections.abc import Mapping

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ..types import DigitMotion
from .timing import DIGITS, V_MAX, V_MIN, DigitTravel

__all__ = ["DigitCommand", "GripStep", "Grip", "GripCategory", "STEP_NAMES", "MAX_TIME_MS", "MAX_COMMANDS"]

#: longest start or send time accepted, ms (a full travel is about 1 s at full speed)
MAX_TIME_MS = 60_000
#: most commands in one step file
MAX_COMMANDS = 64
#: step names, in execution order, as used for file names and XML
STEP_NAMES = ("preshape", "close", "open", "click")
_NAME_RE = re.compile(r"^[a-z][a-z0-9_]{0,39}$")


class GripCategory(str, enum.Enum):
    """Execution steps of a grip (thesis section 3.2.3)."""

    #: one step: the pre-shape itself; no digit moves afterwards
    PASSIVE = "passive"
    #: pre-shape, then close / open on command
    TWO_STEP = "two-step"
    #: pre-shape, close, then every later close moves only a subset (the "click")
    TRIPLE_STEP = "triple-step"


class DigitCommand(BaseModel):
    """One timed command of one digit.

    :ivar digit: 1..6 (``Digit1`` thumb .. ``Digit6`` rotator).
    :ivar state: 0 stop, 1 close, 2 open.
    :ivar velocity: 10..297 for a motion; a stop may carry 0 (the hand ignores it).
    :ivar start_ms: start of the motion, ms from the start of the step.
    :ivar send_ms: how long the motion lasts before the digit is stopped, ms (> 0 for a motion).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    digit: int = Field(ge=1, le=len(DIGITS))
    state: DigitMotion
    velocity: int = Field(ge=0, le=V_MAX)
    start_ms: int = Field(ge=0, le=MAX_TIME_MS)
    send_ms: int = Field(ge=0, le=MAX_TIME_MS)

    @model_validator(mode="after")
    def _motion_needs_speed_and_time(self) -> DigitCommand:
        if self.state != DigitMotion.STOP:
            if self.velocity < V_MIN:
                raise ValueError(f"velocity must be {V_MIN}..{V_MAX} for a motion, got {self.velocity}")
            if self.send_ms <= 0:
                raise ValueError("send_ms must be > 0 for a motion")
        return self

    @property
    def digit_name(self) -> str:
        return DIGITS[self.digit - 1]

    @property
    def end_ms(self) -> int:
        return self.start_ms + (self.send_ms if self.state != DigitMotion.STOP else 0)


class GripStep(BaseModel):
    """The timed commands of one step file, in file order.

    Commands of one digit must not overlap in time: the digit would receive a new motion
    before the previous one was stopped, and the file's timing would no longer say where
    the digit ends up.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    commands: tuple[DigitCommand, ...] = Field(default=(), max_length=MAX_COMMANDS)

    @field_validator("commands")
    @classmethod
    def _no_overlap(cls, commands: tuple[DigitCommand, ...]) -> tuple[DigitCommand, ...]:
        by_digit: dict[int, list[DigitCommand]] = {}
        for c in commands:
            by_digit.setdefault(c.digit, []).append(c)
        for digit, cmds in by_digit.items():
            cmds = sorted(cmds, key=lambda c: c.start_ms)
            for a, b in zip(cmds, cmds[1:], strict=False):
                if b.start_ms < a.end_ms:
                    raise ValueError(f"Digit{digit} commands overlap: one starts at {b.start_ms} ms "
                                     f"before the previous ends at {a.end_ms} ms")
        return commands

    def ordered(self) -> list[DigitCommand]:
        """Commands in execution order: by ``start_ms``, file order breaking ties."""
        return sorted(self.commands, key=lambda c: c.start_ms)

    @property
    def duration_ms(self) -> int:
        """End of the last motion, ms (0 for an empty step)."""
        return max((c.end_ms for c in self.commands), default=0)

    def digits(self) -> tuple[str, ...]:
        """Names of the digits this step moves, in digit order."""
        moved = {c.digit for c in self.commands if c.state != DigitMotion.STOP}
        return tuple(DIGITS[i - 1] for i in sorted(moved))

    def final_closures(self, start: Mapping[str, float], travel: DigitTravel | None = None) -> dict[str, float]:
        """Closures of a free hand after this step, starting from ``start`` (digit -> 0..1)."""
        tr = travel or DigitTravel()
        out = {d: float(start.get(d, 0.0)) for d in DIGITS}
        for c in self.ordered():
            name = c.digit_name
            change = tr.closure_change(name, c.state, c.velocity, c.send_ms / 1000.0)
            out[name] = min(1.0, max(0.0, out[name] + change))
        return out


class Grip(BaseModel):
    """A pre-grasp: its steps, category and the object it is for.

    :ivar name: identifier, ``[a-z][a-z0-9_]*`` (also the library directory name).
    :ivar title: human name, e.g. ``"standard precision pinch opened"``.
    :ivar category: passive, two-step or triple-step.
    :ivar taxonomy: grasp class (cylindrical, lateral, tripod, pinch...) or ``""``.
    :ivar object: the object it is meant for (thesis Table 3.1), or ``""``.
    :ivar qr_payload: the QR payload that selects it by default, or ``""``.
    :ivar preshape: commands from a fully open hand to the pre-shape.
    :ivar close: commands closing the grip's digits (empty for a passive grip).
    :ivar open: commands back to the release pose (empty for a passive grip).
    :ivar click: triple-step only: the later close of a subset of the active digits.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    title: str = Field(min_length=1, max_length=80)
    category: GripCategory
    taxonomy: str = Field(default="", max_length=40)
    object: str = Field(default="", max_length=40)
    qr_payload: str = Field(default="", max_length=64)
    preshape: GripStep
    close: GripStep = GripStep()
    open: GripStep = GripStep()
    click: GripStep | None = None

    @field_validator("name")
    @classmethod
    def _slug(cls, value: str) -> str:
        if not _NAME_RE.fullmatch(value):
            raise ValueError(f"grip name must match {_NAME_RE.pattern}, got {value!r}")
        return value

    @model_validator(mode="after")
    def _steps_fit_category(self) -> Grip:
        cat = self.category
        if cat == GripCategory.PASSIVE:
            if self.close.commands or self.open.commands or self.click is not None:
                raise ValueError("a passive grip has only its pre-shape: close and open must be empty, no click")
        else:
            if not self.close.digits() or not self.open.digits():
                raise ValueError(f"a {cat.value} grip needs close and open steps that move digits")
        if cat == GripCategory.TWO_STEP and self.click is not None:
            raise ValueError("only a triple-step grip has a click step")
        if cat == GripCategory.TRIPLE_STEP:
            if self.click is None or not self.click.digits():
                raise ValueError("a triple-step grip needs a click step that moves digits")
            active, sub = set(self.active_digits()), set(self.click.digits())
            if not sub < active:
                raise ValueError(f"the click must move a proper subset of the active digits {sorted(active)}, "
                                 f"got {sorted(sub)}")
        return self

    def active_digits(self) -> tuple[str, ...]:
        """Digits the grip moves after its pre-shape (close, open and click steps)."""
        moved = set(self.close.digits()) | set(self.open.digits())
        if self.click is not None:
            moved |= set(self.click.digits())
        return tuple(d for d in DIGITS if d in moved)

    def steps(self) -> dict[str, GripStep]:
        """The steps present, by name, in :data:`STEP_NAMES` order."""
        out = {"preshape": self.preshape, "close": self.close, "open": self.open}
        if self.click is not None:
            out["click"] = self.click
        return out

    def preshape_closures(self, travel: DigitTravel | None = None) -> dict[str, float]:
        """Closure of every digit once pre-shaped (the pre-shape runs from fully open)."""
        return self.preshape.final_closures(dict.fromkeys(DIGITS, 0.0), travel)

    def described_closures(self, travel: DigitTravel | None = None) -> dict[str, dict[str, float]]:
        """What the files describe on a free hand: closures after each step in turn
        (pre-shape from open, close, click, open), by step name."""
        shape = self.preshape_closures(travel)
        out = {"preshape": shape}
        if self.category != GripCategory.PASSIVE:
            closed = self.close.final_closures(shape, travel)
            out["close"] = closed
            if self.click is not None:
                out["click"] = self.click.final_closures(closed, travel)
            out["open"] = self.open.final_closures(out.get("click", closed), travel)
        return out
