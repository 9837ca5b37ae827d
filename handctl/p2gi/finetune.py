"""Personalising a decoder: fine-tuning its weights on one user's data, in numpy.

Seed 000 personalises by retraining on each subject's closed-loop data. Here the baseline
network is the starting point and a few epochs of Adam (cross-entropy for the posture
classifier, squared error for the shape regressor, L2 ``alpha`` as scikit-learn uses)
adapt it to the user's samples, keeping the baseline's input and output scalers (so the
feature schema and units are unchanged). No scikit-learn is needed; the shuffling comes
from a seeded ``numpy.random.Generator``, so the result is fixed by ``seed``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError
from .mlp import MLP, ModelMeta
from .training import data_sha256

__all__ = ["fine_tune"]

F = NDArray[np.float64]


def fine_tune(model: MLP, x: ArrayLike, y: ArrayLike | Sequence[str], *, seed: int = 0, epochs: int = 30,
              learning_rate: float = 5e-4, batch_size: int = 128, alpha: float = 1e-4) -> MLP:
    """A copy of ``model`` trained further on ``x`` and ``y`` (class names or targets).

    :raises ConfigError: when the data do not fit the model.
    """
    meta = model.meta
    xa = np.asarray(x, dtype=np.float64)
    if xa.ndim != 2 or xa.shape[1] != meta.features.size or len(xa) == 0:
        raise ConfigError(f"fine-tuning data has shape {xa.shape}; the model takes (B, {meta.features.size})")
    xs = (xa - np.asarray(meta.x_mean)) / np.asarray(meta.x_scale)
    if meta.task == "posture":
        idx = np.array([meta.classes.index(str(v)) for v in list(y)])  # type: ignore[arg-type]
        target = np.eye(len(meta.classes))[idx]
    else:
        ya = np.asarray(y, dtype=np.float64)
        if ya.shape != (len(xa), len(meta.outputs)):
            raise ConfigError(f"fine-tuning targets have shape {ya.shape}, expected ({len(xa)}, {len(meta.outputs)})")
        target = (ya - np.asarray(meta.y_mean)) / np.asarray(meta.y_scale)
    ws = [w.copy() for w in model.weights]
    bs = [b.copy() for b in model.biases]
    params = ws + bs
    m1 = [np.zeros_like(p) for p in params]
    m2 = [np.zeros_like(p) for p in params]
    beta1, beta2, eps = 0.9, 0.999, 1e-8
    rng = np.random.default_rng(seed)
    step = 0
    n_layers = len(ws)
    for _ in range(epochs):
        order = rng.permutation(len(xs))
        for start in range(0, len(xs), batch_size):
            sel = order[start:start + batch_size]
            h = [xs[sel]]
            for i in range(n_layers):
                z = h[-1] @ ws[i] + bs[i]
                h.append(np.maximum(z, 0.0) if i < n_layers - 1 else z)
            out = h[-1]
            if meta.task == "posture":
                e = np.exp(out - out.max(axis=1, keepdims=True))
                grad = (e / e.sum(axis=1, keepdims=True) - target[sel]) / len(sel)
            else:
                grad = (out - target[sel]) / len(sel)
            gw: list[F] = [np.empty(0)] * n_layers
            gb: list[F] = [np.empty(0)] * n_layers
            for i in range(n_layers - 1, -1, -1):
                gw[i] = h[i].T @ grad + alpha * ws[i] / len(sel)
                gb[i] = grad.sum(axis=0)
                if i > 0:
                    grad = (grad @ ws[i].T) * (h[i] > 0)
            step += 1
            for j, (p, g) in enumerate(zip(params, gw + gb, strict=True)):
                m1[j] = beta1 * m1[j] + (1 - beta1) * g
                m2[j] = beta2 * m2[j] + (1 - beta2) * g * g
                mh = m1[j] / (1 - beta1 ** step)
                vh = m2[j] / (1 - beta2 ** step)
                p -= learning_rate * mh / (np.sqrt(vh) + eps)
    training = dict(meta.training)
    training.update({"fine_tuned_epochs": epochs, "fine_tuned_samples": len(xa), "fine_tune_seed": seed})
    new_meta = ModelMeta.model_validate({**meta.model_dump(), "training": training, "weights_sha256": "",
                                         "data_sha256": data_sha256(xa)})
    return MLP(ws, bs, new_meta)
