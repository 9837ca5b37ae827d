"""``sim://robolimb``: the real :class:`~handctl.drivers.robolimb.driver.RoboLimbHand` wired
to the firmware emulator over a private python-can ``virtual`` channel, on the world's clock.

Everything above the CAN frames is the production driver, so a script developed against
``sim://robolimb`` runs unchanged on ``robolimb+can://pcan/PCAN_USBBUS1``. Obstacles from
``world.obstacles`` (closure per digit) are applied when the hand opens; ``emulator``
gives access to the firmware for fault injection and ground truth.
"""

from __future__ import annotations

from typing import Any, ClassVar

from pydantic import Field

from ...clock import Clock, SimClock
from ...drivers.robolimb.driver import RoboLimbConfig, RoboLimbHand
from ...errors import ConfigError
from ...registry import BackendURL, config_from_url, url_form_of
from ..fakes.base import SimConfig
from ..world import SimWorld
from .bus import RoboLimbEmulator

__all__ = ["SimRoboLimb", "SimRoboLimbConfig"]


class SimRoboLimbConfig(SimConfig):
    watchdog_s: float = Field(default=0.5, gt=0, le=10, description="driver watchdog, s")
    feedback_timeout_s: float = Field(default=0.1, gt=0, le=5, description="driver feedback-loss bound, s")
    unit_variation: float = Field(default=0.0, ge=0, le=0.2, description="relative s.d. of this unit's travel times")
    speed_jitter: float = Field(default=0.0, ge=0, le=0.2, description="relative s.d. of each motion's speed")
    alignment: str = Field(default="right", pattern="^(right|left)$", description="current bit alignment on the wire")
    calibration: str | None = Field(default=None, description="path of a listener calibration JSON")
    name: str = Field(default="robolimb", min_length=1, description="key of this hand in world.hands")


class SimRoboLimb(RoboLimbHand):
    """The Robo-Limb driver on an emulated hand. Construct with ``world=`` to share a world."""

    interface: ClassVar[str] = "Hand"
    url_form: ClassVar[str] = url_form_of("sim://robolimb")
    description: ClassVar[str] = "Robo-Limb firmware emulator on a virtual CAN bus, driven by the real driver"

    def __init__(self, config: SimRoboLimbConfig | None = None, *, world: SimWorld | None = None,
                 clock: Clock | None = None, **options: Any) -> None:
        self.sim_config = config if config is not None else SimRoboLimbConfig(**options)
        c = self.sim_config
        if world is None:
            world = SimWorld(seed=c.seed, clock=clock)
        elif clock is not None and clock is not world.clock:
            raise ConfigError("pass either world= or clock=, not a clock that differs from the world's")
        if not isinstance(world.clock, SimClock):
            raise ConfigError("sim://robolimb needs a SimClock (its firmware emits feedback on simulated time)")
        self.world = world
        seed = int(world.rng(f"sim://robolimb/{c.seed}").integers(2**31))
        self.emulator = RoboLimbEmulator(world.clock, seed=seed, unit_variation=c.unit_variation,
                                         speed_jitter=c.speed_jitter, alignment=c.alignment)  # type: ignore[arg-type]
        driver_config = RoboLimbConfig(interface="virtual", channel=self.emulator.channel, watchdog_s=c.watchdog_s,
                                       feedback_timeout_s=c.feedback_timeout_s, current_alignment=c.alignment,  # type: ignore[arg-type]
                                       receive="poll", calibration=c.calibration)
        super().__init__(driver_config, bus=None, clock=world.clock)

    @classmethod
    def from_url(cls, url: BackendURL, *, world: SimWorld | None = None, clock: Clock | None = None,
                 **kwargs: Any) -> SimRoboLimb:
        if url.path not in ("", "/"):
            raise ConfigError(f"{url.raw!r}: fakes take no path; expected {cls.url_form}")
        return cls(config_from_url(SimRoboLimbConfig, url, cls.url_form), world=world, clock=clock, **kwargs)

    def _make_info(self, serial: str | None) -> Any:
        import dataclasses

        info = super()._make_info(serial)
        return dataclasses.replace(info, backend="sim://robolimb", model="Robo-Limb firmware emulator")

    def closure(self) -> dict[str, float]:
        """True closure per digit now (ground truth, as ``SimHand.closure``), so the other fakes
        of the world (e.g. ``sim://proximity``) see this hand close."""
        fw = self.emulator.firmware
        return {d: fw.closure(d) for d in fw.digits}

    def _open(self) -> None:
        if self.sim_config.name in self.world.hands:
            raise ConfigError(f"the world already has a hand named {self.sim_config.name!r}; pass name=...")
        self.emulator.start()
        for digit, closure in self.world.obstacles.items():
            if digit in self.emulator.firmware.digits:
                self.emulator.firmware.set_obstacle(digit, closure)
        self._given_bus = self.emulator.host_bus()
        try:
            super()._open()
        except BaseException:  # release what this open() acquired: the host end of the bus, the emulator
            self._given_bus.shutdown()
            self._given_bus = None
            self.emulator.stop()
            raise
        # world.hands is typed for SimHand; this hand offers the same closure() view
        self.world.hands[self.sim_config.name] = self  # type: ignore[assignment]

    def _close(self) -> None:
        self.world.hands.pop(self.sim_config.name, None)
        try:
            super()._close()
        finally:
            if self._given_bus is not None:
                self._given_bus.shutdown()
                self._given_bus = None
            self.emulator.stop()
