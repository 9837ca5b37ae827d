"""``lsl-arm://<stream name>``: publish Cartesian arm set-points as an LSL outlet (extra ``lsl``).

For an arm driven by an external controller (a ROS node, a vendor SDK, a real-time box):
handctl does the validation, the lifecycle and the watchdog bookkeeping, and publishes
every accepted set-point as one sample of an LSL stream the controller subscribes to.

Stream: type ``ArmTarget``, 8 ``double64`` channels ``x_m, y_m, z_m, qx, qy, qz, qw,
enabled`` (position in the arm's base frame, unit quaternion scalar last, 1.0 while the
arm is enabled), irregular rate (``nominal_srate = 0``: one sample per command or
heartbeat), source id from the URL (default ``handctl-arm-<name>``). Consumers must match
the source id, not only the name (``docs/lifecycle-and-safety.md``), and treat a sample
with ``enabled = 0`` as "hold the current pose".

Safety: ``stop()``, ``disable()``, ``close()`` and a watchdog expiry each publish one
``enabled = 0`` sample repeating the last set-point. A library without a background
thread cannot notice on its own that the controlling loop died, so the watchdog here is
checked on every call; the consumer must also stop when no sample arrives for
``info.extra["watchdog_s"]`` (a heartbeat re-publishes the set-point, so a live loop is
never silent that long). There is no feedback path: ``read()`` reports the measured pose
as ``nan`` and the set-point in force.

pylsl is used directly and only here (imported at ``open()``), so this file does not
depend on the rest of :mod:`handctl.drivers.lsl`.
"""

from __future__ import annotations

import importlib
import math
from typing import Any, ClassVar

import numpy as np
from pydantic import Field, field_validator

from ...clock import Clock
from ...config import BackendConfig
from ...errors import BackendUnavailableError, DeviceError
from ...lifecycle import ArmBase
from ...registry import BackendURL, config_from_url, url_form_of
from ...types import ArmState, DeviceInfo, FaultKind, HandFault

__all__ = ["LSLArm", "LSLArmConfig", "CHANNELS", "STREAM_TYPE"]

CHANNELS = ("x_m", "y_m", "z_m", "qx", "qy", "qz", "qw", "enabled")
STREAM_TYPE = "ArmTarget"
_UNITS = ("m", "m", "m", "", "", "", "", "bool")


class LSLArmConfig(BackendConfig):
    """Options of ``lsl-arm://<name>``; ``name`` is the URL host."""

    name: str = Field(min_length=1, description="LSL stream name")
    source_id: str | None = Field(None, min_length=1, description="source id of the outlet (default handctl-arm-<name>)")
    watchdog_s: float = Field(0.5, gt=0, le=10, description="stop after this long without a command, s")
    workspace: tuple[float, float, float, float, float, float] = Field(
        (0.2, 0.9, -0.6, 0.6, -0.2, 0.8), description="x_lo,x_hi,y_lo,y_hi,z_lo,z_hi of the workspace box, m")
    max_velocity_m_s: float = Field(0.25, gt=0, le=5, description="speed limit announced to callers, m/s")
    max_angular_velocity_rad_s: float = Field(0.3, gt=0, le=10, description="rate limit announced to callers, rad/s")

    @field_validator("workspace", mode="before")
    @classmethod
    def _split(cls, value: Any) -> Any:
        if isinstance(value, str):
            return tuple(float(v) for v in value.split(","))
        return value

    @field_validator("workspace")
    @classmethod
    def _ordered(cls, value: tuple[float, ...]) -> tuple[float, ...]:
        if not all(math.isfinite(v) for v in value) or any(value[2 * i] >= value[2 * i + 1] for i in range(3)):
            raise ValueError("workspace must be six finite numbers x_lo,x_hi,y_lo,y_hi,z_lo,z_hi with lo < hi")
        return value


class LSLArm(ArmBase):
    """An :class:`~handctl.interfaces.Arm` whose set-points go out as an LSL stream."""

    interface: ClassVar[str] = "Arm"
    url_form: ClassVar[str] = url_form_of("lsl-arm")
    description: ClassVar[str] = "publish Cartesian arm set-points as an LSL stream"

    def __init__(self, config: LSLArmConfig | None = None, *, clock: Clock | None = None, **options: Any) -> None:
        super().__init__(clock=clock)
        self.config = config if config is not None else LSLArmConfig(**options)
        c = self.config
        w = c.workspace
        self.source_id = c.source_id or f"handctl-arm-{c.name}"
        self._info = DeviceInfo(
            interface="Arm", backend="lsl-arm", model=f"LSL outlet {c.name!r} ({STREAM_TYPE})", channels=CHANNELS,
            units="m", sample_rate_hz=None,
            limits={"x_m": (w[0], w[1]), "y_m": (w[2], w[3]), "z_m": (w[4], w[5]),
                    "velocity_m_s": (0.0, c.max_velocity_m_s), "angular_velocity_rad_s": (0.0, c.max_angular_velocity_rad_s)},
            serial_number=self.source_id,
            extra={"watchdog_s": c.watchdog_s, "stream_name": c.name, "stream_type": STREAM_TYPE,
                   "source_id": self.source_id, "feedback": False},
        )
        self._outlet: Any = None
        self._target: np.ndarray | None = None
        self._faults: list[HandFault] = []
        self.samples_sent = 0

    @classmethod
    def from_url(cls, url: BackendURL, *, clock: Clock | None = None, **kwargs: Any) -> LSLArm:
        from urllib.parse import unquote

        config = config_from_url(LSLArmConfig, url, cls.url_form, name=unquote(url.host))
        return cls(config, clock=clock, **kwargs)

    # -- lifecycle ---------------------------------------------------------------------
    def _open(self) -> None:
        try:
            pylsl = importlib.import_module("pylsl")
        except ImportError as exc:
            raise BackendUnavailableError("lsl-arm:// needs pylsl: pip install 'handctl[lsl]'", extra="lsl",
                                          name="pylsl") from exc
        try:
            info = pylsl.StreamInfo(self.config.name, STREAM_TYPE, len(CHANNELS), 0.0, "double64", self.source_id)
            chans = info.desc().append_child("channels")
            for label, unit in zip(CHANNELS, _UNITS):
                ch = chans.append_child("channel")
                ch.append_child_value("label", label)
                ch.append_child_value("unit", unit)
            info.desc().append_child_value("frame", "arm base frame; quaternion scalar last")
            info.desc().append_child_value("watchdog_s", repr(self.config.watchdog_s))
            self._outlet = pylsl.StreamOutlet(info)
        except Exception as exc:  # liblsl raises RuntimeError/OSError when it cannot bind
            raise DeviceError(f"lsl-arm://{self.config.name}: cannot create the LSL outlet ({exc}); "
                              f"check the liblsl configuration (LSLAPICFG)") from exc
        self._pylsl = pylsl
        self._target = None
        self._faults = []

    def _close(self) -> None:
        self._outlet = None  # liblsl withdraws the stream when the outlet is destroyed

    def _stop(self) -> None:
        self._publish(enabled=False)

    def _catch_up(self) -> None:
        if not self._is_enabled:
            return
        expiry = self._last_command_s + self.config.watchdog_s
        if self.clock.now() > expiry:
            self._faults.append(HandFault(FaultKind.WATCHDOG, expiry, None,
                                          f"no command or heartbeat for {self.config.watchdog_s:g} s: hold published"))
            self._is_enabled = False
            self._publish(enabled=False)

    def heartbeat(self) -> None:
        super().heartbeat()
        if self._is_enabled:
            self._publish(enabled=True)

    def _set_cartesian_target(self, position_m: np.ndarray, orientation_xyzw: np.ndarray) -> None:
        self._target = np.concatenate([position_m, orientation_xyzw])
        self._publish(enabled=True)

    def _read(self, timeout: float | None) -> ArmState:
        nan3 = np.full(3, np.nan)
        target = self._target if self._target is not None else np.full(7, np.nan)
        faults, self._faults = tuple(self._faults), []
        return ArmState(timestamp=self.clock.now(), position_m=nan3, orientation_xyzw=np.full(4, np.nan),
                        velocity_m_s=nan3, angular_velocity_rad_s=nan3, target_position_m=target[:3],
                        target_orientation_xyzw=target[3:], enabled=self._is_enabled, faults=faults)

    def _publish(self, *, enabled: bool) -> None:
        if self._outlet is None or self._target is None:
            return  # nothing commanded yet: there is no set-point to hold or repeat
        sample = [*self._target.tolist(), 1.0 if enabled else 0.0]
        try:
            self._outlet.push_sample(sample)
        except Exception as exc:
            raise DeviceError(f"lsl-arm://{self.config.name}: push_sample failed ({exc})") from exc
        self.samples_sent += 1
