"""The conformance kit itself catches broken backends (it must be able to fail)."""

from typing import Any

import pytest

from handctl.sim import SimWorld
from handctl.sim.emg import SimEMG
from handctl.sim.hand import SimHand
from handctl.testing import check_backend
from handctl.types import DigitMotion


class ClampingHand(SimHand):
    """Silently clamps out-of-range velocities instead of raising."""

    def _check_velocity(self, velocity: float | None) -> float:
        return 297.0 if velocity is None else min(max(float(velocity), 10.0), 297.0)


class OpenOnConstructEMG(SimEMG):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.open()


class UnseededEMG(SimEMG):
    counter = 0

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        UnseededEMG.counter += 1
        self._key += UnseededEMG.counter  # a different stream each time: not reproducible


class EnabledByOpenHand(SimHand):
    def _open(self) -> None:
        super()._open()
        self._is_enabled = True


class MoveWhenDisabledHand(SimHand):
    def move_digit(self, digit: str, motion: DigitMotion, velocity: float | None = None,
                   duration_s: float | None = None) -> None:
        self._move_digit(digit, DigitMotion(motion), velocity or 297.0, duration_s)


@pytest.mark.parametrize(("cls", "message"), [
    (ClampingHand, "CommandRangeError"),
    (OpenOnConstructEMG, "constructors do no I/O"),
    (UnseededEMG, "same seed"),
    (EnabledByOpenHand, "must not be enabled"),
    (MoveWhenDisabledHand, "NotEnabledError"),
])
def test_kit_rejects_broken_backends(cls: type, message: str) -> None:
    with pytest.raises(AssertionError, match=message):
        check_backend(lambda seed: cls(world=SimWorld(seed=seed)))


def test_kit_passes_a_good_backend_and_reports_checks() -> None:
    report = check_backend(lambda seed: SimHand(world=SimWorld(seed=seed)))
    assert len(report.passed) >= 8 and "Hand" in str(report)
