"""The evaluation's summary follows the paper's Table 2: per subject the mean over the four
classes of the one-vs-rest figures, then the mean over subjects."""

import numpy as np
import pytest

from handctl.cli.fmg import _summary
from handctl.fmg.classifier import LABELS
from handctl.fmg.metrics import scores


def test_identification_accuracy_is_the_mean_over_subjects_of_the_class_mean() -> None:
    # Two subjects with hand-counted windows (4 classes). Subject 1: 10 windows, one open
    # window called rest. Subject 2: 8 windows, two rest windows called grasp.
    s1 = scores([0, 0, 0, 0, 1, 1, 2, 2, 3, 3], [0, 0, 0, 0, 1, 0, 2, 2, 3, 3], LABELS)
    s2 = scores([0, 0, 0, 0, 1, 2, 3, 3], [0, 0, 3, 3, 1, 2, 3, 3], LABELS)
    # one-vs-rest accuracies by hand: subject 1 rest 9/10, open 9/10, close 1, grasp 1
    # -> 0.95; subject 2 rest 6/8, open 1, close 1, grasp 6/8 -> 0.875
    assert s1["accuracy"] == pytest.approx(0.95) and s2["accuracy"] == pytest.approx(0.875)
    summary = _summary([s1, s2], LABELS)
    assert summary["accuracy"] == pytest.approx((0.95 + 0.875) / 2)
    # the multi-class figure is averaged over subjects too (0.9 and 0.75), not pooled over windows (15/18)
    assert summary["overall_accuracy"] == pytest.approx((0.9 + 0.75) / 2)
    assert summary["overall_accuracy"] != pytest.approx(15 / 18)
    # per class, the subjects' figures are averaged (Figure 12): rest recall 4/4 and 2/4 -> 0.75
    assert summary["per_class"]["rest"]["recall"] == pytest.approx(0.75)
    assert np.isfinite(summary["macro"]["f1"])
