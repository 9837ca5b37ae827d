"""The Robo-Limb codec against every vector of protocols/robolimb-can.md, plus properties."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from handctl.drivers.robolimb import codec
from handctl.errors import CommandRangeError, ProtocolError
from handctl.types import DigitMotion, DigitStatus

COMMAND_VECTORS = [
    # (digit, motion, velocity, id, payload)
    (4, DigitMotion.CLOSE, 297, 0x104, "00 01 01 29"),  # thesis figure 2.7
    (2, DigitMotion.OPEN, 297, 0x102, "00 02 01 29"),
    (6, DigitMotion.CLOSE, 10, 0x106, "00 01 00 0A"),
    (5, DigitMotion.OPEN, 150, 0x105, "00 02 00 96"),
    (3, DigitMotion.CLOSE, 250, 0x103, "00 01 00 FA"),
]

FEEDBACK_VECTORS = [
    # (id, payload, digit, status, edge, mA)
    (0x204, "00 03 07 70", 4, DigitStatus.STALLED_CLOSED, False, 87.24),
    (0x206, "01 00 00 00", 6, DigitStatus.STOPPED, True, 0.0),
    (0x202, "00 01 01 2C", 2, DigitStatus.CLOSING, False, 13.75),
    (0x201, "00 04 00 00", 1, DigitStatus.STALLED_OPEN, False, 0.0),
    (0x203, "00 02 0F FF", 3, DigitStatus.OPENING, False, 187.63),
    (0x205, "00 01 07 05", 5, DigitStatus.CLOSING, False, 82.34),
]


@pytest.mark.parametrize("digit,motion,velocity,frame_id,payload", COMMAND_VECTORS)
def test_command_vectors_encode_and_decode(digit: int, motion: DigitMotion, velocity: int, frame_id: int, payload: str) -> None:
    assert codec.encode_digit_command(digit, motion, velocity) == (frame_id, bytes.fromhex(payload))
    cmd = codec.decode_digit_command(frame_id, bytes.fromhex(payload))
    assert (cmd.digit, cmd.motion, cmd.velocity) == (digit, motion, velocity)


@pytest.mark.parametrize("frame_id,payload,digit,status,edge,milliamps", FEEDBACK_VECTORS)
def test_feedback_vectors(frame_id: int, payload: str, digit: int, status: DigitStatus, edge: bool, milliamps: float) -> None:
    fb = codec.decode_feedback(frame_id, bytes.fromhex(payload))
    assert fb.digit == digit and fb.status == status and fb.rotator_edge is edge
    assert fb.current_a * 1000 == pytest.approx(milliamps, abs=0.005)
    assert codec.encode_feedback(digit, status, fb.current_raw, edge) == (frame_id, bytes.fromhex(payload))


def test_byte_padding_regression_reads_both_current_bytes() -> None:
    # raw 0x0705 = 1797; a decoder that drops the high byte or mis-pads reads 117 or 5
    assert codec.decode_feedback(0x205, bytes.fromhex("00 01 07 05")).current_raw == 1797


def test_thesis_figure_2_8_conversion() -> None:
    assert codec.raw_to_current(1904) == pytest.approx(0.0872, abs=5e-5)


def test_left_alignment_shifts_the_twelve_bits() -> None:
    fb = codec.decode_feedback(0x202, bytes.fromhex("00 01 12 C0"), alignment="left")
    assert fb.current_raw == 0x12C
    assert codec.encode_feedback(2, 1, 0x12C, alignment="left") == (0x202, bytes.fromhex("00 01 12 C0"))
    # right-aligned, bits 15..12 are outside the field: the 12 bits are decoded, the rest reported
    fb = codec.decode_feedback(0x202, bytes.fromhex("00 01 12 C0"))
    assert (fb.current_raw, fb.unexpected_bits) == (0x2C0, 0x0000_1000)


def test_quick_grip_and_replies() -> None:
    assert codec.encode_quick_grip(codec.QuickGrip.LATERAL) == (0x301, bytes.fromhex("00 00 00 05"))
    assert codec.encode_quick_grip(0x18) == (0x301, bytes.fromhex("00 00 00 18"))
    assert codec.decode_quick_grip(0x301, bytes.fromhex("00 00 00 0E")) == codec.QuickGrip.THUMB_TRIPOD_OPENED
    assert codec.encode_grip_request() == (0x302, bytes(4))
    assert codec.decode_grip_reply(*codec.encode_grip_reply(codec.QuickGrip.INDEX_POINT)) == codec.QuickGrip.INDEX_POINT
    assert codec.encode_serial_request() == (0x402, bytes(4))
    serial = codec.decode_serial_reply(0x403, b"TB" + bytes((0x30, 0x39)))
    assert (serial.letters, serial.number, str(serial)) == ("TB", 12345, "TB12345")
    assert codec.encode_config() == (0x404, bytes.fromhex("00 00 00 FF"))


@pytest.mark.parametrize("digit,motion,velocity", [
    (0, 1, 297), (7, 1, 297), (1, 3, 297), (1, 1, 9), (1, 2, 298), (1, 1, 0), (True, 1, 100), (1, 1, 100.0),
])
def test_out_of_range_commands_raise(digit: int, motion: int, velocity: int) -> None:
    with pytest.raises(CommandRangeError):
        codec.encode_digit_command(digit, motion, velocity)


def test_stops_carry_an_in_range_velocity_as_the_peer_driver_sends() -> None:
    # intellsensing/agamemnonc robolimb, stop_finger(): __motor_command(finger, 0, 297) -> 00 00 01 29
    assert codec.encode_digit_command(1, DigitMotion.STOP) == (0x101, bytes.fromhex("00 00 01 29"))
    assert codec.encode_digit_command(4, DigitMotion.STOP, codec.STOP_VELOCITY) == (0x104, bytes.fromhex("00 00 01 29"))
    for bad in (0, 9, 298):  # the documented range is 10..297 for every frame
        with pytest.raises(CommandRangeError):
            codec.encode_digit_command(1, DigitMotion.STOP, bad)
    with pytest.raises(ProtocolError, match="velocity"):  # the emulated firmware drops a stop at 0
        codec.decode_digit_command(0x101, bytes(4))


@pytest.mark.parametrize("payload,status,raw,edge,unexpected", [
    ("02 03 07 70", DigitStatus.STALLED_CLOSED, 0x770, False, 0x0200_0000),  # edge byte bit 1
    ("81 00 00 00", DigitStatus.STOPPED, 0, True, 0x8000_0000),  # bit 7 set, bit 0 still the edge
    ("00 05 07 70", DigitStatus.UNKNOWN, 0x770, False, 0x0005_0000),  # status byte beyond 0..4
    ("00 01 F7 70", DigitStatus.CLOSING, 0x770, False, 0x0000_F000),  # current bits 15..12
    ("00 03 07 70", DigitStatus.STALLED_CLOSED, 0x770, False, 0),  # exactly as the protocol notes say
])
def test_feedback_is_decoded_tolerantly(payload: str, status: DigitStatus, raw: int, edge: bool, unexpected: int) -> None:
    # fields read the way robolimb-can.md defines them: byte 0 edge, byte 1 status, bytes 2..3 current
    fb = codec.decode_feedback(0x204, bytes.fromhex(payload))
    assert (fb.status, fb.current_raw, fb.rotator_edge, fb.unexpected_bits) == (status, raw, edge, unexpected)


@pytest.mark.parametrize("frame_id,payload,is_ext,match", [
    (0x207, "00 01 00 00", False, "not a feedback"),
    (0x200, "00 01 00 00", False, "not a feedback"),
    (0x204, "00 03 07", False, "4 data bytes"),
    (0x204, "00 03 07 70 00", False, "4 data bytes"),
    (0x204, "00 03 07 70", True, "extended"),
    (0x104, "00 01 01 29", False, "not a feedback"),
])
def test_bad_feedback_frames_raise_protocol_error(frame_id: int, payload: str, is_ext: bool, match: str) -> None:
    with pytest.raises(ProtocolError, match=match):
        codec.decode_feedback(frame_id, bytes.fromhex(payload), is_extended_id=is_ext)


def test_bad_command_and_reply_frames_raise() -> None:
    for frame_id, payload in [(0x104, "01 01 01 29"), (0x104, "00 03 01 29"), (0x104, "00 01 01 2A"), (0x204, "00 01 01 29")]:
        with pytest.raises(ProtocolError):
            codec.decode_digit_command(frame_id, bytes.fromhex(payload))
    for bad in ["00 00 00 04", "00 00 01 05"]:
        with pytest.raises(ProtocolError):
            codec.decode_quick_grip(0x301, bytes.fromhex(bad))
    with pytest.raises(ProtocolError):
        codec.decode_serial_reply(0x403, bytes.fromhex("30 42 00 01"))
    with pytest.raises(ProtocolError):
        codec.decode_grip_reply(0x301, bytes(4))


# -- properties ----------------------------------------------------------------------------
motions = st.sampled_from([DigitMotion.CLOSE, DigitMotion.OPEN])


@given(st.integers(1, 6), motions, st.integers(10, 297))
def test_command_round_trip(digit: int, motion: DigitMotion, velocity: int) -> None:
    frame_id, payload = codec.encode_digit_command(digit, motion, velocity)
    assert frame_id < 0x800 and len(payload) == 4
    assert codec.decode_digit_command(frame_id, payload) == codec.DigitCommand(digit, motion, velocity)


@given(st.integers(1, 6), st.sampled_from(list(DigitStatus)[:5]), st.integers(0, 4095), st.booleans(),
       st.sampled_from(["right", "left"]))
def test_feedback_round_trip(digit: int, status: DigitStatus, raw: int, edge: bool, alignment: codec.Alignment) -> None:
    frame_id, payload = codec.encode_feedback(digit, status, raw, edge, alignment)
    assert codec.decode_feedback(frame_id, payload, alignment=alignment) == codec.DigitFeedback(digit, status, raw, edge)


@given(st.text(alphabet="ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz", min_size=2, max_size=2), st.integers(0, 65535))
def test_serial_round_trip(letters: str, number: int) -> None:
    serial = codec.decode_serial_reply(*codec.encode_serial_reply(letters, number))
    assert (serial.letters, serial.number) == (letters, number)


DECODERS = [codec.decode_feedback, codec.decode_digit_command, codec.decode_quick_grip,
            codec.decode_grip_reply, codec.decode_serial_reply]


@given(st.integers(0, 0x1FFFFFFF), st.binary(max_size=8), st.booleans(), st.sampled_from(DECODERS))
def test_arbitrary_frames_raise_only_protocol_error(frame_id: int, payload: bytes, is_ext: bool, decoder: object) -> None:
    try:
        result = decoder(frame_id, payload, is_ext)  # type: ignore[operator]
    except ProtocolError:
        return
    # anything accepted was a well-formed 4-byte standard frame of the decoder's kind
    assert not is_ext and len(payload) == 4 and frame_id < 0x800
    assert result is not None
