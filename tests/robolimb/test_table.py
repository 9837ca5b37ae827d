"""One source for the Robo-Limb's digit order and velocity range, and typed clock scheduling."""

from __future__ import annotations

from handctl import robolimb_table
from handctl.clock import SchedulingClock, SimClock, WallClock
from handctl.drivers.robolimb import codec
from handctl.drivers.robolimb.timing import ClockScheduler, ThreadScheduler, scheduler_for


def test_the_codec_takes_digits_and_velocities_from_the_table() -> None:
    # the protocol notes: digit 1 thumb .. 6 thumb rotator, velocity 10..297 (0x129)
    assert [codec.DIGITS[n] for n in range(1, 7)] == list(robolimb_table.DIGITS)
    assert robolimb_table.DIGITS == ("thumb", "index", "middle", "ring", "little", "rotator")
    assert (codec.VELOCITY_MIN, codec.VELOCITY_MAX) == (robolimb_table.VELOCITY_MIN, robolimb_table.VELOCITY_MAX) == (10, 0x129)
    for number, name in enumerate(robolimb_table.DIGITS, start=1):
        assert codec.encode_digit_command(number, 1, robolimb_table.VELOCITY_MAX)[0] == 0x100 + number
        assert codec.decode_feedback(0x200 + number, bytes(4)).name == name


def test_scheduling_is_a_typed_protocol_not_a_getattr_probe() -> None:
    assert isinstance(SimClock(), SchedulingClock) and not isinstance(WallClock(), SchedulingClock)
    assert isinstance(scheduler_for(SimClock()), ClockScheduler)
    threads = scheduler_for(WallClock())
    try:
        assert isinstance(threads, ThreadScheduler)
    finally:
        threads.close()
