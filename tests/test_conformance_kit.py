"""The conformance kit itself catches broken backends (it must be able to fail)."""

import dataclasses
from typing import Any

import numpy as np
import pytest

from handctl.sim import SimWorld
from handctl.sim.fakes.allegro import SimAllegroHand
from handctl.sim.fakes.base import CounterStreams
from handctl.sim.fakes.camera import SimCamera
from handctl.sim.fakes.emg import SimEMG
from handctl.sim.fakes.fsr import SimFSRBand
from handctl.sim.fakes.glove import SimSEMGlove
from handctl.sim.fakes.hand import SimHand
from handctl.testing import check_backend
from handctl.types import DigitMotion, HandState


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
        self._noise = CounterStreams(self._key)


class EnabledByOpenHand(SimHand):
    def _open(self) -> None:
        super()._open()
        self._is_enabled = True


class MoveWhenDisabledHand(SimHand):
    def move_digit(self, digit: str, motion: DigitMotion, velocity: float | None = None,
                   duration_s: float | None = None) -> None:
        self._require_open()
        self._move_digit(digit, DigitMotion(motion), velocity or 297.0, duration_s)


class MoveWhenClosedHand(SimHand):
    """Checks enable state but not open state: a command on a closed hand goes nowhere silently."""

    def move_digit(self, digit: str, motion: DigitMotion, velocity: float | None = None,
                   duration_s: float | None = None) -> None:
        if self.is_open:
            super().move_digit(digit, motion, velocity, duration_s)


class StaysEnabledOnCloseHand(SimHand):
    """close() forgets to disable: the hand is still marked commandable after the script ends."""

    def close(self) -> None:
        enabled = self._is_enabled
        super().close()
        self._is_enabled = enabled


class ReportsEnabledHand(SimHand):
    """HandState.enabled is stuck at True."""

    def _read(self, timeout: float | None) -> HandState:
        state = super()._read(timeout)
        return dataclasses.replace(state, enabled=True)


class LowerClampingAllegro(SimAllegroHand):
    """Checks only the upper joint limit; a target below the lower limit is clamped silently."""

    def set_joint_positions(self, positions_rad: Any) -> None:
        q = np.asarray(positions_rad, dtype=np.float64)
        lows = np.array([self.info.limits[j][0] for j in self.info.joints])
        super().set_joint_positions(np.maximum(q, lows) if q.shape == lows.shape else q)


class LowerClampingGlove(SimSEMGlove):
    """A negative assist level is clamped to the minimum instead of refused."""

    def set_assist_level(self, level: float) -> None:
        super().set_assist_level(max(float(level), self.info.limit("assist_level")[0]))


class LowerClampingFSR(SimFSRBand):
    """A negative excitation is taken as its magnitude instead of refused."""

    def set_excitation(self, band: str, volts: float) -> None:
        super().set_excitation(band, abs(float(volts)))


class StalePollEMG(SimEMG):
    """poll() hands back the first chunk it ever read instead of the next one."""

    _first: Any = None

    def _read(self, timeout: float | None) -> Any:
        chunk = super()._read(timeout)
        self._first = chunk if self._first is None else self._first
        return chunk

    def _poll(self) -> Any:
        return self._first


class PollWhenClosedEMG(SimEMG):
    """poll() skips the open check: a closed device answers None instead of NotOpenError."""

    def poll(self) -> Any:
        return self._poll() if self.is_open else None


@pytest.mark.parametrize(("cls", "message"), [
    (StalePollEMG, "poll\\(\\) returned a frame older"),
    (PollWhenClosedEMG, "poll\\(\\) after close"),
    (ClampingHand, "CommandRangeError"),
    (OpenOnConstructEMG, "constructors do no I/O"),
    (UnseededEMG, "same seed"),
    (EnabledByOpenHand, "must not be enabled"),
    (MoveWhenDisabledHand, "NotEnabledError"),
    (MoveWhenClosedHand, "before open"),
    (StaysEnabledOnCloseHand, "must disable it"),
    (ReportsEnabledHand, "enabled must be False after disable"),
    (LowerClampingAllegro, "below its limit"),
    (LowerClampingGlove, "below the minimum"),
    (LowerClampingFSR, "below the limit"),
])
def test_kit_rejects_broken_backends(cls: type, message: str) -> None:
    with pytest.raises(AssertionError, match=message):
        check_backend(lambda seed: cls(world=SimWorld(seed=seed)))


def test_kit_passes_a_good_backend_and_reports_checks() -> None:
    report = check_backend(lambda seed: SimHand(world=SimWorld(seed=seed)))
    assert len(report.passed) >= 8 and "Hand" in str(report)


class StuckClockEMG(SimEMG):
    """Stamps every chunk with the time the device was opened."""

    def _read(self, timeout: float | None) -> Any:
        chunk = super()._read(timeout)
        return dataclasses.replace(chunk, timestamp=self._t0)


def test_kit_rejects_a_sensor_whose_timestamps_do_not_advance() -> None:
    with pytest.raises(AssertionError, match="timestamps must increase while the clock runs"):
        check_backend(lambda seed: StuckClockEMG(world=SimWorld(seed=seed)))


class CroppingCamera(SimCamera):
    """Announces its configured size but delivers half-width frames."""

    def _frame(self, k: int, t: float) -> Any:
        frame = super()._frame(k, t)
        return dataclasses.replace(frame, image=frame.image[:, : frame.image.shape[1] // 2])


def test_kit_rejects_a_camera_whose_frames_do_not_match_its_size() -> None:
    with pytest.raises(AssertionError, match="info.extra says"):
        check_backend(lambda seed: CroppingCamera(world=SimWorld(seed=seed), width=32, height=24))
