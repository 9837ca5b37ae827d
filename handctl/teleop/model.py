"""Gaussian-kernel support vector regression, one model per target, as in the paper.

Training (:meth:`TeleopModel.fit`, needs scikit-learn: ``handctl[learn]``): the inputs
are normalised per dimension by the training mean and standard deviation (stored with the
model); each target is standardised the same way so one hyper-parameter grid fits
positions in metres, angles in radians and force in newtons alike. For every target a
10-fold cross-validated grid search over ``C``, ``gamma`` and ``epsilon`` picks the
hyper-parameters (folds are contiguous blocks of the time-ordered training set), then one
``sklearn.svm.SVR(kernel="rbf")`` is fitted on the whole training set.

Prediction (:meth:`TeleopModel.predict`) is plain numpy and needs no scikit-learn:
``y = sum_i a_i exp(-gamma |z - s_i|^2) + b`` over the support vectors ``s_i`` with dual
coefficients ``a_i`` and intercept ``b``, then un-standardised. It equals scikit-learn's
``SVR.predict`` to 1e-9 (checked in the tests against the fitted estimators).

Files (:meth:`save` / :meth:`load`): ``<stem>.json`` (schema ``handctl.teleop-model``,
version 1: feature and target names, scalers' length, hyper-parameters, CV scores, the
SHA-256 of the arrays file) and ``<stem>.npz`` (arrays only, read with
``allow_pickle=False``). Nothing in either can run code; a file that does not match its
description raises :class:`~handctl.errors.DataFileError` naming the file and field.
"""

from __future__ import annotations

import hashlib
import io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field

from ..config import VersionedModel
from ..errors import BackendUnavailableError, ConfigError, DataFileError

__all__ = ["TeleopModel", "ModelMetadata", "TargetFit", "sequential_subsample", "DEFAULT_GRID", "GRIDS", "TARGETS"]

F = NDArray[np.float64]
#: the paper's seven targets: wrist position (m), orientation (rad), grasp force (N)
TARGETS = ("x", "y", "z", "alpha", "beta", "gamma", "force")
#: hyper-parameter grids on standardised inputs and targets (9 inputs: gamma ~ 1 / 9).
#: ``full`` is 27 points (minutes per model on a laptop core); ``small`` (the default)
#: 4; ``quick`` one point (the CV then only reports the score).
GRIDS: dict[str, dict[str, tuple[float, ...]]] = {
    "full": {"C": (1.0, 10.0, 100.0), "gamma": (0.03, 0.1, 0.3), "epsilon": (0.03, 0.1, 0.3)},
    "small": {"C": (1.0, 10.0), "gamma": (0.1,), "epsilon": (0.1, 0.2)},
    "quick": {"C": (3.0,), "gamma": (0.1,), "epsilon": (0.1,)},
}
DEFAULT_GRID = GRIDS["small"]


def sequential_subsample(n: int, size: int) -> NDArray[np.int64]:
    """Indices of ``size`` samples spread evenly over a time-ordered set of ``n``.

    The paper "subsampled sequentially the training set" to 750 and later 1000 samples:
    every ``n / size``-th sample, in order (the rest are the test set).

    :raises ConfigError: when ``size`` is not in 1..n.
    """
    if not 1 <= size <= n:
        raise ConfigError(f"cannot subsample {size} of {n} samples; size must be in 1..{n}")
    return np.floor(np.arange(size) * (n / size)).astype(np.int64)


class TargetFit(VersionedModel):
    """What the grid search chose for one target."""

    SCHEMA = "handctl.teleop-target"
    C: float = Field(gt=0)
    gamma: float = Field(gt=0)
    epsilon: float = Field(ge=0)
    cv_mse: float | None = Field(None, description="best mean k-fold MSE on the standardised target (None: not searched)")
    n_support: int = Field(ge=1)


class ModelMetadata(VersionedModel):
    """``<stem>.json``: everything but the arrays."""

    SCHEMA = "handctl.teleop-model"
    SCHEMA_VERSION = 1
    features: list[str] = Field(min_length=1, description="input names, in column order")
    targets: list[str] = Field(min_length=1, description="output names, in column order")
    kernel: str = Field("rbf", pattern="^rbf$")
    fits: list[TargetFit]
    folds: int = Field(ge=2)
    n_train: int = Field(ge=1)
    arrays_sha256: str = Field(pattern="^[0-9a-f]{64}$")
    notes: str = ""


class TeleopModel:
    """Seven (or any number of) Gaussian-kernel SVRs from normalised EMG to targets.

    :param grid: values of ``C``, ``gamma``, ``epsilon`` searched (standardised units).
    :param folds: cross-validation folds (the paper's 10).
    """

    def __init__(self, *, grid: Mapping[str, Sequence[float]] | None = None, folds: int = 10) -> None:
        self.grid = {k: tuple(float(v) for v in vs) for k, vs in (grid or DEFAULT_GRID).items()}
        self.folds = folds

    # -- training ------------------------------------------------------------------------
    def fit(self, X: ArrayLike, Y: ArrayLike, *, features: Sequence[str] | None = None,
            targets: Sequence[str] = TARGETS) -> TeleopModel:
        """Grid-search and fit one SVR per column of ``Y``; returns ``self``.

        :param X: (n, d) EMG features (after the 25 Hz / 400 ms chain), any units.
        :param Y: (n, t) targets.
        :raises BackendUnavailableError: without scikit-learn (``pip install 'handctl[learn]'``).
        :raises ConfigError: for inconsistent shapes or too few samples for the folds.
        """
        try:
            from sklearn.model_selection import GridSearchCV, KFold
            from sklearn.svm import SVR
        except ImportError as exc:
            raise BackendUnavailableError("training needs scikit-learn: pip install 'handctl[learn]'",
                                          extra="learn", name="sklearn") from exc
        x, y = self._check_xy(X, Y, targets)
        self.features_ = list(features) if features is not None else [f"emg{i}" for i in range(x.shape[1])]
        self.targets_ = list(targets)
        z, ys = self._standardise(x, y)
        cv = KFold(n_splits=self.folds, shuffle=False)
        estimators, fits = [], []
        for j in range(y.shape[1]):
            search = GridSearchCV(SVR(kernel="rbf"), {k: list(v) for k, v in self.grid.items()},
                                  cv=cv, scoring="neg_mean_squared_error", n_jobs=1)
            search.fit(z, ys[:, j])
            est = search.best_estimator_
            estimators.append(est)
            fits.append(TargetFit(C=float(est.C), gamma=float(est.gamma), epsilon=float(est.epsilon),
                                  cv_mse=float(-search.best_score_), n_support=int(est.support_vectors_.shape[0])))
        self._adopt(estimators, fits, x.shape[0])
        return self

    def refit(self, X: ArrayLike, Y: ArrayLike) -> TeleopModel:
        """A new model on other data with this model's chosen hyper-parameters (no search).

        :raises ConfigError: before :meth:`fit`/:meth:`load`, or for inconsistent shapes.
        :raises BackendUnavailableError: without scikit-learn.
        """
        try:
            from sklearn.svm import SVR
        except ImportError as exc:
            raise BackendUnavailableError("training needs scikit-learn: pip install 'handctl[learn]'",
                                          extra="learn", name="sklearn") from exc
        if not hasattr(self, "fits_"):
            raise ConfigError("refit() needs a fitted or loaded model")
        x, y = self._check_xy(X, Y, self.targets_)
        other = TeleopModel(grid=self.grid, folds=self.folds)
        other.features_, other.targets_ = list(self.features_), list(self.targets_)
        z, ys = other._standardise(x, y)
        estimators, fits = [], []
        for j, f in enumerate(self.fits_):
            est = SVR(kernel="rbf", C=f.C, gamma=f.gamma, epsilon=f.epsilon).fit(z, ys[:, j])
            estimators.append(est)
            fits.append(TargetFit(C=f.C, gamma=f.gamma, epsilon=f.epsilon, cv_mse=None,
                                  n_support=int(est.support_vectors_.shape[0])))
        other._adopt(estimators, fits, x.shape[0])
        return other

    def _check_xy(self, X: ArrayLike, Y: ArrayLike, targets: Sequence[str]) -> tuple[F, F]:
        x = np.asarray(X, dtype=np.float64)
        y = np.asarray(Y, dtype=np.float64)
        if x.ndim != 2 or y.ndim != 2 or x.shape[0] != y.shape[0] or y.shape[1] != len(targets):
            raise ConfigError(f"X must be (n, d) and Y (n, {len(targets)}) with one n, got {x.shape} and {y.shape}")
        if x.shape[0] < 2 * self.folds or not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise ConfigError(f"need at least {2 * self.folds} finite samples for {self.folds}-fold CV, got {x.shape[0]}")
        return x, y

    def _standardise(self, x: F, y: F) -> tuple[F, F]:
        self.x_mean_, self.x_std_ = x.mean(axis=0), _safe_std(x)
        self.y_mean_, self.y_std_ = y.mean(axis=0), _safe_std(y)
        return (x - self.x_mean_) / self.x_std_, (y - self.y_mean_) / self.y_std_

    def _adopt(self, estimators: list[Any], fits: list[TargetFit], n_train: int) -> None:
        self.estimators_ = estimators
        self.fits_ = fits
        self._set_arrays([np.array(e.support_vectors_, dtype=np.float64) for e in estimators],
                         [np.array(e.dual_coef_[0], dtype=np.float64) for e in estimators],
                         np.array([float(e.intercept_[0]) for e in estimators]),
                         np.array([f.gamma for f in fits]))
        self.n_train_ = int(n_train)

    def _set_arrays(self, sv: list[F], dual: list[F], intercept: F, gamma: F) -> None:
        self.support_vectors_ = sv
        self.dual_coef_ = dual
        self.intercept_ = intercept
        self.gamma_ = gamma
        self._sv_sq = [np.einsum("ij,ij->i", s, s) for s in sv]

    # -- prediction ----------------------------------------------------------------------
    def predict(self, X: ArrayLike) -> F:
        """(n, t) targets for (n, d) raw features (normalised here with the training statistics).

        :raises ConfigError: when the feature count differs from the model's.
        """
        x = np.atleast_2d(np.asarray(X, dtype=np.float64))
        if x.shape[1] != len(self.x_mean_):
            raise ConfigError(f"model expects {len(self.x_mean_)} features ({self.features_}), got {x.shape[1]}")
        z = (x - self.x_mean_) / self.x_std_
        zz = np.einsum("ij,ij->i", z, z)
        out = np.empty((x.shape[0], len(self.dual_coef_)))
        for j, (sv, a, b, g, svsq) in enumerate(zip(self.support_vectors_, self.dual_coef_, self.intercept_,
                                                  self.gamma_, self._sv_sq)):
            d2 = zz[:, None] + svsq[None, :] - 2.0 * (z @ sv.T)
            out[:, j] = np.exp(-g * d2) @ a + b
        return out * self.y_std_ + self.y_mean_

    def predict_sklearn(self, X: ArrayLike) -> F:
        """The same prediction through the fitted scikit-learn estimators (reference; after
        :meth:`fit` only, not for loaded models)."""
        x = np.atleast_2d(np.asarray(X, dtype=np.float64))
        z = (x - self.x_mean_) / self.x_std_
        return np.column_stack([e.predict(z) for e in self.estimators_]) * self.y_std_ + self.y_mean_

    # -- files -----------------------------------------------------------------------------
    def _arrays(self) -> dict[str, F]:
        arrays = {"x_mean": self.x_mean_, "x_std": self.x_std_, "y_mean": self.y_mean_, "y_std": self.y_std_,
                  "intercept": self.intercept_, "gamma": self.gamma_}
        for j in range(len(self.dual_coef_)):
            arrays[f"support_vectors_{j}"] = self.support_vectors_[j]
            arrays[f"dual_coef_{j}"] = self.dual_coef_[j]
        return arrays

    def save(self, stem: str | os.PathLike[str]) -> tuple[Path, Path]:
        """Write ``<stem>.npz`` and ``<stem>.json``; returns both paths.

        :raises DataFileError: when a file cannot be written.
        """
        base = Path(stem)
        npz_path, json_path = base.with_name(base.name + ".npz"), base.with_name(base.name + ".json")
        buf = io.BytesIO()
        np.savez(buf, **self._arrays())  # type: ignore[arg-type]
        data = buf.getvalue()
        try:
            tmp = npz_path.with_name(npz_path.name + ".tmp")
            tmp.write_bytes(data)
            os.replace(tmp, npz_path)
        except OSError as exc:
            raise DataFileError(f"{npz_path}: cannot write ({exc.strerror or exc})") from exc
        ModelMetadata(features=self.features_, targets=self.targets_, kernel="rbf", fits=self.fits_, folds=self.folds,
                      n_train=self.n_train_, arrays_sha256=hashlib.sha256(data).hexdigest()).save(json_path)
        return npz_path, json_path

    @classmethod
    def load(cls, stem: str | os.PathLike[str]) -> TeleopModel:
        """Read a model written by :meth:`save` (``stem`` with or without a suffix).

        :raises DataFileError: missing or unreadable files, a wrong schema or version, an
            arrays file that is not the one the metadata describes, or arrays of the wrong
            shape or with non-finite values; the message names the file and the field.
        """
        base = Path(stem)
        if base.suffix in (".json", ".npz"):
            base = base.with_suffix("")
        json_path, npz_path = base.with_name(base.name + ".json"), base.with_name(base.name + ".npz")
        meta = ModelMetadata.load(json_path)
        try:
            data = npz_path.read_bytes()
        except OSError as exc:
            raise DataFileError(f"{npz_path}: cannot read ({exc.strerror or exc})") from exc
        if hashlib.sha256(data).hexdigest() != meta.arrays_sha256:
            raise DataFileError(f"{npz_path}: its SHA-256 differs from arrays_sha256 in {json_path.name}; "
                                f"the two files do not belong together")
        try:
            with np.load(io.BytesIO(data), allow_pickle=False) as z:
                arrays = {k: np.array(z[k], dtype=np.float64) for k in z.files}
        except (ValueError, OSError) as exc:
            raise DataFileError(f"{npz_path}: not a readable pickle-free .npz ({exc})") from exc
        d, t = len(meta.features), len(meta.targets)
        if len(meta.fits) != t:
            raise DataFileError(f"{json_path}: fits has {len(meta.fits)} entries for {t} targets")

        def get(name: str, shape: tuple[int | None, ...]) -> F:
            if name not in arrays:
                raise DataFileError(f"{npz_path}: array {name!r} is missing")
            a = arrays[name]
            if a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape)):
                raise DataFileError(f"{npz_path}: array {name!r} has shape {a.shape}, expected {shape}")
            if not np.all(np.isfinite(a)):
                raise DataFileError(f"{npz_path}: array {name!r} holds non-finite values")
            return a

        model = cls(folds=meta.folds)
        model.features_, model.targets_, model.fits_, model.n_train_ = meta.features, meta.targets, meta.fits, meta.n_train
        model.x_mean_, model.x_std_ = get("x_mean", (d,)), get("x_std", (d,))
        model.y_mean_, model.y_std_ = get("y_mean", (t,)), get("y_std", (t,))
        if np.any(model.x_std_ <= 0) or np.any(model.y_std_ <= 0):
            raise DataFileError(f"{npz_path}: x_std and y_std must be positive")
        gamma = get("gamma", (t,))
        if np.any(gamma <= 0) or not np.allclose(gamma, [f.gamma for f in meta.fits], rtol=0, atol=0):
            raise DataFileError(f"{npz_path}: gamma must be positive and equal the fits' gamma in {json_path.name}")
        sv = [get(f"support_vectors_{j}", (None, d)) for j in range(t)]
        dual = [get(f"dual_coef_{j}", (sv[j].shape[0],)) for j in range(t)]
        model._set_arrays(sv, dual, get("intercept", (t,)), gamma)
        model.estimators_ = []
        return model


def _safe_std(a: F) -> F:
    s = a.std(axis=0)
    return np.where(s > 0, s, 1.0)
