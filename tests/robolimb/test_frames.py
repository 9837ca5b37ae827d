"""Frames as the protocol notes define them (shared/protocols/robolimb-can.md), end to end.

Stops carry an in-range velocity; feedback with bits outside the documented fields is
decoded, not discarded; latched safety state survives a flood of corrupt frames.
"""

from __future__ import annotations

import logging

import can
import pytest

from handctl.types import DigitMotion, DigitStatus, FaultKind

from .conftest import Rig


def _stops(rig: Rig) -> list[bytes]:
    return [data for frame_id, data in rig.bus.sent if 0x101 <= frame_id <= 0x106 and data[1] == 0]


def test_every_stop_on_the_wire_carries_velocity_297(rig: Rig) -> None:
    # timed stop, stop(), stall stop, watchdog stop, close(): all the ways the driver stops a digit
    rig.hand.move_digit("ring", DigitMotion.CLOSE, 297, duration_s=0.1)
    rig.run(0.2)
    rig.hand.stop(["thumb"])
    rig.firmware.set_obstacle("index", 0.2)
    rig.hand.move_digit("index", DigitMotion.CLOSE, 297)
    rig.run(0.5)
    rig.hand.move_digit("middle", DigitMotion.CLOSE, 30)
    rig.run(1.0, heartbeat=False)
    stops = _stops(rig)
    assert len(stops) >= 4 and set(stops) == {bytes.fromhex("00 00 01 29")}
    assert rig.firmware.rx_errors == 0  # the (strict) emulated firmware accepted every one
    assert rig.firmware.digits["middle"].motion == DigitMotion.STOP  # the watchdog stop was obeyed


def test_a_firmware_that_drops_out_of_range_stops_would_keep_running() -> None:
    """Why the velocity matters: the emulator drops a stop at velocity 0 (the strict reading
    of the notes), so a host sending 00 00 00 00 would leave the digit running."""
    from handctl.clock import SimClock
    from handctl.sim.robolimb.firmware import RoboLimbFirmware

    clock = SimClock()
    fw = RoboLimbFirmware(clock, lambda i, d: None)
    fw.receive(0x102, bytes.fromhex("00 01 01 29"))
    fw.receive(0x102, bytes(4))
    assert fw.rx_errors == 1 and fw.digits["index"].motion == DigitMotion.CLOSE
    fw.receive(0x102, bytes.fromhex("00 00 01 29"))
    assert fw.digits["index"].motion == DigitMotion.STOP


def test_feedback_with_spare_bits_is_decoded_counted_and_logged_once(rig: Rig, caplog: pytest.LogCaptureFixture) -> None:
    rig.firmware.faults.spare_bits = True  # edge-byte bit 7 and current bits 15..12 set in every frame
    with caplog.at_level(logging.WARNING, logger="handctl.drivers.robolimb.driver"):
        rig.hand.move_digit("index", DigitMotion.CLOSE, 297)
        rig.run(0.3)
        state = rig.hand.read()
    i = state.digit("index")
    assert state.status[i] == DigitStatus.CLOSING and 0 < state.current_a[i] < 0.19  # decoded, 12 bits only
    assert not [f for f in state.faults if f.kind in (FaultKind.FEEDBACK_LOST, FaultKind.CORRUPT_FRAME)]
    counts = rig.hand.unexpected_feedback_bits()
    assert all(n >= 10 for n in counts.values())
    warnings = [r for r in caplog.records if "outside the documented fields" in r.getMessage()]
    assert sorted(w.getMessage().split()[1] for w in warnings) == sorted(counts)  # once per digit


def test_a_stall_survives_a_flood_of_corrupt_frames(rig: Rig) -> None:
    """Latched safety state lives apart from the bounded diagnostic events: 5,000 short
    (undecodable) frames around a stall, read late, still show the stall."""
    rig.firmware.set_obstacle("index", 0.3)
    rig.hand.move_digit("index", DigitMotion.CLOSE, 297)
    bad = can.Message(arbitration_id=0x203, data=b"\x00\x01\x02", is_extended_id=False)  # DLC 3: corrupt
    for _ in range(50):
        rig.run(0.02)
        for _frame in range(100):
            rig.hand.on_message(bad)
    state = rig.hand.read()
    assert state.stalled("index", DigitMotion.CLOSE)
    assert [(f.kind, f.digit) for f in state.faults if f.latching] == [(FaultKind.STALL, "index")]
    corrupt = [f for f in state.faults if f.kind == FaultKind.CORRUPT_FRAME]
    assert 0 < len(corrupt) <= 256 and rig.hand.fault_counts[FaultKind.CORRUPT_FRAME] == 5000
