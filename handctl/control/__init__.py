"""Closed-loop controllers that wire sensors to a hand through the interfaces only."""

from .emg_grasp import ControllerEvent, EMGGraspController

__all__ = ["EMGGraspController", "ControllerEvent"]
