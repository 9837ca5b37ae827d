"""Safety corners of the Robo-Limb driver found in review: stops that fail, lost digits
driven by a sequence, a delayed sequence command overtaken by a stop."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from handctl.errors import SafetyFaultError
from handctl.types import DigitMotion, FaultKind

from .conftest import Rig


def test_a_timed_stop_that_fails_to_send_is_retried(rig: Rig) -> None:
    rig.hand.move_digit("index", DigitMotion.CLOSE, 297, duration_s=0.2)
    rig.run(0.19)
    rig.bus.fail_sends = rig.hand.config.send_retries + 1  # the timed stop's every attempt fails
    rig.run(0.1)  # the control loop is alive and keeps heartbeating
    assert FaultKind.BUS_ERROR in {f.kind for f in rig.hand.read().faults}
    assert rig.firmware.digits["index"].motion == DigitMotion.STOP  # retried once the bus took frames again
    assert rig.firmware.closure("index") < 0.35


def test_a_stall_stop_that_fails_to_send_is_retried(rig: Rig) -> None:
    rig.firmware.set_obstacle("ring", 0.3)
    rig.hand.move_digit("ring", DigitMotion.CLOSE, 297)
    rig.bus.fail_sends = 10**6  # from now on nothing gets through...
    rig.run(0.6)
    assert rig.hand.stalled() == {"ring": DigitMotion.CLOSE}
    rig.bus.fail_sends = 0  # ...until the adapter recovers
    rig.run(0.05)
    assert rig.firmware.digits["ring"].motion == DigitMotion.STOP


def test_close_all_refuses_a_digit_whose_feedback_is_lost(rig: Rig) -> None:
    rig.firmware.faults.mute_digits.add("middle")
    rig.run(0.2)
    assert rig.hand.read().status[2] == 255
    with pytest.raises(SafetyFaultError, match="middle"):
        rig.hand.close_all()
    rig.run(0.05)
    assert all(rig.firmware.digits[d].motion == DigitMotion.STOP for d in rig.firmware.digits)
    with pytest.raises(SafetyFaultError, match="middle"):
        rig.hand.open_all()


class _LateScheduler:
    """Wraps the driver's scheduler so a caller's action lands between the moment a timer
    is picked to run and its body: what a real timer thread allows when another thread calls
    ``stop()`` just as the timer comes due."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.between: Callable[[], None] | None = None

    def call_at(self, when: float, callback: Callable[[], None]) -> Any:
        def picked() -> None:
            hook, self.between = self.between, None
            if hook is not None and callback.__name__ == "fire":
                hook()
            elif hook is not None:
                self.between = hook
            callback()

        return self.inner.call_at(when, picked)

    def close(self) -> None:
        self.inner.close()


def test_a_delayed_sequence_command_picked_as_stop_arrives_does_not_restart_the_digit(rig: Rig) -> None:
    late = _LateScheduler(rig.hand._scheduler)
    rig.hand._scheduler = late
    rig.hand.close_all()  # the thumb closes after the rotator delay, from a timer
    rig.run(0.05)
    late.between = rig.hand.stop  # the user stops the hand just as that timer comes due
    rig.run(rig.hand.config.rotator_delay_s + 0.1)
    assert all(rig.firmware.digits[d].motion == DigitMotion.STOP for d in rig.firmware.digits)
    assert rig.firmware.closure("thumb") == 0.0


def test_a_dead_adapter_is_retried_once_per_feedback_period_not_per_service_tick(rig: Rig) -> None:
    rig.hand.move_digit("index", DigitMotion.CLOSE, 297, duration_s=0.1)
    rig.bus.fail_sends = 10**6
    rig.run(0.3)  # the timed stop fails at 0.1 s; 0.2 s of retries follow
    errors = [f for f in rig.hand.read().faults if f.kind == FaultKind.BUS_ERROR]
    assert 5 <= len(errors) <= 0.2 / 0.02 + 2  # retried, at the 20 ms pace, not 200 times a second
    rig.bus.fail_sends = 0
    rig.run(0.05)
    assert rig.firmware.digits["index"].motion == DigitMotion.STOP


def test_a_quick_grip_is_refused_while_a_digit_is_lost(rig: Rig) -> None:
    from handctl.drivers.robolimb import codec

    rig.firmware.faults.mute_digits.add("ring")
    rig.run(0.2)
    with pytest.raises(SafetyFaultError, match="ring"):
        rig.hand.quick_grip(codec.QuickGrip.LATERAL)  # the lateral grip closes the ring
    rig.run(0.1)
    assert rig.firmware.grip == codec.QuickGrip.NORMAL
    assert all(rig.firmware.digits[d].motion == DigitMotion.STOP for d in rig.firmware.digits)
    rig.hand.quick_grip(codec.QuickGrip.NORMAL)  # giving control back moves nothing: allowed
