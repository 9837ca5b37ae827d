"""Object-centre and size tracking with a Kalman filter.

The shape estimator gives, at every decision, the object size and the offset from the
cloud's centre to the object's centre; cloud centre + offset, carried into the world, is
a measurement of the object's centre. The object stands still in the world, so the state
``[x, y, z, size]`` (m) follows a random walk whose small process noise lets the estimate
settle as the scan improves; the measurement noise is the shape estimator's residual
spread (stored with the model). Tracking in the world frame keeps the hand's own motion
out of the filter; the planner reads the estimate back in the hand frame.

The filter is filterpy's ``KalmanFilter`` (``F = H = I``) written out for this model:
the same ``numpy.dot`` products on the same array layouts in the same order, minus the
products with the identity (exact: ``I A`` is ``A``) and the bookkeeping copies
(``x_prior``, ``P_post``, ...), so each step gives filterpy's bits at a fraction of its
cost, and the 40 Hz loop does not import filterpy (``tests/p2gi/test_speed_exact.py``
runs both on the same measurements).
"""

from __future__ import annotations

import numpy as np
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
        self._eye = np.eye(4)
        self.reset()

    def reset(self) -> None:
        """Forget the object."""
        self._r = np.diag(self.measurement_sd_m ** 2)
        self._x = np.zeros((4, 1))
        self._p = np.eye(4) * self.initial_sd ** 2
        self._t: float | None = None

    @property
    def initialised(self) -> bool:
        return self._t is not None

    def update(self, t: float, centre_world_m: ArrayLike, size_m: float) -> tuple[F, float]:
        """Fuse one measurement taken at ``t`` s; returns the filtered ``(centre, size)``."""
        z = np.append(np.asarray(centre_world_m, dtype=np.float64), float(size_m)).reshape(4, 1)
        if self._t is None:
            self._x = z.copy()
        else:
            dt = max(t - self._t, 0.0)
            # predict (F = I): x stays, P + Q
            p = self._p + self._eye * self.process_sd ** 2 * dt
            # update (H = I): filterpy's products, in its order
            r = self._r
            y = z - self._x
            k = np.dot(p, np.linalg.inv(p + r))
            self._x = self._x + np.dot(k, y)
            i_kh = self._eye - k
            self._p = np.dot(np.dot(i_kh, p), i_kh.T) + np.dot(np.dot(k, r), k.T)
        self._t = t
        return self.centre_m, self.size_m

    @property
    def centre_m(self) -> F:
        return self._x[:3, 0].copy()

    @property
    def size_m(self) -> float:
        return float(self._x[3, 0])

    @property
    def covariance(self) -> F:
        return self._p.copy()
