"""Training data for the P2GI decoders from closed-loop simulated trials, and the staged
protocol of seed 000 (section II-E, Supplementary Note 8):

1. **pre-assigned decisions**: the experimenter (simulated subject 0) performs the 16 tasks
   while P2GI follows the task's posture (no decoder yet; the shape comes from the raw
   cloud) -> the *initial* decoders;
2. **closed loop**: the experimenter repeats the tasks with the initial decoders deciding
   (misclassifications and failed grasps included) -> the *baseline* decoders, trained on
   both datasets (this is what ships as package data);
3. **personalisation** (``evaluate --protocol paper``): each subject's first session with
   the baseline is recorded, and their personalised decoders are trained on the baseline's
   data plus their own.

A sample is taken at every controller step whose cloud holds at least one object point (the
posture input), or ``MIN_SHAPE_POINTS`` (the shape input).

The shape regressor's offset target (:data:`OFFSET_LABEL`):

* ``"cloud"`` (the default): the true grasp centre minus the centre of the cloud the
  decoder was given, in the hand frame: literally the "offset between the center of the
  point cloud and the exact center position of the object" that seed 000's estimator
  outputs (section II-D), so cloud centre + estimate is the object centre when the
  estimate is right;
* ``"note7"``: the grasp centre minus the centroid of the half surface facing the sensors
  (Supplementary Note 7), i.e. the same quantity *under the assumption* that the cloud's
  centre is that centroid. On the simulated VL6180X clouds the assumption does not hold:
  the 25-degree cone puts points up to ~20 mm off the surface, the reach covers only part
  of the facing half, and on a cylinder the cloud's height is not the hand's; even an
  exact Note 7 offset added to the cloud centre left the centre 13-20 mm from the truth on
  the power grasps and 45-50 mm on the lateral pinches (seed 11-13 diagnostic,
  ``p2gi_diagnose.py``). The evaluation reports the offset error against both.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ...errors import ConfigError
from ...hands import GraspPosture
from ...p2gi import MLP, Decoders, schemas_for
from ...p2gi.training import fit_posture_decoder, fit_shape_estimator
from ...sim.scene import P2GI_TASKS
from ..common import progress
from .p2gi_sim import TrialResult, run_trial

__all__ = ["Dataset", "collect", "train_staged", "TRAINING_TASKS", "TrainConfig", "fit", "MIN_SHAPE_POINTS",
           "OFFSET_LABEL", "offset_target"]

F = NDArray[np.float64]
MIN_SHAPE_POINTS = 3
TRAINING_TASKS: tuple[tuple[str, GraspPosture], ...] = P2GI_TASKS
EXPERIMENTER = 0
#: which offset the shape regressor learns (see the module docstring): "cloud" or "note7"
OFFSET_LABEL = "cloud"


def offset_target(r: TrialResult, i: int, label: str | None = None) -> F:
    """The offset target (3,) mm of step ``i`` of a trial (hand frame; see the module docstring)."""
    kind = OFFSET_LABEL if label is None else label
    if kind == "note7":
        return np.asarray(r.offset_true_hand_mm[i], dtype=np.float64)
    if kind == "cloud":
        return np.asarray(r.centre_true_hand_mm[i] - r.records[i].cloud_centre_hand_m * 1e3, dtype=np.float64)
    raise ConfigError(f"offset label {kind!r}: expected 'cloud' or 'note7'")


@dataclass
class Dataset:
    """Decoder samples: posture input and label, shape input and target (size, offset mm)."""

    xp: list[F] = field(default_factory=list)
    yp: list[str] = field(default_factory=list)
    xs: list[F] = field(default_factory=list)
    ys: list[F] = field(default_factory=list)

    def add_trial(self, r: TrialResult) -> None:
        for i, rec in enumerate(r.records):
            if rec.n_points >= 1:
                self.xp.append(rec.posture_input)
                self.yp.append(r.posture.value)
            if rec.n_points >= MIN_SHAPE_POINTS:
                self.xs.append(rec.shape_input)
                self.ys.append(np.concatenate([[r.size_true_mm], offset_target(r, i)]))

    def __add__(self, other: Dataset) -> Dataset:
        return Dataset(self.xp + other.xp, self.yp + other.yp, self.xs + other.xs, self.ys + other.ys)

    def arrays(self) -> tuple[F, list[str], F, F]:
        return np.asarray(self.xp), list(self.yp), np.asarray(self.xs), np.asarray(self.ys)


@dataclass(frozen=True)
class TrainConfig:
    """How much the staged protocol records and trains (``quick``: a reduced, documented
    configuration for tests)."""

    stage1_trials: int = 4
    stage2_trials: int = 4
    max_iter: int = 200
    #: stage 1b: trials per task and per *other* posture in which the hand follows a wrong
    #: pre-assigned decision while the experimenter reaches with the task's intent (labels:
    #: the intent); 0 disables it (see :func:`train_staged`)
    wrong_trials: int = 1

    @classmethod
    def quick(cls) -> TrainConfig:
        return cls(stage1_trials=1, stage2_trials=1, max_iter=40, wrong_trials=1)


def collect(tasks: Sequence[tuple[str, GraspPosture]], decoders: Decoders, *, subject: int, trials: Sequence[int],
            seed: int, assigned: bool | str, desc: str = "trials", quiet: bool = False,
            on_trial: Callable[[TrialResult], None] | None = None) -> Dataset:
    """Run ``tasks`` x ``trials`` for one subject and gather every sample.

    ``assigned``: ``True`` the hand follows the task's posture, ``False`` the decoders
    decide, ``"wrong"`` the hand follows each of the two *other* postures in turn (one run
    per trial and wrong posture) while the subject still reaches with the task's intent.
    """
    data = Dataset()
    jobs: list[tuple[str, GraspPosture, int, GraspPosture | None]] = []
    for spec, p in tasks:
        for k in trials:
            if assigned == "wrong":
                jobs += [(spec, p, k, w) for w in GraspPosture if w is not p]
            else:
                jobs.append((spec, p, k, p if assigned else None))
    for spec, p, k, a in progress(jobs, len(jobs), desc, enabled=not quiet):
        r = run_trial(spec, p, decoders, subject=subject, trial=k, seed=seed, assigned=a)
        data.add_trial(r)
        if on_trial is not None:
            on_trial(r)
    return data


def fit(data: Dataset, *, seed: int, max_iter: int, stage: str) -> Decoders:
    """Both decoders on ``data``."""
    ps, ss = schemas_for()
    xp, yp, xs, ys = data.arrays()
    extra: dict[str, str | int | float] = {"stage": stage, "offset_label": OFFSET_LABEL}
    posture = fit_posture_decoder(xp, yp, ps, seed=seed, max_iter=max_iter, extra=extra)
    shape = fit_shape_estimator(xs, ys, ss, seed=seed, max_iter=max_iter, extra=extra)
    return Decoders(posture, shape)


def train_staged(seed: int = 0, config: TrainConfig | None = None, *, quiet: bool = False) -> tuple[Decoders, Dataset]:
    """Stages 1 and 2 of the protocol; returns the baseline decoders and their training data."""
    c = config if config is not None else TrainConfig()
    d1 = collect(TRAINING_TASKS, Decoders(None, None), subject=EXPERIMENTER, trials=range(c.stage1_trials),
                 seed=seed, assigned=True, desc="stage 1 (pre-assigned)", quiet=quiet)
    n1 = c.stage1_trials
    if c.wrong_trials:
        d1 = d1 + collect(TRAINING_TASKS, Decoders(None, None), subject=EXPERIMENTER,
                          trials=range(n1, n1 + c.wrong_trials), seed=seed, assigned="wrong",
                          desc="stage 1b (wrong pre-assigned)", quiet=quiet)
        n1 += c.wrong_trials
    initial = fit(d1, seed=seed, max_iter=c.max_iter, stage="initial")
    d2 = collect(TRAINING_TASKS, initial, subject=EXPERIMENTER,
                 trials=range(n1, n1 + c.stage2_trials), seed=seed, assigned=False,
                 desc="stage 2 (closed loop)", quiet=quiet)
    both = d1 + d2
    return fit(both, seed=seed, max_iter=c.max_iter, stage="baseline"), both


def save_decoders(decoders: Decoders, directory: str | Path) -> dict[str, str]:
    """Write both models; returns their weights hashes."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    out = {}
    for name, model in (("posture", decoders.posture), ("shape", decoders.shape)):
        assert isinstance(model, MLP)
        model.save(d / name)
        out[name] = model.meta.weights_sha256
    return out
