"""P2GI: proximity-perception grasping intelligence (seed 000) on the device interfaces.

Proximity readings become a point cloud of the object (:mod:`.mapping`), the cloud and the
distances become decoder inputs (:mod:`.features`), two perceptrons decide the grasp
posture and estimate the object's size and centre offset (:mod:`.mlp`, trained by
:mod:`.training`), a Kalman filter tracks the object (:mod:`.tracking`), the fingers are
planned around it (:mod:`.planning`) and driven on either kind of hand (:mod:`.output`) by
the 40 Hz loop (:mod:`.controller`). See ``docs/p2gi.md``.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..hands import GraspPosture, HandDescription, allegro_p2gi
from .controller import Decoders, EMGCloseOpen, P2GIController, StepRecord
from .features import FeatureSchema, cloud_pca, posture_features, shape_features
from .mapping import CloudView, MapConfig, MapUpdate, PointCloudMap
from .mlp import MLP, ModelFileError, ModelMeta
from .output import DigitVelocityOutput, JointPositionOutput, output_for
from .planning import FingerPlanner, GraspPlan, VelocityRamp
from .tracking import ObjectTracker

__all__ = [
    "GraspPosture", "PointCloudMap", "MapConfig", "MapUpdate", "CloudView",
    "FeatureSchema", "cloud_pca", "posture_features", "shape_features",
    "MLP", "ModelMeta", "ModelFileError", "ObjectTracker", "FingerPlanner", "GraspPlan", "VelocityRamp",
    "JointPositionOutput", "DigitVelocityOutput", "output_for",
    "P2GIController", "StepRecord", "EMGCloseOpen", "Decoders", "load_baseline", "baseline_dir",
    "schemas_for",
]


def baseline_dir() -> Path:
    """The directory of the packaged baseline decoders (``posture.npz/json``, ``shape.npz/json``)."""
    return Path(str(resources.files("handctl.p2gi").joinpath("models")))


def schemas_for(hand: HandDescription | None = None) -> tuple[FeatureSchema, FeatureSchema]:
    """The posture and shape feature schemas a hand produces."""
    h = hand if hand is not None else allegro_p2gi()
    names = tuple(m.name for m in h.mounts)
    return (FeatureSchema.for_hand("posture", names, h.kinematics.joint_names),
            FeatureSchema.for_hand("shape", names, h.kinematics.joint_names))


def load_baseline(directory: str | Path | None = None, hand: HandDescription | None = None) -> Decoders:
    """Load the posture and shape decoders of ``directory`` (the packaged baseline by default).

    :raises ModelFileError: when a file is missing, damaged or made for another hand.
    """
    d = Path(directory) if directory is not None else baseline_dir()
    posture_schema, shape_schema = schemas_for(hand)
    return Decoders(MLP.load(d / "posture", posture_schema), MLP.load(d / "shape", shape_schema))
