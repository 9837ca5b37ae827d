"""Training the P2GI decoders with scikit-learn (the ``learn`` extra).

Both decoders are scikit-learn multilayer perceptrons with five hidden ReLU layers
(seed 000, section II-D; its Supplementary Note 5 sizes are not in the text we have, so the
sizes here are ours: :data:`POSTURE_LAYERS` and :data:`SHAPE_LAYERS`), trained with Adam
on standardised inputs (and standardised outputs for the regressor). The fitted layers are
copied into a numpy :class:`~handctl.p2gi.mlp.MLP`, so running a decoder needs no
scikit-learn. Training is deterministic for a given ``seed`` and data (single process,
``random_state=seed``).
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import BackendUnavailableError, ConfigError
from .features import FeatureSchema
from .mlp import MLP, ModelMeta

__all__ = ["fit_posture_decoder", "fit_shape_estimator", "data_sha256", "POSTURE_LAYERS", "SHAPE_LAYERS",
           "SHAPE_OUTPUTS"]

#: hidden layers of the posture classifier and of the shape regressor (five each)
POSTURE_LAYERS = (64, 64, 48, 32, 16)
SHAPE_LAYERS = (96, 64, 48, 32, 16)
#: the shape regressor's outputs: object size and the cloud-centre-to-object-centre offset
SHAPE_OUTPUTS = ("size_mm", "offset_x_mm", "offset_y_mm", "offset_z_mm")
F = NDArray[np.float64]


def _sklearn() -> Any:
    try:
        import sklearn.neural_network as nn
    except ImportError as exc:
        raise BackendUnavailableError("training P2GI decoders needs scikit-learn: pip install 'handctl[learn]'") from exc
    return nn


def data_sha256(*arrays: ArrayLike) -> str:
    """SHA-256 of arrays' shapes and little-endian float64 (or string) bytes, in order."""
    h = hashlib.sha256()
    for a in arrays:
        v = np.asarray(a)
        h.update(repr(v.shape).encode())
        h.update(np.ascontiguousarray(v, dtype="<f8" if v.dtype.kind in "fiub" else None).tobytes())
    return h.hexdigest()


def _scaler(x: F) -> tuple[F, F]:
    mean = x.mean(axis=0)
    sd = x.std(axis=0)
    return mean, np.where(sd > 1e-9, sd, 1.0)


def fit_posture_decoder(x: ArrayLike, labels: Sequence[str], schema: FeatureSchema, *, seed: int = 0,
                        classes: Sequence[str] = ("power", "precision", "lateral"),
                        layers: tuple[int, ...] = POSTURE_LAYERS, max_iter: int = 120,
                        extra: dict[str, str | int | float] | None = None) -> MLP:
    """Fit the posture classifier on rows ``x`` (B, schema.size) and posture names.

    :raises ConfigError: when the columns do not match ``schema`` or a class is absent.
    :raises BackendUnavailableError: without scikit-learn.
    """
    nn = _sklearn()
    xa = np.asarray(x, dtype=np.float64)
    y = np.asarray(list(labels))
    if xa.ndim != 2 or xa.shape[1] != schema.size or len(y) != len(xa):
        raise ConfigError(f"posture data: x has shape {xa.shape}, schema {schema.size} columns, {len(y)} labels")
    missing = sorted(set(classes) - set(y.tolist()))
    if missing:
        raise ConfigError(f"posture data has no samples of {missing}: every class needs training data")
    mean, scale = _scaler(xa)
    clf = nn.MLPClassifier(hidden_layer_sizes=layers, activation="relu", solver="adam", alpha=1e-4,
                           batch_size=256, learning_rate_init=1e-3, max_iter=max_iter, shuffle=True,
                           random_state=seed, tol=1e-6, n_iter_no_change=max_iter)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ConvergenceWarning at max_iter: the budget is deliberate
        clf.fit((xa - mean) / scale, y)
    order = [list(clf.classes_).index(c) for c in classes]
    weights = [np.asarray(w) for w in clf.coefs_]
    biases = [np.asarray(b) for b in clf.intercepts_]
    weights[-1] = weights[-1][:, order]
    biases[-1] = biases[-1][order]
    meta = ModelMeta(task="posture", features=schema, hidden_layers=tuple(layers), classes=tuple(classes),
                     x_mean=tuple(mean.tolist()), x_scale=tuple(scale.tolist()), training_seed=seed,
                     n_samples=len(xa), data_sha256=data_sha256(xa, [list(classes).index(v) for v in y.tolist()]),
                     training={"solver": "adam", "max_iter": max_iter, "alpha": 1e-4, **(extra or {})})
    return MLP(weights, biases, meta)


def fit_shape_estimator(x: ArrayLike, targets: ArrayLike, schema: FeatureSchema, *, seed: int = 0,
                        layers: tuple[int, ...] = SHAPE_LAYERS, max_iter: int = 120, alpha: float = 1e-4,
                        extra: dict[str, str | int | float] | None = None) -> MLP:
    """Fit the shape regressor on rows ``x`` and targets (B, 4): size and offset, mm.

    :raises ConfigError: when the shapes do not match.
    :raises BackendUnavailableError: without scikit-learn.
    """
    nn = _sklearn()
    xa = np.asarray(x, dtype=np.float64)
    ya = np.asarray(targets, dtype=np.float64)
    if xa.ndim != 2 or xa.shape[1] != schema.size or ya.shape != (len(xa), len(SHAPE_OUTPUTS)):
        raise ConfigError(f"shape data: x {xa.shape}, y {ya.shape}; expected (B, {schema.size}), (B, 4)")
    mean, scale = _scaler(xa)
    ym, ys = _scaler(ya)
    reg = nn.MLPRegressor(hidden_layer_sizes=layers, activation="relu", solver="adam", alpha=alpha,
                          batch_size=256, learning_rate_init=1e-3, max_iter=max_iter, shuffle=True,
                          random_state=seed, tol=1e-6, n_iter_no_change=max_iter)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reg.fit((xa - mean) / scale, (ya - ym) / ys)
    pred = reg.predict((xa - mean) / scale) * ys + ym
    resid = np.sqrt(np.mean((pred - ya) ** 2, axis=0))
    meta = ModelMeta(task="shape", features=schema, hidden_layers=tuple(layers), outputs=SHAPE_OUTPUTS,
                     x_mean=tuple(mean.tolist()), x_scale=tuple(scale.tolist()), y_mean=tuple(ym.tolist()),
                     y_scale=tuple(ys.tolist()), residual_sd=tuple(float(r) for r in resid), training_seed=seed,
                     n_samples=len(xa), data_sha256=data_sha256(xa, ya),
                     training={"solver": "adam", "max_iter": max_iter, "alpha": alpha, **(extra or {})})
    return MLP([np.asarray(w) for w in reg.coefs_], [np.asarray(b) for b in reg.intercepts_], meta)
