"""Grasp pre-shapes: Robo-Limb pre-grasp XML, the shipped grip library, an executor for
velocity-mode hands and the three transition strategies of the thesis.

Depends only on :mod:`handctl.types`, :mod:`handctl.interfaces` and :mod:`handctl.clock`.
"""

from .catalog import GripLibrary, load_library
from .executor import ExecutionReport, ExecutorState, GripExecutor, MotionPlan, TimedCommand
from .model import DigitCommand, Grip, GripCategory, GripStep
from .timing import DIGITS, ROBOLIMB_TRAVEL_S, DigitTravel
from .transitions import STRATEGIES, ClosedLoop, OpenFirst, Preprocessed, make_strategy
from .xmlio import GripFileError, load_grip, load_step, parse_step, save_grip, write_step

__all__ = [
    "GripLibrary", "load_library", "ExecutionReport", "ExecutorState", "GripExecutor", "MotionPlan", "TimedCommand",
    "DigitCommand", "Grip", "GripCategory", "GripStep", "DIGITS", "ROBOLIMB_TRAVEL_S", "DigitTravel",
    "STRATEGIES", "ClosedLoop", "OpenFirst", "Preprocessed", "make_strategy",
    "GripFileError", "load_grip", "load_step", "parse_step", "save_grip", "write_step",
]
