"""The paper's numerical evaluation (section III-B) on simulated subjects.

For every subject, modality (NTA, TA) and model: record a session (4 min at 100 Hz ->
6000 samples at 25 Hz, the paper's 5000-7000), run EMG and targets through the 25 Hz /
400 ms chain, subsample the training set sequentially to ``n_train`` samples (750 or
1000), fit the seven SVRs with 10-fold CV grid search, and score the samples *not* in
the training set (normalised with the training statistics) by NMSE per target, as the
paper did. Those test samples interleave with the training ones; the stricter figure
``nmse_holdout`` trains on the first 70 % of the session only and tests on the last 30 %.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ...teleop.metrics import nmse
from ...teleop.model import TARGETS, TeleopModel, sequential_subsample
from ...teleop.pipeline import process_recording
from .teleop_subject import ELECTRODES, Session, record_session

__all__ = ["prepare", "run_model", "ModelResult", "PAPER_TABLE_I"]

#: the paper's Table I: NMSE mean and standard deviation per target, NTA and TA models
PAPER_TABLE_I: dict[str, dict[str, tuple[float, float]]] = {
    "NTA": {"x": (0.1101, 0.0615), "y": (0.0885, 0.0482), "z": (0.0741, 0.0573), "alpha": (0.1817, 0.1644),
            "beta": (0.1130, 0.0961), "gamma": (0.1362, 0.1292), "force": (0.0357, 0.0386)},
    "TA": {"x": (0.0647, 0.0364), "y": (0.0519, 0.0214), "z": (0.0485, 0.0178), "alpha": (0.1330, 0.1081),
           "beta": (0.0593, 0.0242), "gamma": (0.0934, 0.0921), "force": (0.0223, 0.0128)},
}


@dataclass
class ModelResult:
    nmse: dict[str, float]
    nmse_holdout: dict[str, float]
    n_samples: int
    model: TeleopModel


def prepare(session: Session) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times (m,), features (m, 9), targets (m, 7)) at 25 Hz after the 400 ms average."""
    t, x = process_recording(session.t_s, session.emg_v)
    _, y = process_recording(session.t_s, session.targets)
    return t, x, y


def run_model(seed: int, subject: int, session: int, modality: str, n_train: int = 750,
              grid: dict[str, Any] | None = None, duration_s: float = 240.0, holdout: bool = True) -> ModelResult:
    """Record, train and score one model."""
    rec = record_session(seed, subject, session, modality, duration_s)
    _, x, y = prepare(rec)
    idx = sequential_subsample(len(x), n_train)
    test = np.setdiff1d(np.arange(len(x)), idx)
    model = TeleopModel(grid=grid).fit(x[idx], y[idx], features=ELECTRODES)
    scores = nmse(y[test], model.predict(x[test]))
    hold: dict[str, float] = {}
    if holdout:
        cut = int(0.7 * len(x))
        hidx = sequential_subsample(cut, min(n_train, cut))
        hmodel = model.refit(x[hidx], y[hidx])
        hs = nmse(y[cut:], hmodel.predict(x[cut:]))
        hold = {t: float(v) for t, v in zip(TARGETS, hs)}
    return ModelResult({t: float(v) for t, v in zip(TARGETS, scores)}, hold, len(x), model)
