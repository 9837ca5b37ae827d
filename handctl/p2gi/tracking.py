"""Object-centre and size tracking with a Kalman filter (filterpy).

The shape estimator gives, at every decision, the object size and the offset from the
cloud's centre to the object's centre; cloud centre + offset, carried into the world, is
a measurement of the object's centre. The object stands still in the world, so the state
``[x, y, z, size]`` (m) follows a random walk whose small process noise lets the estimate
settle as the scan improves; the measurement noise is the shape estimator's residual
spread (stored with the model). Tracking in the world frame keeps the hand's own motion
out of the filter; the planner reads the estimate back in the hand frame.
"""

from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import KalmanFilter
from numpy.typing import ArrayLike, NDArray

__all__ = ["ObjectTracker"]

F = NDArray[np.float64]


class ObjectTracker:
    """Kalman filter over the object centre (world, m) and size (m).

    :param measurement_sd_m: (4,) measurement standard deviations: centre x, y, z and size, m.
    :param process_sd_m_per_sqrt_s: random-walk intensity of the state, m/sqrt(s).
    :param initial_sd_m: prior standard deviation when the first measurement arrives, m.
    """

    def __init__(self, measurement_sd_m: ArrayLike = (0.004, 0.004, 0.004, 0.006), *,
                 process_sd_m_per_sqrt_s: float = 0.01, initial_sd_m: float = 0.05) -> None:
        self.measurement_sd_m = np.asarray(measurement_sd_m, dtype=np.float64).reshape(4)
        self.process_sd = float(process_sd_m_per_sqrt_s)
        self.initial_sd = float(initial_sd_m)
        self.reset()

    def reset(self) -> None:
        """Forget the object."""
        kf = KalmanFilter(dim_x=4, dim_z=4)
        kf.F = np.eye(4)
        kf.H = np.eye(4)
        kf.R = np.diag(self.measurement_sd_m ** 2)
        kf.P = np.eye(4) * self.initial_sd ** 2
        self._kf = kf
        self._q_per_s = np.eye(4) * self.process_sd ** 2  # Q = this * dt, as (eye * sd**2) * dt
        self._z = np.empty((4, 1))
        self._t: float | None = None
        # the filter per component (see _components): the diagonals of R, Q per second, P and x
        self._r = np.diag(kf.R).tolist()
        self._q = np.diag(self._q_per_s).tolist()
        self._p = np.diag(kf.P).tolist()
        self._x: list[float] = []
        self._scalar = True  # False once a measurement the per-component form does not cover arrived

    @property
    def initialised(self) -> bool:
        return self._t is not None

    def update(self, t: float, centre_world_m: ArrayLike, size_m: float) -> tuple[F, float]:
        """Fuse one measurement taken at ``t`` s; returns the filtered ``(centre, size)``."""
        z = self._z  # the measurement column [x, y, z, size]
        z[:3, 0] = centre_world_m
        z[3, 0] = float(size_m)
        kf = self._kf
        zl = z[:, 0].tolist()
        # finite and no -0.0 (whose sign a product with the identity does not keep)
        self._scalar = self._scalar and all(math.isfinite(v) and (v != 0.0 or math.copysign(1.0, v) > 0) for v in zl)
        if self._t is None:
            kf.x = z.copy()
            self._x = zl
        elif self._scalar:
            self._components(zl, max(t - self._t, 0.0))
        else:  # filterpy's own methods (kf.x and kf.P are always the current state)
            kf.Q = self._q_per_s * max(t - self._t, 0.0)
            kf.predict()
            kf.update(z)
        self._t = t
        return self.centre_m, self.size_m

    def _components(self, z: list[float], dt: float) -> None:
        """filterpy's ``predict`` + ``update`` per component, on Python floats.

        Every matrix of this filter is diagonal (F = H = I; Q, R and the prior P diagonal),
        so P stays diagonal and the four components are four scalar filters. Each matrix
        product's diagonal then has one non-zero term, so numpy's (BLAS's) result is that
        one rounded product whatever order it sums in, the inverse of the diagonal S is the
        reciprocal of each entry, and a product with the identity returns its argument for
        finite values other than -0.0 (the only measurements taken here). Per component,
        as filterpy computes it: ``p += q dt; s = p + r; k = p (1 / s);
        x += k (z - x); p = ((1 - k) p)(1 - k) + (k r) k``; the same doubles
        (``tests/p2gi/test_speed_parts.py`` checks them against filterpy's own methods).
        """
        xs, ps, r, q = self._x, self._p, self._r, self._q
        for i in range(4):
            p = ps[i] + q[i] * dt
            k = p * (1.0 / (p + r[i]))
            xs[i] = xs[i] + k * (z[i] - xs[i])
            a = 1.0 - k
            ps[i] = (a * p) * a + (k * r[i]) * k
        kf = self._kf
        kf.x = np.array(xs)[:, None]
        kf.P = np.diag(ps)

    @property
    def centre_m(self) -> F:
        return np.asarray(self._kf.x[:3, 0], dtype=np.float64).copy()

    @property
    def size_m(self) -> float:
        return float(self._kf.x[3, 0])

    @property
    def covariance(self) -> F:
        return np.asarray(self._kf.P, dtype=np.float64).copy()
