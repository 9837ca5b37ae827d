"""Emulated SEM Glove bridge firmware, and ``sim://semglove`` (the real driver on it).

The firmware keeps the glove's applied assistance level, which follows the commanded one
at a slew-rate limit, and runs the command watchdog: ``watchdog`` ms after the last
command or heartbeat it ramps the level to zero at the ENABLE's ramp rate, then unpowers
the actuator and reports the trip until the next ENABLE. DISABLE ramps down the same way.
Fingertip forces come from a pluggable source ``(t, applied level) -> (3,) N`` (thumb,
index, middle), clipped at the sensors' full scale and sent in mN.

Model state is integrated exactly (piecewise linear in time) up to each frame's instant
and to each command's instant, so the trip happens at its exact time.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field

from ...clock import Clock
from ...drivers.bridge.codec import AckStatus
from ...drivers.bridge.framing import Frame
from ...drivers.semglove.codec import GloveLayout, GloveState, SEMGloveProtocol
from ...drivers.semglove.driver import SEMGloveSerial
from ...registry import BackendURL, config_from_url, url_form_of
from ..bridge.firmware import BridgeFirmware
from ..bridge.serial_port import EmulatedSerial, WireFaults
from ..fakes.base import SimConfig, counter_rng
from ..world import SimWorld

__all__ = ["SEMGloveFirmware", "GraspForceSource", "FingertipForceSource", "SimSEMGloveBridge", "make_semglove_port"]

#: (t s, applied assistance 0..1) -> fingertip force (N) at thumb, index, middle
FingertipForceSource = Callable[[float, float], ArrayLike]


class GraspForceSource:
    """Default fingertip forces: a seeded gain per finger times the applied level (the
    glove pressing the fingers onto an object), plus sensor noise.

    :param world: random streams. :param name: stream name.
    """

    def __init__(self, world: SimWorld, name: str = "semglove") -> None:
        rng = world.rng(f"{name}/fingertips")
        self.gain_n = np.array([rng.uniform(9.0, 11.0), rng.uniform(5.0, 7.0), rng.uniform(5.0, 7.0)])
        self._key = int(rng.integers(2**63))

    def __call__(self, t: float, level: float) -> NDArray[np.float64]:
        noise = counter_rng(self._key, round(t * 1e6)).normal(0.0, 0.02, 3)
        return np.asarray(np.maximum(self.gain_n * level + noise, 0.0))


def _toward(value: float, target: float, step: float) -> float:
    return min(target, value + step) if target > value else max(target, value - step)


class SEMGloveFirmware(BridgeFirmware):
    """The SEM Glove bridge.

    :param force_source: fingertip forces. :param layout: what HELLO reports.
    :param slew_per_s: fastest change of the applied level under command, 1/s.
    """

    def __init__(self, force_source: FingertipForceSource, *, layout: GloveLayout | None = None, slew_per_s: float = 4.0,
                 protocol: SEMGloveProtocol | None = None, **kwargs: Any) -> None:
        self.glove_protocol = protocol or SEMGloveProtocol()
        super().__init__(self.glove_protocol, **kwargs)
        self.force_source = force_source
        self.glove = layout or GloveLayout()
        self.slew_per_s = slew_per_s

    def _on_boot(self, now: float) -> None:
        self.enabled = False
        self.tripped = False
        self.disabling = False
        self.commanded = 0.0
        self.applied = 0.0
        self.watchdog_s = math.inf
        self.ramp_per_s = 1.0
        self.last_command_t = now
        self._model_t = now
        self.trips: list[float] = []
        #: fault injection: the fingertip sensor electronics report a fault
        self.sensor_fault = False

    def _layout(self) -> bytes:
        return self.glove_protocol.encode_layout(self.glove)

    def _stream_type(self) -> int:
        return self.glove_protocol.STATE

    def _heartbeat(self, now: float) -> None:
        self._advance(now)
        self.last_command_t = now

    def _advance(self, t: float) -> None:
        """Integrate the level from the model time to ``t`` (s), tripping the watchdog on time."""
        while self._model_t < t:
            t0, t1, trip = self._model_t, t, False
            releasing = self.tripped or self.disabling
            if self.enabled and not releasing and self.last_command_t + self.watchdog_s <= t:
                t1, trip = max(self.last_command_t + self.watchdog_s, t0), True
            target, rate = (0.0, self.ramp_per_s) if releasing else (self.commanded, self.slew_per_s)
            self.applied = _toward(self.applied, target, rate * (t1 - t0))
            self._model_t = t1
            if trip:
                self.tripped, self.commanded = True, 0.0
                self.trips.append(t1)
            if (self.tripped or self.disabling) and self.applied <= 0.0 and self.enabled:
                self.enabled = False  # ramp finished: actuator unpowered
                self.disabling = False

    def _sample(self, t: float) -> bytes:
        self._advance(t)
        force = np.asarray(self.force_source(t, self.applied), dtype=np.float64)
        mn = np.clip(np.rint(force * 1000), 0, self.glove.force_full_scale_mn).astype(np.int64)
        state = GloveState(self.tick(t), self.enabled, self.tripped, self.sensor_fault, round(self.commanded * 1000),
                           round(self.applied * 1000), mn)
        return self.glove_protocol.encode_state(state)

    def _command(self, frame: Frame, now: float) -> tuple[AckStatus, int]:
        p = self.glove_protocol
        self._advance(now)
        if frame.type == p.ENABLE:
            wd_ms, ramp = p.decode_enable(frame.payload)
            if not 0 < wd_ms <= self.glove.watchdog_max_ms or ramp == 0:
                return AckStatus.OUT_OF_RANGE, 0
            self.enabled, self.tripped, self.disabling = True, False, False
            self.watchdog_s, self.ramp_per_s = wd_ms / 1000, ramp / 1000
            self.commanded = 0.0
            self.last_command_t = now
            return AckStatus.OK, wd_ms
        if frame.type == p.DISABLE:
            self.commanded = 0.0
            self.disabling = self.enabled
            return AckStatus.OK, 0
        if frame.type == p.SET_ASSIST:
            level = p.decode_set_assist(frame.payload)
            if level > self.glove.max_level_permille:
                return AckStatus.OUT_OF_RANGE, 0
            if level > 0 and self.tripped:
                return AckStatus.WATCHDOG_TRIPPED, 0
            if level > 0 and (not self.enabled or self.disabling):
                return AckStatus.NOT_ENABLED, 0
            self.commanded = level / 1000
            self.last_command_t = now
            return AckStatus.OK, level
        return AckStatus.UNKNOWN_COMMAND, 0


def make_semglove_port(world: SimWorld, *, force_source: FingertipForceSource | None = None, faults: WireFaults | None = None,
                       seed: int = 0, rx_buffer_bytes: int = 1 << 16, **firmware_options: Any) -> EmulatedSerial:
    """An emulated port with a SEM Glove bridge behind it, on ``world``'s clock.

    The fingertip force source is, in order: ``force_source``;
    ``world.extensions["semglove_force_source"]`` (where a grasp model registers itself);
    a :class:`GraspForceSource`.
    """
    source = force_source if force_source is not None else world.extensions.get("semglove_force_source")
    if source is None:
        source = GraspForceSource(world, f"semglove/{seed}")
    firmware = SEMGloveFirmware(source, serial_number=f"SEM{seed:05d}", **firmware_options)
    return EmulatedSerial(firmware, world.clock, faults=faults, seed=seed, rx_buffer_bytes=rx_buffer_bytes,
                          name=f"emulated-semglove-{seed}")


class SimSEMGloveBridgeConfig(SimConfig):
    state_rate_hz: float = Field(100.0, gt=0, le=1000)
    watchdog_s: float = Field(0.5, gt=0, le=5.0)
    ramp_down_s: float = Field(0.5, ge=0.02, le=10.0)
    corrupt_p: float = Field(0.0, ge=0, le=1)
    drop_p: float = Field(0.0, ge=0, le=1)


class SimSEMGloveBridge:
    """``sim://semglove``: the real :class:`~handctl.drivers.semglove.driver.SEMGloveSerial`
    driver on an emulated bridge (``port.firmware``) behind an :class:`EmulatedSerial`."""

    interface: ClassVar[str] = "Hand"
    url_form: ClassVar[str] = url_form_of("sim://semglove")
    description: ClassVar[str] = "real SEM Glove driver on an emulated serial bridge"

    @classmethod
    def from_url(cls, url: BackendURL, *, world: SimWorld | None = None, clock: Clock | None = None,
                 force_source: FingertipForceSource | None = None, **kwargs: Any) -> SEMGloveSerial:
        c = config_from_url(SimSEMGloveBridgeConfig, url, cls.url_form)
        if world is None:
            world = SimWorld(seed=c.seed, clock=clock)
        port = make_semglove_port(world, force_source=force_source, faults=WireFaults(corrupt_p=c.corrupt_p, drop_p=c.drop_p),
                                  seed=c.seed)
        return SEMGloveSerial(port=port, clock=world.clock, backend="sim://semglove", state_rate_hz=c.state_rate_hz,
                              watchdog_s=c.watchdog_s, ramp_down_s=c.ramp_down_s, **kwargs)
