"""``sim://hand/glove``: a fake SEM Glove, an assist-force soft exoskeleton.

Three fingers with fingertip force sensors (thumb, index, middle), commanded in
:attr:`~handctl.types.CommandMode.ASSIST_FORCE` mode with an assistance level 0..1. The
tendon actuators follow the commanded level with a first-order lag ``tau_s``. Fingertip
force is what the sensors between fingertip and object read::

    F_d = share_d * (human grip on the object + assist_n * level)   while an object is held
    F_d = noise                                                      otherwise

The held object and its mass come from ``world.extensions["grasp_object"]`` (a callable
``t -> (held, mass_kg)``) or, when absent, from the world's forearm model (the person
grasping with the glove on); the human grip needed grows with the payload. When no command
or heartbeat arrives for ``watchdog_s`` the level **ramps** to zero at ``ramp_per_s`` (a soft
glove releasing abruptly could drop the object) and a watchdog fault is reported.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from ...clock import Clock
from ...errors import ConfigError
from ...lifecycle import HandBase
from ...registry import url_form_of
from ...types import CommandMode, DeviceInfo, DigitStatus, FaultKind, HandState
from ..forearm import fingertip_force_n, forearm_of
from ..world import SimWorld
from .base import CounterStreams, SimBackend, SimConfig

__all__ = ["SimSEMGlove", "SimSEMGloveConfig", "GLOVE_DIGITS"]

GLOVE_DIGITS = ("thumb", "index", "middle")
FEEDBACK_PERIOD_S = 0.01


class SimSEMGloveConfig(SimConfig):
    watchdog_s: float = Field(0.5, gt=0, le=10, description="ramp assistance down after this long without a command, s")
    ramp_per_s: float = Field(1.0, gt=0, le=100, description="watchdog ramp-down rate, level per s")
    tau_s: float = Field(0.15, gt=0, le=5, description="actuator lag (first-order time constant), s")
    assist_n: float = Field(20.0, gt=0, le=100, description="total fingertip force added at level 1 on a held object, N")
    noise_n: float = Field(0.05, ge=0, description="fingertip sensor noise, N (RMS)")
    name: str = Field("semglove", min_length=1, description="key of this hand in world.hands")


class SimSEMGlove(SimBackend, HandBase):
    """Fake SEM Glove; see the module docstring."""

    interface: ClassVar[str] = "Hand"
    url_form: ClassVar[str] = url_form_of("sim://hand/glove")
    description: ClassVar[str] = "fake SEM Glove (assist-force mode, fingertip forces)"
    Config = SimSEMGloveConfig

    def __init__(self, config: SimSEMGloveConfig | None = None, *, world: SimWorld | None = None,
                 clock: Clock | None = None, **options: Any) -> None:
        self.config = config if config is not None else SimSEMGloveConfig(**options)
        self.world = self._world(self.config, world, clock)
        super().__init__(clock=self.world.clock)
        c = self.config
        self._info = DeviceInfo(
            interface="Hand", backend="sim://hand/glove", model="simulated SEM Glove",
            channels=GLOVE_DIGITS, units="N", sample_rate_hz=1 / FEEDBACK_PERIOD_S, digits=GLOVE_DIGITS,
            command_modes=frozenset({CommandMode.ASSIST_FORCE}),
            limits={"assist_level": (0.0, 1.0), "force_n": (0.0, 60.0)},
            extra={"watchdog_s": c.watchdog_s, "ramp_per_s": c.ramp_per_s, "tau_s": c.tau_s, "assist_n": c.assist_n},
        )
        self._key = int(self.world.rng(f"sim://hand/glove/{c.name}/{c.seed}").integers(2**63))
        self._noise = CounterStreams(self._key)  # tick k's force noise: counter_rng(key, k)
        self._target = 0.0
        self._level = 0.0
        self._synced_s = 0.0
        self._ramping = False

    # -- lifecycle -----------------------------------------------------------------------
    def _open(self) -> None:
        if self.config.name in self.world.hands:
            raise ConfigError(f"the world already has a hand named {self.config.name!r}; pass name=...")
        self._synced_s = self.clock.now()
        self.world.hands[self.config.name] = self  # type: ignore[assignment]

    def _close(self) -> None:
        self.world.hands.pop(self.config.name, None)

    def _catch_up(self) -> None:
        # Lazy simulation: apply a watchdog trip that is already due before a heartbeat
        # or command refreshes the deadline.
        self._sync()

    def _set_assist_level(self, level: float) -> None:
        self._sync()
        self._target, self._ramping = level, False

    def _stop(self, digits: Sequence[str]) -> None:
        # The glove has one actuator set: stopping any finger releases the assistance.
        self._sync()
        self._target, self._ramping = 0.0, False

    def closure(self) -> dict[str, float]:
        """Truth for other fakes: the actuators' level as closure of each finger."""
        self._sync()
        return {d: self._level for d in GLOVE_DIGITS}

    @property
    def level(self) -> float:
        """Actual (lagged) assistance level now."""
        self._sync()
        return self._level

    # -- simulation ----------------------------------------------------------------------
    def _sync(self) -> None:
        now = self.clock.now()
        c = self.config
        if self.is_enabled and not self._ramping and self._target > 0:
            due = self._last_command_s + c.watchdog_s
            if due <= now:
                self._advance(max(due, self._synced_s))
                self._ramping = True
                # As the real bridge does (and the latch rule of every Hand): a tripped glove
                # must be enabled again before it accepts a new level (the ramp carries on).
                self._report(FaultKind.WATCHDOG, None, f"no command for {c.watchdog_s:g} s: ramping assistance to zero; "
                             "enable() again to resume", due)
        self._advance(now)

    def _advance(self, t: float) -> None:
        dt = t - self._synced_s
        if dt <= 0:
            return
        if self._ramping:
            self._level = max(0.0, self._level - self.config.ramp_per_s * dt)
            self._target = self._level
        else:
            self._level = self._target + (self._level - self._target) * math.exp(-dt / self.config.tau_s)
        self._synced_s = t

    def _held(self, t: float) -> tuple[bool, float]:
        source: Callable[[float], tuple[bool, float]] | None = self.world.extensions.get("grasp_object")
        if source is not None:
            return source(t)
        fa = forearm_of(self.world)
        return fa.grasped(t) if fa is not None else (False, 0.0)

    def _read(self, timeout: float | None) -> HandState:
        self._sync()
        now = self.clock.now()
        k = int(math.floor(now / FEEDBACK_PERIOD_S + 1e-9))
        held, mass = self._held(now)
        force = fingertip_force_n(held, mass, self._level, self.config.assist_n) \
            + self._noise.at(k).normal(0.0, self.config.noise_n, 3)
        faults, latched = self._take_faults()
        moving = abs(self._target - self._level) > 1e-3
        status = DigitStatus.CLOSING if moving and self._target > self._level else (
            DigitStatus.OPENING if moving else DigitStatus.STOPPED)
        return HandState(
            timestamp=now, digits=GLOVE_DIGITS,
            status=np.full(3, int(status), dtype=np.uint8),
            current_a=np.full(3, np.nan), closure=np.full(3, self._level),
            feedback_age_s=np.full(3, now - k * FEEDBACK_PERIOD_S),
            force_n=np.maximum(force, 0.0), assist_level=self._level, enabled=self.is_enabled, faults=faults,
            latched=latched,
        )
