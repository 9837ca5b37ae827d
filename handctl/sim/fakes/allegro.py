"""``sim://hand/allegro``: a fake 16-joint Allegro hand in joint-position mode, in the scene.

Each joint tracks its target at a bounded rate (``max_velocity_rad_s``), so its angle is
an exact piecewise-linear function of time and can be evaluated at any past instant: the
scene's sensors sample the hand as it was at their own sample times. While the hand is
open, the world's scene (:func:`~handctl.sim.scene.scene.scene_of`) takes its joint
angles from it, so commanding the joints moves the sensors.

Safety semantics (documented in ``docs/scene.md``):

* ``stop(digits)`` and ``disable()`` make the joints of those digits **hold** the angle
  they have at that instant (a position-controlled hand keeps its grip; it does not go
  limp and drop the object);
* the watchdog: when no command or heartbeat arrives for ``watchdog_s`` while the hand is
  enabled and a joint is still moving, every joint holds where it is at the expiry instant
  and a ``FaultKind.WATCHDOG`` fault latches and disables the hand (``enable()`` resumes),
  the latch rule every Hand follows (``Hand.clear_faults``);
* targets outside a joint's limits raise :class:`~handctl.errors.CommandRangeError`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from ...clock import Clock
from ...errors import ConfigError
from ...hands.kinematics import FINGERS, default_kinematics
from ...lifecycle import HandBase
from ...registry import url_form_of
from ...types import CommandMode, DeviceInfo, DigitStatus, FaultKind, HandState
from ..world import SimWorld
from .base import SimBackend, SimConfig

__all__ = ["SimAllegroHand", "SimAllegroConfig"]

F = NDArray[np.float64]
_HISTORY_S = 2.0  # how far back joint_angles_at() must answer exactly (sensor periods are ~10 ms)


class SimAllegroConfig(SimConfig):
    watchdog_s: float = Field(0.5, gt=0, le=10, description="hold every joint after this long without a command, s")
    max_velocity_rad_s: float = Field(4.0, gt=0, le=50, description="joint speed toward the target, rad/s")
    name: str = Field("allegro", min_length=1, description="key of this hand in world.hands")


class _Segment:
    """From ``t0`` every joint moves from ``q0`` toward ``target`` at ``v`` rad/s."""

    __slots__ = ("t0", "q0", "target", "delta")

    def __init__(self, t0: float, q0: F, target: F) -> None:
        self.t0, self.q0, self.target = t0, q0, target
        self.delta = target - q0

    def at(self, t: float, v: float) -> F:
        step = v * max(0.0, t - self.t0)
        # np.clip(delta, -step, step) (no NaN here: targets pass the limit check)
        return np.asarray(self.q0 + np.minimum(np.maximum(self.delta, -step), step))

    def settled_s(self, v: float) -> float:
        return self.t0 + float(np.max(np.abs(self.target - self.q0))) / v


class SimAllegroHand(SimBackend, HandBase):
    """Fake Allegro hand; construct with ``world=`` to share the scene with the sensors."""

    interface: ClassVar[str] = "Hand"
    url_form: ClassVar[str] = url_form_of("sim://hand/allegro")
    description: ClassVar[str] = "fake 16-joint Allegro hand (joint positions) moving the scene's sensors"
    Config = SimAllegroConfig

    def __init__(self, config: SimAllegroConfig | None = None, *, world: SimWorld | None = None,
                 clock: Clock | None = None, **options: Any) -> None:
        self.config = config if config is not None else SimAllegroConfig(**options)
        self.world = self._world(self.config, world, clock)
        super().__init__(clock=self.world.clock)
        self.kinematics = default_kinematics()
        k = self.kinematics
        self._info = DeviceInfo(
            interface="Hand", backend="sim://hand/allegro", model="simulated Allegro Hand v4 (right)",
            channels=k.joint_names, units="rad", sample_rate_hz=333.0, digits=FINGERS, joints=k.joint_names,
            command_modes=frozenset({CommandMode.JOINT_POSITION}), limits=k.limits(),
            extra={"watchdog_s": self.config.watchdog_s, "max_velocity_rad_s": self.config.max_velocity_rad_s,
                   "joint_order": "index 0-3, middle 4-7, ring 8-11, thumb 12-15"},
        )
        self._v = self.config.max_velocity_rad_s
        self._range = k.upper - k.lower
        self._history: list[_Segment] = []
        self._watchdog_fired = False

    # -- lifecycle -----------------------------------------------------------------------
    def _open(self) -> None:
        from ..scene.scene import scene_of

        if self.config.name in self.world.hands:
            raise ConfigError(f"the world already has a hand named {self.config.name!r}; pass name=...")
        scene = scene_of(self.world)
        assert scene is not None
        if scene.hand is not None:
            raise ConfigError("the scene is already driven by another sim://hand/allegro hand")
        now = self.clock.now()
        q0 = scene.posture.copy()
        self._history = [_Segment(now, q0, q0.copy())]
        self.world.hands[self.config.name] = self  # type: ignore[assignment]
        scene.hand = self
        self._scene = scene

    def _close(self) -> None:
        self._sync()
        if getattr(self, "_scene", None) is not None and self._scene.hand is self:
            self._scene.hand = None
        self.world.hands.pop(self.config.name, None)

    def _enable(self) -> None:
        self._watchdog_fired = False

    # A command or heartbeat refreshes the watchdog; an expiry that already happened must
    # be applied first, or the refresh would erase it from the (lazily built) history.
    def _catch_up(self) -> None:
        self._sync()

    # -- truth, for the scene and tests ------------------------------------------------------
    def joint_angles_at(self, t: float) -> F:
        """(16,) joint angles at time ``t`` s (exact for the last ``2 s``), rad."""
        self._sync()
        # the newest segment started by t (segments start in time order, and a query is
        # nearly always about the last one or two)
        hist = self._history
        i = len(hist) - 1
        while i > 0 and not hist[i].t0 <= t:
            i -= 1
        return hist[i].at(t, self._v)

    def closure(self) -> dict[str, float]:
        """Per digit, the mean flexion of its joints 1..3 scaled to 0 (lower) .. 1 (upper limit)."""
        return dict(zip(FINGERS, self._closure(self.joint_angles_at(self.clock.now())), strict=True))

    def _closure(self, q: F) -> list[float]:
        frac = ((q - self.kinematics.lower) / self._range).tolist()
        # np.mean of three: their sum left to right, over 3
        return [((frac[4 * i + 1] + frac[4 * i + 2]) + frac[4 * i + 3]) / 3 for i in range(len(FINGERS))]

    # -- hooks ---------------------------------------------------------------------------------
    def _set_joint_positions(self, positions_rad: np.ndarray) -> None:
        self._sync()
        now = self.clock.now()
        self._push(now, positions_rad.astype(np.float64))
        self._watchdog_fired = False

    def _stop(self, digits: Sequence[str]) -> None:
        self._sync()
        now = self.clock.now()
        q = self.joint_angles_at(now)
        target = self._history[-1].target.copy()
        for d in digits:
            i = FINGERS.index(d)
            target[4 * i: 4 * i + 4] = q[4 * i: 4 * i + 4]
        self._push(now, target)

    def _read(self, timeout: float | None) -> HandState:
        self._sync()
        now = self.clock.now()
        q = self.joint_angles_at(now)
        seg = self._history[-1]
        remaining = (seg.target - q).tolist()
        status = []
        for i in range(len(FINGERS)):
            r = remaining[4 * i: 4 * i + 4]
            if all(abs(x) < 1e-12 for x in r):
                status.append(DigitStatus.STOPPED)
            else:  # the sign of np.sum(r[1:]): three terms left to right
                status.append(DigitStatus.CLOSING if (r[1] + r[2]) + r[3] > 0 else DigitStatus.OPENING)
        faults, latched = self._take_faults()
        n = len(FINGERS)
        return HandState(timestamp=now, digits=FINGERS, status=np.array(status, dtype=np.uint8),
                         current_a=np.full(n, np.nan), closure=np.array(self._closure(q)),
                         feedback_age_s=np.zeros(n), joint_angles_rad=q, enabled=self.is_enabled, faults=faults,
                         latched=latched)

    # -- internals -------------------------------------------------------------------------------
    def _push(self, t: float, target: F) -> None:
        q = self._history[-1].at(t, self._v)
        self._history.append(_Segment(t, q, target))
        cutoff = t - _HISTORY_S
        while len(self._history) > 1 and self._history[1].t0 <= cutoff:
            self._history.pop(0)

    def _sync(self) -> None:
        """Apply a watchdog expiry that happened before now (hold at the expiry instant)."""
        if not self.is_enabled or self._watchdog_fired or not self._history:
            return
        expiry = self._last_command_s + self.config.watchdog_s
        if not math.isfinite(expiry) or expiry > self.clock.now():
            return
        seg = self._history[-1]
        if seg.settled_s(self._v) <= expiry or seg.t0 > expiry:
            return  # nothing was moving at the expiry
        self._watchdog_fired = True
        q = seg.at(expiry, self._v)
        self._history.append(_Segment(expiry, q, q.copy()))
        self._report(FaultKind.WATCHDOG, None, f"no command for {self.config.watchdog_s:g} s: every joint holds its"
                     " position and the hand is disabled; enable() to resume", expiry)
