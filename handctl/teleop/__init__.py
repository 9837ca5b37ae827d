"""EMG teleoperation of an arm and a hand (seed 004: Vogel, Castellini, van der Smagt).

Nine EMG envelopes -> 25 Hz resampling and a 400 ms moving average
(:mod:`~handctl.teleop.pipeline`) -> seven Gaussian-kernel SVRs for the wrist pose
(x, y, z, alpha, beta, gamma) and the grasp force (:mod:`~handctl.teleop.model`) ->
virtual walls (:mod:`~handctl.teleop.walls`) -> a 20 Hz -> 1 kHz rate-limited
interpolator (:mod:`~handctl.teleop.interpolator`) -> an :class:`~handctl.interfaces.Arm`,
and a force-triggered grasp with hysteresis on a :class:`~handctl.interfaces.Hand`
(:mod:`~handctl.teleop.grasp`). :class:`TeleopController` runs the loop. Depends on the
interfaces only; training needs scikit-learn (``handctl[learn]``), prediction does not.
"""

from .grasp import GraspController, GraspEvent
from .interpolator import PAPER_MAX_RATE_RAD_S, PAPER_MAX_SPEED_M_S, CartesianInterpolator
from .metrics import nmse
from .model import DEFAULT_GRID, GRIDS, TARGETS, TeleopModel, sequential_subsample
from .pipeline import RESAMPLE_HZ, WINDOW_TICKS, ResampledAverage, process_recording
from .session import TeleopController, TeleopLog, TeleopMapping
from .walls import PlanarWall, VirtualWalls, box_walls

__all__ = [
    "CartesianInterpolator", "PAPER_MAX_SPEED_M_S", "PAPER_MAX_RATE_RAD_S", "GraspController", "GraspEvent", "nmse",
    "TeleopModel", "TARGETS", "DEFAULT_GRID", "GRIDS", "sequential_subsample", "ResampledAverage", "process_recording",
    "RESAMPLE_HZ", "WINDOW_TICKS", "TeleopController", "TeleopLog", "TeleopMapping", "PlanarWall", "VirtualWalls",
    "box_walls",
]
