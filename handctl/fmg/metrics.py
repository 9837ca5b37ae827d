"""Classification figures of the SEM Glove paper (section 3.6, Eq. 13-16), one class against the rest.

For class ``c``: TP = predicted c and truly c, FP = predicted c but not c, FN = truly c but
predicted otherwise, TN = neither. Then precision = TP / (TP + FP) (Eq. 13), recall =
TP / (TP + FN) (Eq. 14), F1 = 2 P R / (P + R) (Eq. 15) and accuracy = (TP + TN) / all
(Eq. 16). A ratio with a zero denominator is ``nan`` (e.g. precision of a class never
predicted), never silently 0 or 1; F1 is computed as ``2 TP / (2 TP + FP + FN)``, the same
value where P and R exist and 0 for a class that occurs but is never hit.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ConfigError

__all__ = ["confusion", "class_scores", "scores"]


def confusion(truth: ArrayLike, predicted: ArrayLike, n_classes: int) -> np.ndarray:
    """(n_classes, n_classes) counts, rows = truth, columns = prediction.

    :raises ConfigError: different lengths or a code outside ``0..n_classes-1``.
    """
    t, p = np.asarray(truth, dtype=np.int64), np.asarray(predicted, dtype=np.int64)
    if t.shape != p.shape or t.ndim != 1:
        raise ConfigError(f"truth and predicted must be 1-D of one length, got {t.shape} and {p.shape}")
    for name, a in (("truth", t), ("predicted", p)):
        if a.size and (a.min() < 0 or a.max() >= n_classes):
            raise ConfigError(f"{name} has codes outside 0..{n_classes - 1}")
    return np.bincount(t * n_classes + p, minlength=n_classes * n_classes).reshape(n_classes, n_classes)


def _ratio(num: float, den: float) -> float:
    return float(num / den) if den > 0 else float("nan")


def class_scores(cm: np.ndarray, c: int) -> dict[str, float]:
    """Precision, recall, F1, accuracy (0..1) and the counts of class ``c`` from a confusion matrix."""
    tp = float(cm[c, c])
    fp = float(cm[:, c].sum() - tp)
    fn = float(cm[c, :].sum() - tp)
    tn = float(cm.sum() - tp - fp - fn)
    precision, recall = _ratio(tp, tp + fp), _ratio(tp, tp + fn)
    # Eq. 15 rewritten as 2 TP / (2 TP + FP + FN): equal wherever P and R exist, and 0 (not
    # undefined) for a class that occurs but is never predicted correctly.
    f1 = _ratio(2 * tp, 2 * tp + fp + fn)
    return {"precision": precision, "recall": recall, "f1": f1, "accuracy": _ratio(tp + tn, tp + tn + fp + fn),
            "support": tp + fn, "tp": tp, "fp": fp, "fn": fn, "tn": tn}


def scores(truth: ArrayLike, predicted: ArrayLike, labels: Sequence[str]) -> dict[str, Any]:
    """Per-class figures plus their means and the overall fraction of correct windows.

    ``accuracy`` is the mean of the per-class one-vs-rest accuracies (how the paper's
    Table 2 reports it); ``overall_accuracy`` is the plain fraction of correct windows.
    A wrong window is an error in two one-vs-rest problems, so for ``K`` classes
    ``accuracy = 1 - 2 * (1 - overall_accuracy) / K`` (with 4 classes, ``1 - error / 2``).
    """
    cm = confusion(truth, predicted, len(labels))
    per = {name: class_scores(cm, i) for i, name in enumerate(labels)}
    mean = {m: float(np.nanmean([per[n][m] for n in labels])) for m in ("precision", "recall", "f1", "accuracy")}
    total = cm.sum()
    return {"per_class": per, "macro": mean, "accuracy": mean["accuracy"],
            "overall_accuracy": _ratio(float(np.trace(cm)), float(total)), "confusion": cm.tolist(), "windows": int(total)}
