"""The simulated subject: deterministic per seed, the paper's rates and sizes, TA sampling
concentrated around the objects, and the electrodes shifting between sessions."""

from __future__ import annotations

import numpy as np

from handctl.cli.experiments.teleop_eval import prepare
from handctl.cli.experiments.teleop_subject import OBJECTS_HUMAN_M, record_session


def test_same_seed_same_session_bit_for_bit() -> None:
    a, b = record_session(3, 1, 0, "TA", 30.0), record_session(3, 1, 0, "TA", 30.0)
    assert np.array_equal(a.emg_v, b.emg_v) and np.array_equal(a.targets, b.targets)
    assert not np.array_equal(a.emg_v, record_session(4, 1, 0, "TA", 30.0).emg_v)


def test_session_has_the_papers_shape() -> None:
    s = record_session(0, 0, 0, "NTA")
    assert s.emg_v.shape == (24000, 9) and np.all(s.emg_v >= 0)  # 4 min, 100 Hz, rectified envelopes
    _, x, y = prepare(s)
    assert 5000 <= len(x) <= 7000  # the paper's 5000-7000 samples at 25 Hz
    speed = np.linalg.norm(np.diff(s.pose[:, :3], axis=0), axis=1) * 100.0
    assert speed.max() <= 0.5  # "topping a maximum of about 0.5 m/s"


def test_task_oriented_sampling_concentrates_around_the_objects() -> None:
    def near(s: object) -> float:
        p = s.pose[:, :3]  # type: ignore[attr-defined]
        d = np.min([np.linalg.norm(p - o, axis=1) for o in OBJECTS_HUMAN_M.values()], axis=0)
        return float(np.mean(d < 0.08))

    assert near(record_session(0, 0, 1, "TA")) > 2 * near(record_session(0, 0, 0, "NTA"))


def test_electrodes_shift_between_sessions() -> None:
    # the same EMG-generating posture in two sessions gives different electrode signals
    a, b = record_session(0, 0, 0, "NTA", 20.0), record_session(0, 0, 1, "NTA", 20.0)
    ratio_a = a.emg_v[:200].mean(axis=0) / a.emg_v[:200].mean()
    ratio_b = b.emg_v[:200].mean(axis=0) / b.emg_v[:200].mean()
    assert np.max(np.abs(ratio_a - ratio_b)) > 0.05
