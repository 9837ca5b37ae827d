"""Figures of merit for the decoder."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError

__all__ = ["nmse"]


def nmse(y_true: ArrayLike, y_pred: ArrayLike) -> NDArray[np.float64]:
    """Normalised mean squared error per column: ``mean((y - y_hat)^2) / var(y)``.

    The paper's figure (Table I): the MSE on the test samples divided by the variance of
    the test targets, so 0 is perfect and 1 is no better than predicting their mean.

    :param y_true: (n,) or (n, t) test targets.
    :param y_pred: predictions of the same shape.
    :raises ConfigError: for mismatched shapes, fewer than 2 samples, or a constant target.
    """
    y = np.asarray(y_true, dtype=np.float64)
    p = np.asarray(y_pred, dtype=np.float64)
    if y.shape != p.shape or y.shape[0] < 2:
        raise ConfigError(f"y_true and y_pred must have one shape with >= 2 rows, got {y.shape} and {p.shape}")
    var = y.var(axis=0)
    if np.any(var <= 0):
        raise ConfigError("a test target is constant: its NMSE is undefined")
    return np.asarray(np.mean((y - p) ** 2, axis=0) / var)
