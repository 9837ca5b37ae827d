"""Selection paradigms turning a cursor into the four inputs of the grasp pipeline.

:class:`FourTargetSelector` is the 2-D paradigm of seed 002 (Sec. IV, Fig. 3):

- the cursor starts in the rest area; nothing counts until it has been seen there;
- hitting (entering) a target selects it (the cursor takes the target's colour);
- the other targets are locked for ``lockout_s`` (4 s) after a selection;
- returning to rest activates the selected input;
- not returning to rest within ``timeout_s`` cancels the selection (a time-out), which is
  how a subject undoes a target hit by mistake;
- inputs 1 and 2 activate once on the return; inputs 3 and 4 act continuously from the
  return until the cursor leaves the rest area again.

:class:`ScanningSelector` is the 1-D alternative the seed compares against (its ref. [2]):
the subject holds a contraction while the options are highlighted in turn, and releasing
it activates the highlighted option.

Both take display points one by one (``update(t_s, xy)``) and return the activations
they produce; both can be suspended (electrode off), which cancels any selection and
stops a continuous input at once.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, replace
from typing import Protocol, runtime_checkable

from ..errors import ConfigError

__all__ = ["Activation", "SelectorEvent", "Selector", "Target", "TargetLayout", "FourTargetSelector",
           "ScanningSelector", "CONTINUOUS_INPUTS"]

#: inputs that act for as long as they are held (the demonstration hand's rotations)
CONTINUOUS_INPUTS = frozenset({3, 4})


@dataclass(frozen=True)
class Activation:
    """An input sent to the pipeline.

    :ivar input: 1..4. :ivar t_s: when, s.
    :ivar dt_s: for a continuous input, how long this activation covers (s; it is sent
        once per display frame while held); 0 for a one-shot input.
    :ivar first: the first activation of a continuous hold (always True for one-shots).
    """

    input: int
    t_s: float
    dt_s: float = 0.0
    first: bool = True


@dataclass(frozen=True)
class SelectorEvent:
    """For logs and the evaluation's counts: ``kind`` is ``"selected"``, ``"activated"``,
    ``"timeout"``, ``"released"`` (a continuous input ended) or ``"suspended"``."""

    kind: str
    input: int
    t_s: float


@runtime_checkable
class Selector(Protocol):
    """What the pipeline controller needs from a selection paradigm."""

    events: list[SelectorEvent]
    #: the input selected or being held (``None`` when idle)
    selected: int | None

    @property
    def state(self) -> str:
        """``"wait_rest"``, ``"idle"``, ``"selected"`` or ``"continuous"``."""
        ...

    def update(self, t_s: float, xy: tuple[float, float]) -> list[Activation]:
        """Feed one display point (time s, cursor position); return activations."""
        ...

    def suspend(self, t_s: float) -> None:
        """Stop at once (electrode off): cancel any selection, end a continuous input, and
        wait for the cursor to be seen at rest before accepting anything again."""
        ...

    def reset(self) -> None: ...


@dataclass(frozen=True)
class Target:
    """A circular target: :ivar input: 1..4. :ivar x, y: centre. :ivar radius: radius
    (cursor units: calibrated Equation-1 units)."""

    input: int
    x: float
    y: float
    radius: float

    def contains(self, xy: tuple[float, float]) -> bool:
        return math.hypot(xy[0] - self.x, xy[1] - self.y) <= self.radius


def _polar_target(inp: int, angle_deg: float, distance: float, radius: float) -> Target:
    a = math.radians(angle_deg)
    return Target(inp, distance * math.cos(a), distance * math.sin(a), radius)


@dataclass(frozen=True)
class TargetLayout:
    """Where the rest area and the targets are, and the paradigm's times.

    The default layout fans the four targets out over the region Equation 1 can reach
    (from -23 deg, band 1 alone, to 113 deg, band 2 alone): input 1 near the band-1 axis,
    input 2 near the band-2 axis, inputs 3 and 4 between them, 0.85 from the rest area.

    :ivar rest_x, rest_y, rest_radius: the rest area (cursor units).
    :ivar targets: the four targets. :ivar lockout_s: other targets locked after a
        selection, s (4 s in the seed). :ivar timeout_s: a selection not activated within
        this is cancelled, s.
    """

    rest_x: float = 0.0
    rest_y: float = 0.0
    rest_radius: float = 0.3
    targets: tuple[Target, ...] = (
        _polar_target(1, -10.0, 0.85, 0.22), _polar_target(2, 100.0, 0.85, 0.22),
        _polar_target(3, 28.0, 0.85, 0.22), _polar_target(4, 62.0, 0.85, 0.22))
    lockout_s: float = 4.0
    timeout_s: float = 4.0

    def centred_at(self, x: float, y: float) -> TargetLayout:
        """The same layout moved so the rest area is centred on ``(x, y)`` (the subject's
        relaxed cursor position, measured after calibration)."""
        dx, dy = x - self.rest_x, y - self.rest_y
        return replace(self, rest_x=x, rest_y=y,
                       targets=tuple(replace(t, x=t.x + dx, y=t.y + dy) for t in self.targets))

    def in_rest(self, xy: tuple[float, float]) -> bool:
        return math.hypot(xy[0] - self.rest_x, xy[1] - self.rest_y) <= self.rest_radius

    def target(self, inp: int) -> Target:
        for t in self.targets:
            if t.input == inp:
                return t
        raise KeyError(f"no target for input {inp}")


class _Phase(str, enum.Enum):
    WAIT_REST = "wait_rest"  # not yet seen at rest (start, or after a suspension)
    IDLE = "idle"
    SELECTED = "selected"
    CONTINUOUS = "continuous"


@dataclass
class FourTargetSelector:
    """The four-target paradigm (see the module docstring). :ivar layout: geometry and times."""

    layout: TargetLayout = field(default_factory=TargetLayout)

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.events: list[SelectorEvent] = []
        self.phase = _Phase.WAIT_REST
        self.selected: int | None = None
        self._t_selected = -math.inf
        self._inside: set[int] = set()
        self._last_t: float | None = None

    @property
    def state(self) -> str:
        return self.phase.value

    @property
    def locked(self) -> frozenset[int]:
        """Inputs whose targets cannot be hit right now."""
        if self.phase is _Phase.SELECTED and self._last_t is not None \
                and self._last_t - self._t_selected < self.layout.lockout_s:
            return frozenset(t.input for t in self.layout.targets if t.input != self.selected)
        return frozenset()

    def update(self, t_s: float, xy: tuple[float, float]) -> list[Activation]:
        lay = self.layout
        dt = 0.0 if self._last_t is None else t_s - self._last_t
        self._last_t = t_s
        rest = lay.in_rest(xy)
        inside = {t.input for t in lay.targets if t.contains(xy)}
        entered = inside - self._inside
        self._inside = inside
        out: list[Activation] = []
        if self.phase is _Phase.WAIT_REST:
            if rest:
                self.phase = _Phase.IDLE
            return out
        if self.phase is _Phase.CONTINUOUS:
            assert self.selected is not None
            if rest:
                out.append(Activation(self.selected, t_s, dt, first=False))
                return out
            self.events.append(SelectorEvent("released", self.selected, t_s))
            self.phase, self.selected = _Phase.IDLE, None
        if self.phase is _Phase.SELECTED:
            assert self.selected is not None
            if rest:
                k = self.selected
                self.events.append(SelectorEvent("activated", k, t_s))
                out.append(Activation(k, t_s, 0.0, first=True))
                if k in CONTINUOUS_INPUTS:
                    self.phase = _Phase.CONTINUOUS
                else:
                    self.phase, self.selected = _Phase.IDLE, None
                return out
            if t_s - self._t_selected >= lay.timeout_s:
                self.events.append(SelectorEvent("timeout", self.selected, t_s))
                self.phase, self.selected = _Phase.IDLE, None
            elif t_s - self._t_selected >= lay.lockout_s:
                others = sorted(entered - {self.selected})
                if others:  # the lock-out is over: another hit replaces the selection
                    self._select(others[0], t_s)
                return out
            else:
                return out
        if self.phase is _Phase.IDLE and entered:
            self._select(min(entered), t_s)
        return out

    def _select(self, inp: int, t_s: float) -> None:
        self.phase, self.selected, self._t_selected = _Phase.SELECTED, inp, t_s
        self.events.append(SelectorEvent("selected", inp, t_s))

    def suspend(self, t_s: float) -> None:
        if self.phase is not _Phase.WAIT_REST:
            self.events.append(SelectorEvent("suspended", self.selected or 0, t_s))
        self.phase, self.selected = _Phase.WAIT_REST, None
        self._inside = set()


@dataclass
class ScanningSelector:
    """The 1-D scanning paradigm: hold a contraction while options 1..n are highlighted in
    turn (``dwell_s`` each, starting with option 1 at the contraction's onset); releasing
    activates the highlighted option. Continuous inputs (3, 4) then act until the next
    contraction begins.

    The contraction level is ``x + y`` of the cursor (= 0.5 (P1/g1 + P2/g2) by Eq. 1: the
    site's total effort), with hysteresis: a contraction starts above ``on_level`` and
    ends below ``off_level``.
    """

    n_options: int = 4
    dwell_s: float = 2.0
    on_level: float = 0.6
    off_level: float = 0.4

    def __post_init__(self) -> None:
        if not (0 < self.off_level < self.on_level) or self.n_options < 1 or self.dwell_s <= 0:
            raise ConfigError("need 0 < off_level < on_level, n_options >= 1, dwell_s > 0")
        self.reset()

    def reset(self) -> None:
        self.events: list[SelectorEvent] = []
        self.phase = _Phase.WAIT_REST
        self.selected: int | None = None
        self._onset = 0.0
        self._last_t: float | None = None

    @property
    def state(self) -> str:
        return self.phase.value

    @property
    def onset_s(self) -> float:
        """When the contraction now being held began (s)."""
        return self._onset

    def highlighted(self, t_s: float) -> int:
        """Option highlighted at ``t_s`` during a contraction (1-based)."""
        return 1 + int((t_s - self._onset) // self.dwell_s) % self.n_options

    def update(self, t_s: float, xy: tuple[float, float]) -> list[Activation]:
        level = xy[0] + xy[1]
        dt = 0.0 if self._last_t is None else t_s - self._last_t
        self._last_t = t_s
        out: list[Activation] = []
        if self.phase is _Phase.WAIT_REST:
            if level < self.off_level:
                self.phase = _Phase.IDLE
            return out
        if self.phase is _Phase.CONTINUOUS:
            assert self.selected is not None
            if level <= self.on_level:
                out.append(Activation(self.selected, t_s, dt, first=False))
                return out
            self.events.append(SelectorEvent("released", self.selected, t_s))
            self.phase, self.selected = _Phase.IDLE, None
        if self.phase is _Phase.IDLE:
            if level > self.on_level:
                self.phase, self._onset = _Phase.SELECTED, t_s
            return out
        # SELECTED: the contraction is held, the options scan
        if level < self.off_level:
            k = self.highlighted(t_s)
            self.events.append(SelectorEvent("activated", k, t_s))
            out.append(Activation(k, t_s, 0.0, True))
            if k in CONTINUOUS_INPUTS:
                self.phase, self.selected = _Phase.CONTINUOUS, k
            else:
                self.phase = _Phase.IDLE
        return out

    def suspend(self, t_s: float) -> None:
        if self.phase is not _Phase.WAIT_REST:
            self.events.append(SelectorEvent("suspended", self.selected or 0, t_s))
        self.phase, self.selected = _Phase.WAIT_REST, None
