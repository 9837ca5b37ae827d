"""The teleoperation loop: EMG in, 20 Hz decoded pose and force, 1 kHz arm set-points, grasp.

:class:`TeleopController` is written against the interfaces only (an
:class:`~handctl.interfaces.Arm`, optionally a :class:`~handctl.interfaces.Hand`, and EMG
chunks from any :class:`~handctl.interfaces.EMGChannel`):

* :meth:`~TeleopController.push_emg` feeds the 25 Hz / 400 ms chain
  (:class:`~handctl.teleop.pipeline.ResampledAverage`);
* :meth:`~TeleopController.tick`, called once per arm control period (1 ms), decodes the
  newest feature vector every ``1 / decode_rate_hz`` (the paper's 20 Hz), maps the pose
  to the arm (:class:`TeleopMapping`, 1:1 by default), keeps the target off the virtual
  walls, hands it to the rate-limited interpolator, sends the interpolator's set-point to
  the arm, and on decode ticks updates the grasp controller.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..clock import Clock
from ..errors import ConfigError
from ..interfaces import Arm
from ..types import EMGChunk
from .grasp import GraspController
from .interpolator import CartesianInterpolator
from .model import TeleopModel
from .pipeline import ResampledAverage
from .rotation import quat_from_euler
from .walls import VirtualWalls

__all__ = ["TeleopMapping", "TeleopController", "TeleopLog"]

F = NDArray[np.float64]


@dataclass(frozen=True)
class TeleopMapping:
    """Human wrist (body frame, m; alpha/beta/gamma, rad) -> arm base frame.

    ``robot = robot_origin_m + scale (human - human_origin_m)``; the relaxed posture
    (the origin, angles zero) maps to the identity orientation.
    """

    human_origin_m: tuple[float, float, float]
    robot_origin_m: tuple[float, float, float]
    scale: float = 1.0

    def __post_init__(self) -> None:
        if not self.scale > 0:
            raise ConfigError(f"scale must be positive, got {self.scale}")

    def position(self, human_m: ArrayLike) -> F:
        h = np.asarray(human_m, dtype=np.float64)
        return np.asarray(np.asarray(self.robot_origin_m) + self.scale * (h - np.asarray(self.human_origin_m)))

    def orientation(self, euler_rad: ArrayLike) -> F:
        a, b, g = (float(v) for v in np.asarray(euler_rad, dtype=np.float64))
        return quat_from_euler(a, b, g)


@dataclass
class TeleopLog:
    """What the loop did; ``arrays()`` stacks it."""

    decode_t: list[float] = field(default_factory=list)
    decoded: list[F] = field(default_factory=list)  # (7,) raw model output
    target_m: list[F] = field(default_factory=list)  # after mapping and walls
    set_t: list[float] = field(default_factory=list)
    set_m: list[F] = field(default_factory=list)
    set_q: list[F] = field(default_factory=list)

    def arrays(self) -> dict[str, F]:
        return {"decode_t": np.array(self.decode_t), "decoded": np.array(self.decoded).reshape(-1, 7),
                "target_m": np.array(self.target_m).reshape(-1, 3), "set_t": np.array(self.set_t),
                "set_m": np.array(self.set_m).reshape(-1, 3), "set_q": np.array(self.set_q).reshape(-1, 4)}


class TeleopController:
    """EMG-driven Cartesian teleoperation of an arm (and a hand).

    :param model: the trained seven-target decoder.
    :param arm: an open arm; :meth:`start` enables it.
    :param mapping: human-to-arm frame mapping.
    :param walls: virtual walls applied to every target.
    :param grasp: grasp controller for the hand (``None``: arm only).
    :param interpolator: default: the paper's 0.25 m/s, 0.3 rad/s at the arm's rate.
    :param decode_rate_hz: decoder rate (the paper's 20 Hz).
    :param clock: time source: the clock the arm and the EMG are stamped with (the ``Arm``
        interface does not expose one, so it is passed, as to every algorithm).
    :param log: keep every set-point (for evaluation and plots).
    """

    def __init__(self, model: TeleopModel, arm: Arm, *, mapping: TeleopMapping, walls: VirtualWalls,
                 grasp: GraspController | None = None, interpolator: CartesianInterpolator | None = None,
                 decode_rate_hz: float = 20.0, clock: Clock, log: bool = True) -> None:
        if not decode_rate_hz > 0:
            raise ConfigError(f"decode_rate_hz must be positive, got {decode_rate_hz}")
        self.model, self.arm, self.mapping, self.walls, self.grasp = model, arm, mapping, walls, grasp
        self.interpolator = interpolator or CartesianInterpolator()
        self.decode_period_s = 1.0 / decode_rate_hz
        self.clock: Clock = clock
        self.pipeline = ResampledAverage(len(model.features_))
        self._features: F | None = None
        self._next_decode = float("nan")
        self.log = TeleopLog() if log else None

    def start(self) -> None:
        """Enable the arm and start the set-point at its measured pose."""
        self.arm.enable()
        state = self.arm.read()
        p, q = state.position_m, state.orientation_xyzw
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
            p, q = state.target_position_m, state.target_orientation_xyzw  # an arm without feedback
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
            raise ConfigError(f"{self.arm.info.backend} reports no pose to start from; command it once first")
        self.interpolator.reset(p, q)
        self._next_decode = self.clock.now()

    def push_emg(self, chunk: EMGChunk) -> None:
        """Feed EMG samples (any chunking); the newest completed 25 Hz feature is kept."""
        _, feats = self.pipeline.push_chunk(chunk)
        if feats.shape[0]:
            self._features = feats[-1]

    def tick(self) -> None:
        """One arm control period: decode when due, then send the next set-point."""
        now = self.clock.now()
        if self._features is not None and now >= self._next_decode - 1e-9:
            self._decode(now)
            while self._next_decode <= now + 1e-9:
                self._next_decode += self.decode_period_s
        p, q = self.interpolator.step()
        self.arm.set_cartesian_target(p, q)
        if self.log is not None:
            self.log.set_t.append(now)
            self.log.set_m.append(p)
            self.log.set_q.append(q)

    def _decode(self, now: float) -> None:
        assert self._features is not None
        y = self.model.predict(self._features[None, :])[0]
        target = self.walls.constrain(self.mapping.position(y[:3]))
        self.interpolator.set_target(target, self.mapping.orientation(y[3:6]))
        if self.grasp is not None:
            self.grasp.update(float(y[6]), now)
        if self.log is not None:
            self.log.decode_t.append(now)
            self.log.decoded.append(y)
            self.log.target_m.append(target)
