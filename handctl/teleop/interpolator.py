"""From 20 Hz decoded poses to a 1 kHz set-point stream the arm can follow.

The decoder gives a new wrist pose every 50 ms; the arm's controller runs every 1 ms. The
:class:`CartesianInterpolator` moves its set-point toward the newest target along the
straight line (position) and the shorter great-circle arc (orientation), with

* speed at most ``max_speed_m_s`` (paper: 0.25 m/s) and rotation rate at most
  ``max_rate_rad_s`` (paper: 0.3 rad/s) in every step;
* the speed along the path ramped by ``max_accel_m_s2`` and braked as ``sqrt(2 a d)``
  so it arrives with zero speed (smooth starts and stops);
* never overshooting: each step lands on the segment between the set-point and the
  target, and exactly on the target once it is within one step.

When the target jumps to another direction, only the part of the current velocity that
points toward the new target is kept (a reversal starts again from rest), so the path
speed stays continuous within the acceleration bound except for that projection.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError
from .rotation import quat_slerp

__all__ = ["CartesianInterpolator", "PAPER_MAX_SPEED_M_S", "PAPER_MAX_RATE_RAD_S"]

F = NDArray[np.float64]
PAPER_MAX_SPEED_M_S = 0.25
PAPER_MAX_RATE_RAD_S = 0.3


class CartesianInterpolator:
    """Rate-limited, non-overshooting set-point generator.

    :param rate_hz: output rate (the arm controller's, 1000 Hz).
    :param max_speed_m_s: translational speed limit, m/s.
    :param max_rate_rad_s: rotational speed limit, rad/s.
    :param max_accel_m_s2: path acceleration, m/s^2.
    :param max_ang_accel_rad_s2: rotational acceleration, rad/s^2.
    :raises ConfigError: for a non-positive parameter.
    """

    def __init__(self, *, rate_hz: float = 1000.0, max_speed_m_s: float = PAPER_MAX_SPEED_M_S,
                 max_rate_rad_s: float = PAPER_MAX_RATE_RAD_S, max_accel_m_s2: float = 1.0,
                 max_ang_accel_rad_s2: float = 1.5) -> None:
        values = (rate_hz, max_speed_m_s, max_rate_rad_s, max_accel_m_s2, max_ang_accel_rad_s2)
        if not all(math.isfinite(v) and v > 0 for v in values):
            raise ConfigError(f"interpolator parameters must be positive and finite, got {values}")
        self.dt = 1.0 / rate_hz
        self.max_speed_m_s = max_speed_m_s
        self.max_rate_rad_s = max_rate_rad_s
        self.max_accel_m_s2 = max_accel_m_s2
        self.max_ang_accel_rad_s2 = max_ang_accel_rad_s2
        self._p: F | None = None

    def reset(self, position_m: ArrayLike, orientation_xyzw: ArrayLike) -> None:
        """Start at rest at this pose (the arm's measured pose), which is also the target."""
        self._p = np.array(position_m, dtype=np.float64)
        q = np.array(orientation_xyzw, dtype=np.float64)
        self._q = q / np.linalg.norm(q)
        self._pt, self._qt = self._p.copy(), self._q.copy()
        self._dir = np.zeros(3)
        self._speed = 0.0
        self._rate = 0.0
        self._axis = np.zeros(3)

    def set_target(self, position_m: ArrayLike, orientation_xyzw: ArrayLike) -> None:
        """A new target (from the 20 Hz decoder); the set-point heads there from now on.

        :raises ConfigError: before :meth:`reset`, or for a non-finite target.
        """
        if self._p is None:
            raise ConfigError("call reset(pose) before set_target()")
        p = np.array(position_m, dtype=np.float64)
        q = np.array(orientation_xyzw, dtype=np.float64)
        if p.shape != (3,) or q.shape != (4,) or not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
            raise ConfigError(f"target must be a finite (3,) position and (4,) quaternion, got {p} and {q}")
        self._pt, self._qt = p, q / np.linalg.norm(q)

    @property
    def position_m(self) -> F:
        assert self._p is not None
        return self._p.copy()

    @property
    def orientation_xyzw(self) -> F:
        return np.asarray(self._q.copy())

    @property
    def speed_m_s(self) -> float:
        """Path speed of the last step, m/s."""
        return self._speed

    @property
    def rate_rad_s(self) -> float:
        """Rotation rate of the last step, rad/s."""
        return self._rate

    def step(self) -> tuple[F, F]:
        """Advance one period; return the new ``(position_m, orientation_xyzw)`` set-point."""
        if self._p is None:
            raise ConfigError("call reset(pose) before step()")
        # plain floats: this runs 1000 times per second of teleoperation
        dt = self.dt
        px, py, pz = self._p.tolist()
        tx, ty, tz = self._pt.tolist()
        dx, dy, dz = tx - px, ty - py, tz - pz
        d = math.hypot(dx, dy, dz)  # scaled: no underflow to 0 for tiny (even subnormal) distances
        if d == 0.0:
            self._speed = 0.0
        else:
            ux, uy, uz = dx / d, dy / d, dz / d
            ox, oy, oz = self._dir.tolist()
            carried = self._speed * max(0.0, ux * ox + uy * oy + uz * oz)  # keep only the part heading to the new target
            speed = min(self.max_speed_m_s, carried + self.max_accel_m_s2 * dt, math.sqrt(2.0 * self.max_accel_m_s2 * d))
            step = speed * dt
            if step >= d:
                self._p = self._pt.copy()
                self._speed = d / dt
            else:
                self._p = np.array([px + step * ux, py + step * uy, pz + step * uz])
                self._speed = speed
            self._dir = np.array([ux, uy, uz])
        # rotation: the relative rotation q_t q^-1 gives the remaining angle and its axis
        ax_, ay_, az_, aw_ = self._q.tolist()
        bx, by, bz, bw = self._qt.tolist()
        rx = aw_ * bx - ax_ * bw + ay_ * bz - az_ * by
        ry = aw_ * by - ay_ * bw + az_ * bx - ax_ * bz
        rz = aw_ * bz - az_ * bw + ax_ * by - ay_ * bx
        rw = aw_ * bw + ax_ * bx + ay_ * by + az_ * bz
        vn = math.sqrt(rx * rx + ry * ry + rz * rz)
        theta = 2.0 * math.atan2(vn, abs(rw))
        if theta == 0.0:
            self._rate = 0.0
        else:
            sign = 1.0 if rw >= 0 else -1.0
            axis = np.array([sign * rx / vn, sign * ry / vn, sign * rz / vn])
            carried = self._rate * max(0.0, float(axis @ self._axis))
            rate = min(self.max_rate_rad_s, carried + self.max_ang_accel_rad_s2 * dt,
                       math.sqrt(2.0 * self.max_ang_accel_rad_s2 * theta))
            phi = rate * dt
            if phi >= theta:
                self._q = self._qt.copy()
                self._rate = theta / dt
            else:
                self._q = quat_slerp(self._q, self._qt, phi / theta)
                self._rate = rate
            self._axis = axis
        return self._p.copy(), self._q.copy()
