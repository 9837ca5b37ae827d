"""The firmware emulator alone: kinematics from Table 3.2, the figure 3.7 current patterns,
stall status, the rotator edge, velocity scaling."""

from __future__ import annotations

import numpy as np
import pytest

from handctl.clock import SimClock
from handctl.drivers.robolimb import codec
from handctl.sim.robolimb.firmware import Obstacle, RoboLimbFirmware
from handctl.types import DigitMotion, DigitStatus


class Recorder:
    def __init__(self, clock: SimClock) -> None:
        self.clock = clock
        self.rows: list[tuple[float, codec.DigitFeedback]] = []
        self.other: list[tuple[int, bytes]] = []

    def __call__(self, frame_id: int, data: bytes) -> None:
        if 0x201 <= frame_id <= 0x206:
            self.rows.append((self.clock.now(), codec.decode_feedback(frame_id, data)))
        else:
            self.other.append((frame_id, data))

    def digit(self, number: int) -> tuple[np.ndarray, np.ndarray, list[DigitStatus]]:
        rows = [(t, f) for t, f in self.rows if f.digit == number]
        return np.array([t for t, _ in rows]), np.array([f.current_a for _, f in rows]), [f.status for _, f in rows]


def rig(seed: int = 0, **kw: object) -> tuple[SimClock, RoboLimbFirmware, Recorder]:
    clock = SimClock()
    rec = Recorder(clock)
    fw = RoboLimbFirmware(clock, rec, seed=seed, **kw)  # type: ignore[arg-type]
    fw.start()
    return clock, fw, rec


def send(fw: RoboLimbFirmware, digit: int, motion: DigitMotion, velocity: int = 297) -> None:
    fw.receive(*codec.encode_digit_command(digit, motion, velocity if motion else 0))


def test_feedback_every_20_ms_for_every_digit() -> None:
    clock, fw, rec = rig()
    clock.advance(1.0)
    for n in range(1, 7):
        t, _, _ = rec.digit(n)
        assert len(t) == 50 and np.allclose(np.diff(t), 0.02)


@pytest.mark.parametrize("name,number", [("thumb", 1), ("index", 2), ("ring", 4), ("rotator", 6)])
def test_full_travel_times_are_table_3_2(name: str, number: int) -> None:
    clock, fw, _ = rig()
    send(fw, number, DigitMotion.CLOSE)
    open_s, close_s = fw.travel_s[name]
    clock.advance(close_s - 0.01)
    assert 0.98 < fw.closure(name) < 1.0 and fw.digits[name].status == DigitStatus.CLOSING
    clock.advance(0.02)
    assert fw.closure(name) == 1.0 and fw.digits[name].status == DigitStatus.STALLED_CLOSED
    assert fw.angle_deg(name) == {"thumb": 77, "index": 75, "ring": 74, "rotator": 100}[name]


def test_speed_scales_with_velocity() -> None:
    clock, fw, _ = rig()
    send(fw, 2, DigitMotion.CLOSE, 150)
    clock.advance(0.5)
    assert fw.closure("index") == pytest.approx(0.5 / 1.02 * 150 / 297, rel=1e-3)


def test_the_four_current_patterns_of_figure_3_7() -> None:
    clock, fw, rec = rig()
    fw.set_obstacle("middle", 0.5)  # blocked after covering half its travel
    fw.set_closure("ring", 0.3)
    fw.set_obstacle("ring", 0.3)  # blocked from the start
    clock.advance(0.1)
    for n in (2, 3, 4):
        send(fw, n, DigitMotion.CLOSE)
    clock.advance(0.9)
    # (a) at rest: exactly zero
    _, rest, _ = rec.digit(1)
    assert np.all(rest == 0)
    # (b) free motion: an inrush, then a low but non-zero running current
    t, i, _ = rec.digit(2)
    moving = i[t > 0.1]
    assert moving[:2].max() > 1.6 * np.median(moving[5:40]) and moving[5:40].min() > 0.01
    # (c) blocked halfway: a steep rise above the inrush peak, held while blocked
    t, i, s = rec.digit(3)
    contact = 0.1 + 0.5 * fw.travel_s["middle"][1]
    assert np.all(i[(t > 0.1) & (t < contact - 0.02)] < 0.11)
    held = i[t > contact + 0.04]
    assert held.min() > moving.max() and held.min() > 0.12
    assert DigitStatus.STALLED_CLOSED in s
    # (d) blocked from the start: high from the first sample, with a large ripple
    t, i, s = rec.digit(4)
    blocked = i[t > 0.1]
    assert blocked.min() > 0.12 and blocked.std() > 2 * held.std()
    assert all(x == DigitStatus.STALLED_CLOSED for x in np.array(s)[t > 0.1])


def test_compliant_obstacle_yields_slowly() -> None:
    clock, fw, _ = rig()
    fw.set_obstacle("index", Obstacle(0.4, give=0.1, give_rate=0.25))
    send(fw, 2, DigitMotion.CLOSE)
    clock.advance(0.4 * 1.02 + 0.1 * 1.02 / 0.25 * 0.5)
    assert fw.closure("index") == pytest.approx(0.45, abs=1e-6)
    assert fw.digits["index"].status == DigitStatus.CLOSING  # still pressing in
    clock.advance(1.0)
    assert fw.closure("index") == pytest.approx(0.5) and fw.digits["index"].status == DigitStatus.STALLED_CLOSED


def test_rotator_edge_flag() -> None:
    clock, fw, rec = rig()
    clock.advance(0.05)
    assert rec.rows[-1][1].digit == 6 and rec.rows[-1][1].rotator_edge  # starts fully open
    send(fw, 6, DigitMotion.CLOSE)
    clock.advance(0.5)
    assert not rec.rows[-1][1].rotator_edge
    assert not any(f.rotator_edge for _, f in rec.rows if f.digit != 6)


def test_replies_and_bad_frames() -> None:
    clock, fw, rec = rig()
    fw.receive(*codec.encode_serial_request())
    fw.receive(*codec.encode_grip_request())
    assert codec.decode_serial_reply(*rec.other[0]).letters == "TB"
    assert codec.decode_grip_reply(*rec.other[1]) == codec.QuickGrip.NORMAL
    fw.receive(0x102, b"\x00\x01")  # short command
    fw.receive(0x102, bytes.fromhex("00 01 01 2A"))  # velocity 298
    assert fw.rx_errors == 2 and fw.digits["index"].motion == DigitMotion.STOP


def test_same_seed_same_currents() -> None:
    def currents(seed: int) -> np.ndarray:
        clock, fw, rec = rig(seed)
        send(fw, 1, DigitMotion.CLOSE)
        clock.advance(0.6)
        return rec.digit(1)[1]

    assert np.array_equal(currents(7), currents(7)) and not np.array_equal(currents(7), currents(8))


def test_obstacle_placed_while_moving_acts_from_then_on() -> None:
    clock, fw, _ = rig()
    send(fw, 2, DigitMotion.CLOSE)
    clock.advance(0.3)
    before = fw.closure("index")
    fw.set_obstacle("index", 0.5)
    assert fw.closure("index") == before  # no jump
    clock.advance(1.0)
    assert fw.closure("index") == pytest.approx(0.5) and fw.digits["index"].status == DigitStatus.STALLED_CLOSED
