"""The single-site sEMG band-power cursor and its multi-stage grasp pipeline (seed 002).

Depends only on :mod:`handctl.types`, :mod:`handctl.interfaces`, :mod:`handctl.clock`,
the grip library (:mod:`handctl.grips`) and the streaming filter of :mod:`handctl.triggers`;
never on drivers or simulators.
"""

from .calibration import calibrate_gains
from .controller import CursorController, DisplayFrame
from .dsp import BandGains, BandPowerChain, ChainConfig, ChainOutput, equation_1
from .electrode import ElectrodeGuard, ElectrodeState
from .grasps import GraspCandidate, GripDatabase, SceneObject, TableScene, demonstration_unreachable
from .pipeline import GraspPipeline, Stage, Transition
from .selectors import Activation, FourTargetSelector, ScanningSelector, Selector, Target, TargetLayout

__all__ = [
    "calibrate_gains", "CursorController", "DisplayFrame", "BandGains", "BandPowerChain", "ChainConfig",
    "ChainOutput", "equation_1", "ElectrodeGuard", "ElectrodeState", "GraspCandidate", "GripDatabase",
    "SceneObject", "TableScene", "demonstration_unreachable", "GraspPipeline", "Stage", "Transition",
    "Activation", "FourTargetSelector", "ScanningSelector", "Selector", "Target", "TargetLayout",
]
