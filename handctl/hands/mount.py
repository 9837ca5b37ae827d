"""Where a proximity sensor sits on a hand: the one sensor-mount type of handctl.

A mount names the hand link the sensor is fixed to and the sensor's pose in that link's
frame. The sensor frame's +z is the beam (the direction its ray leaves). The same type is
used by the simulated scene (which casts the beam), by the VL6180X array's layout (whose
bus slots extend it with addresses and pins) and by P2GI (which turns a distance along the
beam into a point in the world).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from ..errors import ConfigError

__all__ = ["SensorMount", "quat_z_to"]


def quat_z_to(direction: tuple[float, float, float] | NDArray[np.float64]) -> tuple[float, float, float, float]:
    """The shortest-arc unit quaternion ``(x, y, z, w)`` turning +z onto ``direction``.

    :raises ValueError: for a zero vector.
    """
    d = np.asarray(direction, dtype=np.float64)
    n = float(np.linalg.norm(d))
    if n == 0.0:
        raise ConfigError("a beam direction must be non-zero")
    d = d / n
    # Half-way vector h between +z and d: q = (z x h, z . h). Stable up to antiparallel.
    h = d + np.array([0.0, 0.0, 1.0])
    nh = float(np.linalg.norm(h))
    if nh < 1e-12:  # opposite: half a turn about x
        return (1.0, 0.0, 0.0, 0.0)
    h = h / nh
    xyz = np.array([-h[1], h[0], 0.0])
    w = float(h[2])
    return (float(xyz[0]), float(xyz[1]), float(xyz[2]), float(w))


class SensorMount(BaseModel):
    """One sensor on a hand link.

    :ivar name: channel name (``info.channels`` and frames).
    :ivar link: the link it is fixed to: ``"palm"`` or ``"<finger>_<0..3|tip>"`` (see
        :attr:`handctl.hands.AllegroKinematics.link_names`).
    :ivar position_mm: sensor origin (its emitting face) in the link frame, mm.
    :ivar orientation_xyzw: sensor frame in the link frame, unit quaternion scalar last;
        the beam is the sensor's +z.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(min_length=1)
    link: str = "palm"
    position_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation_xyzw: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    @classmethod
    def pointing(cls, name: str, link: str, position_mm: tuple[float, float, float],
                 direction: tuple[float, float, float]) -> SensorMount:
        """A mount whose beam points along ``direction`` (link frame, any length)."""
        return cls(name=name, link=link, position_mm=position_mm, orientation_xyzw=quat_z_to(direction))

    @property
    def beam_direction(self) -> tuple[float, float, float]:
        """Unit beam direction (sensor +z) in the link frame."""
        x, y, z, w = self.orientation_xyzw
        n = (x * x + y * y + z * z + w * w) ** 0.5 or 1.0
        x, y, z, w = x / n, y / n, z / n, w / n
        return (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))

    @property
    def position_m(self) -> tuple[float, float, float]:
        """Sensor origin in the link frame, m."""
        x, y, z = self.position_mm
        return (x / 1000.0, y / 1000.0, z / 1000.0)
