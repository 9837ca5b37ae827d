"""Safety corners of the Robo-Limb driver found in review: stops that fail, lost digits
driven by a sequence, a delayed sequence command overtaken by a stop."""

from __future__ import annotations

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
