"""Force myography (FMG): the SEM Glove paper's motion classifier and grasp assistance.

* :mod:`~handctl.fmg.calibration`: excitation (Vin) calibration of FSR bands, resolution (Eq. 2).
* :mod:`~handctl.fmg.features`: RMS over 150 ms windows every 100 ms and its slope (Eq. 3),
  streaming and batch with identical results.
* :mod:`~handctl.fmg.classifier`: rest thresholds (Eq. 4-6) and the four rules (Eq. 7-10).
* :mod:`~handctl.fmg.assistance`: proportional grasp assistance (Eq. 11-12) of any
  assist-force :class:`~handctl.interfaces.Hand`.
* :mod:`~handctl.fmg.metrics`: precision, recall, F1, accuracy (Eq. 13-16).
* :mod:`~handctl.fmg.session`: the cued protocol end to end.

Depends only on :mod:`handctl.interfaces` and plain data, never on a driver or a fake.
"""

from .assistance import AssistStep, GraspAssistant
from .calibration import BandCalibration, FMGCalibration, calibrate_band, record, resolution
from .classifier import LABELS, DecisionState, ThresholdClassifier
from .features import FeatureBlock, FeatureStream, WindowSpec, extract
from .metrics import class_scores, confusion, scores
from .session import CueTiming, FMGSession, SessionLog, calibration_cues

__all__ = [
    "AssistStep", "GraspAssistant", "BandCalibration", "FMGCalibration", "calibrate_band", "record", "resolution",
    "LABELS", "DecisionState", "ThresholdClassifier", "FeatureBlock", "FeatureStream", "WindowSpec", "extract",
    "class_scores", "confusion", "scores", "CueTiming", "FMGSession", "SessionLog", "calibration_cues",
]
