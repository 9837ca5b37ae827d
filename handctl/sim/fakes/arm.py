"""``sim://arm``: a Cartesian impedance-controlled arm stepped at 1 kHz on the SimClock.

The end effector behaves as a mass on a spring-damper toward the set-point, one per
translational axis and one for the rotation (the behaviour of a Cartesian impedance
controller on a torque-controlled arm such as the DLR LWR III, seen from the wrist):

    m a = K (x_target - x) - D v,            D = 2 zeta sqrt(K m)
    I alpha = K_r log(q_target q^-1) - D_r omega

integrated with semi-implicit Euler at exactly ``1 / control_rate_hz`` steps of simulated
time, lazily, whenever the arm is looked at. With the default critical damping
(``damping_ratio=1``) the impulse response is non-negative, so the arm's position is a
weighted average of its past set-points: an arm fed set-points inside a convex region
(the workspace box, the free side of virtual walls) stays inside it.

Safety semantics (as ``sim://hand``): commands need ``enable()``; a set-point outside the
workspace box raises :class:`~handctl.errors.CommandRangeError`; the controller's speed
limits (``velocity_m_s``, ``angular_velocity_rad_s``) saturate the motion; when neither a
command nor a heartbeat arrives for ``watchdog_s`` the arm holds the pose it had at the
expiry instant, reports ``FaultKind.WATCHDOG`` once and disables itself (``enable()``
again to continue).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from ...clock import Clock
from ...lifecycle import ArmBase
from ...registry import url_form_of
from ...types import ArmState, DeviceInfo, FaultKind, HandFault
from ..world import SimWorld
from .base import SimBackend, SimConfig

__all__ = ["SimArm", "SimArmConfig", "WORKSPACE_M"]

#: default workspace box in the base frame, m (a 7-DoF arm on a pedestal, reaching forward)
WORKSPACE_M = {"x_m": (0.20, 0.90), "y_m": (-0.60, 0.60), "z_m": (-0.20, 0.80)}
_EPS = 1e-9


class SimArmConfig(SimConfig):
    watchdog_s: float = Field(0.5, gt=0, le=10, description="hold the pose after this long without a command, s")
    control_rate_hz: float = Field(1000.0, ge=100, le=10000, description="impedance controller rate, Hz")
    stiffness_n_m: float = Field(1500.0, gt=0, le=1e5, description="translational Cartesian stiffness, N/m")
    mass_kg: float = Field(3.0, gt=0, le=100, description="effective end-effector mass, kg")
    rot_stiffness_nm_rad: float = Field(100.0, gt=0, le=1e4, description="rotational stiffness, N m / rad")
    inertia_kg_m2: float = Field(0.1, gt=0, le=10, description="effective rotational inertia, kg m^2")
    damping_ratio: float = Field(1.0, gt=0, le=10, description="damping ratio of both spring-dampers")
    max_velocity_m_s: float = Field(1.0, gt=0, le=5, description="controller's translational speed limit, m/s")
    max_angular_velocity_rad_s: float = Field(1.5, gt=0, le=10, description="controller's rotational speed limit, rad/s")
    home_x_m: float = Field(0.55, description="position at open(), m")
    home_y_m: float = Field(0.0, description="position at open(), m")
    home_z_m: float = Field(0.40, description="position at open(), m")


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of two scalar-last quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


def _rotvec_of(q: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle, rad) of a unit quaternion, angle in [0, pi]."""
    if q[3] < 0:
        q = -q
    s = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2])
    if s < 1e-12:
        return 2.0 * q[:3]
    return (2.0 * math.atan2(s, q[3]) / s) * q[:3]


def _quat_of(rotvec: np.ndarray) -> np.ndarray:
    angle = math.sqrt(float(rotvec @ rotvec))
    if angle < 1e-12:
        return np.array([0.5 * rotvec[0], 0.5 * rotvec[1], 0.5 * rotvec[2], 1.0])
    s = math.sin(0.5 * angle) / angle
    return np.array([rotvec[0] * s, rotvec[1] * s, rotvec[2] * s, math.cos(0.5 * angle)])


class SimArm(SimBackend, ArmBase):
    """Fake Cartesian impedance arm; ``world=`` or ``clock=`` (a SimClock) decide its time."""

    interface: ClassVar[str] = "Arm"
    url_form: ClassVar[str] = url_form_of("sim://arm")
    description: ClassVar[str] = "fake Cartesian impedance arm stepped at 1 kHz on the SimClock"
    Config = SimArmConfig

    def __init__(self, config: SimArmConfig | None = None, *, world: SimWorld | None = None,
                 clock: Clock | None = None, **options: Any) -> None:
        self.config = config if config is not None else SimArmConfig(**options)
        self.world = self._world(self.config, world, clock)
        super().__init__(clock=self.world.clock)
        c = self.config
        self._info = DeviceInfo(
            interface="Arm", backend="sim://arm", model="simulated Cartesian impedance arm (LWR III-like)",
            channels=("x", "y", "z", "qx", "qy", "qz", "qw"), units="m", sample_rate_hz=c.control_rate_hz,
            limits={**WORKSPACE_M, "velocity_m_s": (0.0, c.max_velocity_m_s),
                    "angular_velocity_rad_s": (0.0, c.max_angular_velocity_rad_s)},
            extra={"watchdog_s": c.watchdog_s, "control_rate_hz": c.control_rate_hz, "stiffness_n_m": c.stiffness_n_m,
                   "damping_ratio": c.damping_ratio, "frame": "base frame: x forward, y left, z up"},
        )
        self._dt = 1.0 / c.control_rate_hz
        self._k = c.stiffness_n_m / c.mass_kg
        self._d = 2.0 * c.damping_ratio * math.sqrt(c.stiffness_n_m / c.mass_kg)
        self._kr = c.rot_stiffness_nm_rad / c.inertia_kg_m2
        self._dr = 2.0 * c.damping_ratio * math.sqrt(c.rot_stiffness_nm_rad / c.inertia_kg_m2)
        self._faults: list[HandFault] = []
        self.saturated_steps = 0  # steps in which a controller speed limit acted (for tests and demos)

    # -- lifecycle ---------------------------------------------------------------------
    def _open(self) -> None:
        c = self.config
        home = np.array([c.home_x_m, c.home_y_m, c.home_z_m])
        self._check_pose(home, np.array([0.0, 0.0, 0.0, 1.0]))  # a home outside the box is a config error
        self._x = home
        self._v = np.zeros(3)
        self._q = np.array([0.0, 0.0, 0.0, 1.0])
        self._w = np.zeros(3)
        self._xt = self._x.copy()
        self._qt = self._q.copy()
        self._t0 = self.clock.now()
        self._k_done = 0
        self._faults = []

    def _enable(self) -> None:
        self._hold()

    def _stop(self) -> None:
        self._hold()

    def _catch_up(self) -> None:
        if self._is_open:
            self._sync()

    def _set_cartesian_target(self, position_m: np.ndarray, orientation_xyzw: np.ndarray) -> None:
        self._xt = position_m
        self._qt = orientation_xyzw

    def _read(self, timeout: float | None) -> ArmState:
        faults, self._faults = tuple(self._faults), []
        return ArmState(timestamp=self._t0 + self._k_done * self._dt, position_m=self._x, orientation_xyzw=self._q,
                        velocity_m_s=self._v, angular_velocity_rad_s=self._w, target_position_m=self._xt,
                        target_orientation_xyzw=self._qt, enabled=self._is_enabled, faults=faults)

    # -- internals -----------------------------------------------------------------------
    def _hold(self) -> None:
        self._xt = self._x.copy()
        self._qt = self._q.copy()

    def _sync(self) -> None:
        target_k = int((self.clock.now() - self._t0) / self._dt + _EPS)
        expiry = self._last_command_s + self.config.watchdog_s if self._is_enabled else math.inf
        while self._k_done < target_k:
            t_next = self._t0 + (self._k_done + 1) * self._dt
            if t_next > expiry + _EPS:
                self._hold()
                self._is_enabled = False
                self._faults.append(HandFault(FaultKind.WATCHDOG, expiry, None,
                                              f"no command or heartbeat for {self.config.watchdog_s:g} s: holding the pose"))
                expiry = math.inf
            self._step()
            self._k_done += 1

    def _step(self) -> None:
        # plain floats: a thousand of these per simulated second
        dt, c = self._dt, self.config
        k, d = self._k, self._d
        x, v, xt = self._x.tolist(), self._v.tolist(), self._xt.tolist()
        v = [v[i] + dt * (k * (xt[i] - x[i]) - d * v[i]) for i in range(3)]
        speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        if speed > c.max_velocity_m_s:
            v = [vi * (c.max_velocity_m_s / speed) for vi in v]
            self.saturated_steps += 1
        self._v = np.array(v)
        self._x = np.array([x[i] + dt * v[i] for i in range(3)])
        qx, qy, qz, qw = self._q.tolist()
        err = _rotvec_of(_qmul(self._qt, np.array([-qx, -qy, -qz, qw])))
        w = self._w + dt * (self._kr * err - self._dr * self._w)
        rate = math.sqrt(float(w @ w))
        if rate > c.max_angular_velocity_rad_s:
            w *= c.max_angular_velocity_rad_s / rate
            self.saturated_steps += 1
        self._w = w
        q = _qmul(_quat_of(w * dt), self._q)
        self._q = q / math.sqrt(float(q @ q))

    def truth(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(position_m, speed_m_s, rate_rad_s)`` now, without building an ArmState (for
        experiment loops that sample the arm every millisecond)."""
        self._sync()
        return self._x.copy(), np.array([math.sqrt(float(self._v @ self._v))]), np.array([math.sqrt(float(self._w @ self._w))])
