"""Hands as plain data: kinematics, joint limits and sensor mounts.

Used by the simulated scene (``handctl.sim.scene``), by the VL6180X array's layout (whose
bus slots are :class:`SensorMount` s with addresses) and by algorithms such as P2GI, which
must know where each sensor looks on real hardware as much as in simulation. Nothing here
does I/O or imports ``handctl.sim`` / ``handctl.drivers``.
"""

from .description import HandDescription, allegro_p2gi
from .kinematics import FINGERS, LINK_SUFFIXES, AllegroKinematics, HandFrames, default_kinematics, load_allegro_data
from .layout import p2gi_layout
from .mount import SensorMount, quat_z_to
from .postures import GraspPosture

__all__ = [
    "AllegroKinematics", "HandFrames", "FINGERS", "LINK_SUFFIXES", "default_kinematics", "load_allegro_data",
    "SensorMount", "quat_z_to", "p2gi_layout", "HandDescription", "allegro_p2gi", "GraspPosture",
]
