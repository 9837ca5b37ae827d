"""The simulated hand-object scene of P2GI (seed 000): the Allegro hand with 16 proximity
sensors, objects on a table, exact ray casting, and reach-to-grasp trials.

See ``docs/scene.md`` for the frames, the sensor layout and the reach generator. The hand
itself (kinematics, limits, sensor mounts) is plain data in :mod:`handctl.hands`; the names
re-exported here are that package's.
"""

from ...hands import FINGERS, AllegroKinematics, HandFrames, SensorMount, default_kinematics, p2gi_layout
from .catalogue import NAMED_OBJECTS, TEST_OBJECTS, TRAINING_OBJECTS, parse_object
from .cone import cone_directions
from .contact import Contact, close_fingers
from .planner import approach_penetration, plan_reach
from .reach import P2GI_TASKS, GraspPosture, ReachTrial, SubjectStyle, minimum_jerk
from .scene import Scene, SensorRays, default_scene, scene_of
from .shapes import Box, Cylinder, Primitive, SceneObject, Sphere

__all__ = [
    "AllegroKinematics", "HandFrames", "FINGERS", "default_kinematics",
    "SensorMount", "p2gi_layout", "cone_directions",
    "Primitive", "Sphere", "Cylinder", "Box", "SceneObject",
    "parse_object", "TRAINING_OBJECTS", "TEST_OBJECTS", "NAMED_OBJECTS",
    "Scene", "SensorRays", "scene_of", "default_scene",
    "Contact", "close_fingers",
    "GraspPosture", "SubjectStyle", "ReachTrial", "plan_reach", "minimum_jerk", "P2GI_TASKS", "approach_penetration",
]
