"""Robo-Limb CAN frames as pure functions (no I/O, no python-can).

Every frame is CAN 2.0A (standard 11-bit id) with a 4-byte payload. A frame is passed as
``(arbitration_id, data)``; decoders also take ``is_extended_id`` so an extended frame
with a colliding number is refused rather than misread.

======================  ==========  ============================================
frame                   id          payload
======================  ==========  ============================================
digit command           0x100 + d   ``00 state vel_hi vel_lo`` (velocity 10..297, stops too)
digit feedback          0x200 + d   ``edge status cur_hi cur_lo`` (12-bit current)
quick grip              0x301       ``00 00 00 grip``
grip request / reply    0x302/0x303 ``00 00 00 00`` / ``00 00 00 grip``
serial request / reply  0x402/0x403 ``00 00 00 00`` / two ASCII letters, >H number
configuration           0x404       ``00 00 00 FF``
======================  ==========  ============================================

Digits ``d``: 1 thumb, 2 index, 3 middle, 4 ring, 5 little, 6 thumb rotator.

Encoders raise :class:`~handctl.errors.CommandRangeError` for out-of-range arguments.
Command decoders (the firmware side) raise :class:`~handctl.errors.ProtocolError` for any
frame that does not have the expected id, length or field values. The feedback decoder is
tolerant, as a host must be with firmware it did not write: it refuses only what cannot be
interpreted (wrong id or length) and reports bits outside the documented fields in
``DigitFeedback.unexpected_bits`` instead of discarding the frame.

Stops carry an in-range velocity (:data:`STOP_VELOCITY`, 297 = ``01 29``), as the public
peer driver (intellsensing/agamemnonc ``robolimb``, ``stop_finger``) sends them: the
protocol notes give 10..297 as the velocity range and say nothing of a stop's, so a
firmware that validates every frame's velocity must not be able to drop a safety stop. Payloads of the request/reply frames other
than the digit frames are only known from public drivers (see ``docs/backends/robolimb.md``).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Literal

from ... import robolimb_table
from ...errors import CommandRangeError, ConfigError, ProtocolError
from ...types import DigitMotion, DigitStatus

__all__ = [
    "DIGITS", "DIGIT_NUMBERS", "COMMAND_BASE_ID", "FEEDBACK_BASE_ID", "QUICK_GRIP_ID", "GRIP_REQUEST_ID",
    "GRIP_REPLY_ID", "SERIAL_REQUEST_ID", "SERIAL_REPLY_ID", "CONFIG_ID", "CURRENT_RAW_PER_A", "VELOCITY_MIN",
    "VELOCITY_MAX", "STOP_VELOCITY", "Alignment", "QuickGrip", "DigitCommand", "DigitFeedback", "SerialNumber",
    "encode_digit_command", "decode_digit_command", "encode_feedback", "decode_feedback",
    "encode_quick_grip", "decode_quick_grip", "encode_grip_request", "encode_grip_reply", "decode_grip_reply",
    "encode_serial_request", "encode_serial_reply", "decode_serial_reply", "encode_config", "current_to_raw",
    "raw_to_current",
]

#: digit number (1..6) -> name, in the order ``HandState`` arrays use (from the one table)
DIGITS: dict[int, str] = {number: name for number, name in enumerate(robolimb_table.DIGITS, start=1)}
DIGIT_NUMBERS: dict[str, int] = {name: number for number, name in DIGITS.items()}

COMMAND_BASE_ID = 0x100
FEEDBACK_BASE_ID = 0x200
QUICK_GRIP_ID = 0x301
GRIP_REQUEST_ID = 0x302
GRIP_REPLY_ID = 0x303
SERIAL_REQUEST_ID = 0x402
SERIAL_REPLY_ID = 0x403
CONFIG_ID = 0x404

#: raw A/D counts per ampere (thesis: raw 1904 -> 87.2 mA)
CURRENT_RAW_PER_A = 21825.0
CURRENT_RAW_MAX = 0x0FFF
VELOCITY_MIN = robolimb_table.VELOCITY_MIN
VELOCITY_MAX = robolimb_table.VELOCITY_MAX
#: the velocity every stop frame carries (see the module docstring)
STOP_VELOCITY = VELOCITY_MAX
PAYLOAD_LEN = 4

#: how the 12 current bits sit in the 16-bit field: ``"right"`` (bits 11..0, the thesis
#: and most peers) or ``"left"`` (bits 15..4, one peer)
Alignment = Literal["right", "left"]


class QuickGrip(enum.IntEnum):
    """Codes of the quick-grip frame 0x301 (from public drivers)."""

    NORMAL = 0x00
    STANDARD_PINCH_CLOSED = 0x01
    STANDARD_TRIPOD_CLOSED = 0x02
    THUMB_PARK = 0x03
    LATERAL = 0x05
    INDEX_POINT = 0x06
    STANDARD_PINCH_OPENED = 0x07
    THUMB_PINCH_CLOSED = 0x09
    THUMB_PINCH_OPENED = 0x0A
    THUMB_TRIPOD_CLOSED = 0x0B
    STANDARD_TRIPOD_OPENED = 0x0D
    THUMB_TRIPOD_OPENED = 0x0E
    COVER = 0x18


@dataclass(frozen=True)
class DigitCommand:
    """A decoded command frame. ``velocity`` is as sent (ignored by the hand for STOP)."""

    digit: int
    motion: DigitMotion
    velocity: int

    @property
    def name(self) -> str:
        return DIGITS[self.digit]


@dataclass(frozen=True)
class DigitFeedback:
    """A decoded feedback frame.

    :ivar digit: 1..6. :ivar status: firmware status. :ivar current_raw: 12-bit A/D counts.
    :ivar rotator_edge: True when the thumb rotator is fully palmar or fully lateral.
    :ivar unexpected_bits: the payload (big-endian, 32 bits) masked to the bits outside the
        documented fields (edge byte bits 7..1, right-aligned current bits 15..12, and the
        whole status byte when it is not 0..4, in which case ``status`` is ``UNKNOWN``);
        0 for a frame exactly as documented.
    """

    digit: int
    status: DigitStatus
    current_raw: int
    rotator_edge: bool
    unexpected_bits: int = 0

    @property
    def name(self) -> str:
        return DIGITS[self.digit]

    @property
    def current_a(self) -> float:
        """Motor current, A."""
        return raw_to_current(self.current_raw)


@dataclass(frozen=True)
class SerialNumber:
    """The serial-number reply: two ASCII letters and a 16-bit number."""

    letters: str
    number: int

    def __str__(self) -> str:
        return f"{self.letters}{self.number:05d}"


def raw_to_current(raw: int) -> float:
    """Convert 12-bit A/D counts to amperes."""
    return raw / CURRENT_RAW_PER_A


def current_to_raw(current_a: float) -> int:
    """Amperes to the nearest A/D count, saturating at the 12-bit full scale (as the ADC does).

    :raises CommandRangeError: for a negative or non-finite current.
    """
    if not (current_a >= 0 and current_a < float("inf")):
        raise CommandRangeError(f"current must be a finite number of amperes >= 0, got {current_a!r}")
    return min(CURRENT_RAW_MAX, int(round(current_a * CURRENT_RAW_PER_A)))


# -- helpers -----------------------------------------------------------------------------
def _check_frame(arbitration_id: int, data: bytes | bytearray, is_extended_id: bool, what: str) -> bytes:
    if is_extended_id:
        raise ProtocolError(f"{what}: extended id 0x{arbitration_id:X}; the Robo-Limb uses standard 11-bit ids")
    payload = bytes(data)
    if len(payload) != PAYLOAD_LEN:
        raise ProtocolError(f"{what} 0x{arbitration_id:03X}: expected {PAYLOAD_LEN} data bytes, got {len(payload)}")
    return payload


def _digit_from_id(arbitration_id: int, base: int, what: str) -> int:
    digit = arbitration_id - base
    if digit not in DIGITS:
        raise ProtocolError(f"id 0x{arbitration_id:03X} is not a {what} frame (expected 0x{base + 1:03X}..0x{base + 6:03X})")
    return digit


def _check_digit(digit: int) -> int:
    if isinstance(digit, bool) or not isinstance(digit, int) or digit not in DIGITS:
        raise CommandRangeError(f"digit must be 1..6 ({DIGITS}), got {digit!r}")
    return digit


def _check_alignment(alignment: str) -> None:
    if alignment not in ("right", "left"):
        raise ConfigError(f"current alignment must be 'right' or 'left', got {alignment!r}")


# -- digit command 0x101..0x106 ---------------------------------------------------------
def encode_digit_command(digit: int, motion: DigitMotion | int, velocity: int = VELOCITY_MAX) -> tuple[int, bytes]:
    """Frame that starts or stops ``digit`` (1..6).

    :param velocity: 10..297 for every motion; a stop carries one too (:data:`STOP_VELOCITY`
        by default, see the module docstring).
    :raises CommandRangeError: for an unknown digit, motion or an out-of-range velocity.
    """
    _check_digit(digit)
    try:
        m = DigitMotion(motion)
    except ValueError:
        raise CommandRangeError(f"motion must be 0 stop, 1 close or 2 open, got {motion!r}") from None
    if isinstance(velocity, bool) or not isinstance(velocity, int):
        raise CommandRangeError(f"velocity must be an integer, got {velocity!r}")
    if not VELOCITY_MIN <= velocity <= VELOCITY_MAX:
        raise CommandRangeError(f"velocity {velocity} is outside {VELOCITY_MIN}..{VELOCITY_MAX} for {m.name}")
    return COMMAND_BASE_ID + digit, bytes((0x00, int(m), velocity >> 8, velocity & 0xFF))


def decode_digit_command(arbitration_id: int, data: bytes | bytearray, is_extended_id: bool = False) -> DigitCommand:
    """Parse a command frame (what the hand's firmware receives).

    :raises ProtocolError: wrong id, length, state byte or a velocity outside 10..297 (a
        stop's included: the emulator models the strictest firmware).
    """
    payload = _check_frame(arbitration_id, data, is_extended_id, "digit command")
    digit = _digit_from_id(arbitration_id, COMMAND_BASE_ID, "digit command")
    if payload[0] != 0:
        raise ProtocolError(f"digit command 0x{arbitration_id:03X}: byte 0 must be 0x00, got 0x{payload[0]:02X}")
    try:
        motion = DigitMotion(payload[1])
    except ValueError:
        raise ProtocolError(f"digit command 0x{arbitration_id:03X}: state {payload[1]} is not 0 stop, 1 close or 2 open") from None
    velocity = (payload[2] << 8) | payload[3]
    if not VELOCITY_MIN <= velocity <= VELOCITY_MAX:
        raise ProtocolError(f"digit command 0x{arbitration_id:03X}: velocity {velocity} outside {VELOCITY_MIN}..{VELOCITY_MAX}")
    return DigitCommand(digit, motion, velocity)


# -- digit feedback 0x201..0x206 --------------------------------------------------------
def encode_feedback(digit: int, status: DigitStatus | int, current_raw: int, rotator_edge: bool = False,
                    alignment: Alignment = "right") -> tuple[int, bytes]:
    """Feedback frame as the hand sends it (used by the firmware emulator).

    :raises CommandRangeError: unknown digit or status, or ``current_raw`` outside 0..4095.
    """
    _check_digit(digit)
    try:
        s = DigitStatus(status)
    except ValueError:
        raise CommandRangeError(f"status must be 0..4, got {status!r}") from None
    if s == DigitStatus.UNKNOWN:
        raise CommandRangeError("status UNKNOWN is host-side only and has no wire code")
    if isinstance(current_raw, bool) or not isinstance(current_raw, int) or not 0 <= current_raw <= CURRENT_RAW_MAX:
        raise CommandRangeError(f"current_raw must be 0..{CURRENT_RAW_MAX}, got {current_raw!r}")
    _check_alignment(alignment)
    word = current_raw << 4 if alignment == "left" else current_raw
    return FEEDBACK_BASE_ID + digit, bytes((1 if rotator_edge else 0, int(s), word >> 8, word & 0xFF))


def decode_feedback(arbitration_id: int, data: bytes | bytearray, is_extended_id: bool = False,
                    alignment: Alignment = "right") -> DigitFeedback:
    """Parse a feedback frame, tolerantly (see the module docstring).

    The edge flag is bit 0 of byte 0; the status is byte 1 (0..4; any other value decodes
    as ``UNKNOWN``); the current is the 12-bit field of bytes 2..3. Every bit outside those
    fields is reported in ``unexpected_bits``, never a reason to drop the frame.

    :param alignment: ``"right"`` (default): the current is bits 11..0 (bits 15..12 are
        unexpected); ``"left"``: the current is bits 15..4 and bits 3..0 are ignored.
    :raises ProtocolError: wrong id or length (nothing else).
    :raises ConfigError: for an ``alignment`` other than ``"right"``/``"left"`` (a caller bug,
        not a bad frame).
    """
    _check_alignment(alignment)
    payload = _check_frame(arbitration_id, data, is_extended_id, "feedback")
    digit = _digit_from_id(arbitration_id, FEEDBACK_BASE_ID, "feedback")
    unexpected = (payload[0] & 0xFE) << 24
    if payload[1] <= int(DigitStatus.STALLED_OPEN):
        status = DigitStatus(payload[1])
    else:
        status, unexpected = DigitStatus.UNKNOWN, unexpected | payload[1] << 16
    word = (payload[2] << 8) | payload[3]
    if alignment == "left":
        raw = word >> 4
    else:
        raw = word & CURRENT_RAW_MAX
        unexpected |= word & ~CURRENT_RAW_MAX & 0xFFFF
    return DigitFeedback(digit, status, raw, bool(payload[0] & 0x01), unexpected)


# -- quick grip 0x301, grip request/reply 0x302/0x303 -----------------------------------
def encode_quick_grip(grip: QuickGrip | int) -> tuple[int, bytes]:
    """Frame that selects a quick grip.

    :raises CommandRangeError: for a code not in :class:`QuickGrip`.
    """
    try:
        g = QuickGrip(grip)
    except ValueError:
        raise CommandRangeError(f"unknown quick grip {grip!r}; known: {[f'{q.name}=0x{q.value:02X}' for q in QuickGrip]}") from None
    return QUICK_GRIP_ID, bytes((0, 0, 0, int(g)))


def _decode_grip(arbitration_id: int, data: bytes | bytearray, is_extended_id: bool, expected: int, what: str) -> QuickGrip:
    payload = _check_frame(arbitration_id, data, is_extended_id, what)
    if arbitration_id != expected:
        raise ProtocolError(f"id 0x{arbitration_id:03X} is not a {what} frame (0x{expected:03X})")
    if payload[:3] != b"\x00\x00\x00":
        raise ProtocolError(f"{what}: bytes 0..2 must be zero, got {payload[:3].hex(' ')}")
    try:
        return QuickGrip(payload[3])
    except ValueError:
        raise ProtocolError(f"{what}: unknown grip code 0x{payload[3]:02X}") from None


def decode_quick_grip(arbitration_id: int, data: bytes | bytearray, is_extended_id: bool = False) -> QuickGrip:
    """Parse a quick-grip frame. :raises ProtocolError: wrong id, length or unknown code."""
    return _decode_grip(arbitration_id, data, is_extended_id, QUICK_GRIP_ID, "quick grip")


def encode_grip_request() -> tuple[int, bytes]:
    """Frame asking the hand for its current grip (reply 0x303)."""
    return GRIP_REQUEST_ID, bytes(4)


def encode_grip_reply(grip: QuickGrip | int) -> tuple[int, bytes]:
    """The hand's grip reply (emulator side). :raises CommandRangeError: unknown code."""
    _, payload = encode_quick_grip(grip)
    return GRIP_REPLY_ID, payload


def decode_grip_reply(arbitration_id: int, data: bytes | bytearray, is_extended_id: bool = False) -> QuickGrip:
    """Parse the grip reply 0x303. :raises ProtocolError: wrong id, length or unknown code."""
    return _decode_grip(arbitration_id, data, is_extended_id, GRIP_REPLY_ID, "grip reply")


# -- serial number 0x402 / 0x403 --------------------------------------------------------
def encode_serial_request() -> tuple[int, bytes]:
    """Frame asking for the serial number (reply 0x403)."""
    return SERIAL_REQUEST_ID, bytes(4)


def encode_serial_reply(letters: str, number: int) -> tuple[int, bytes]:
    """The serial-number reply (emulator side).

    :raises CommandRangeError: ``letters`` not two ASCII letters or ``number`` outside 0..65535.
    """
    if not (isinstance(letters, str) and len(letters) == 2 and letters.isascii() and letters.isalpha()):
        raise CommandRangeError(f"serial letters must be two ASCII letters, got {letters!r}")
    if isinstance(number, bool) or not isinstance(number, int) or not 0 <= number <= 0xFFFF:
        raise CommandRangeError(f"serial number must be 0..65535, got {number!r}")
    return SERIAL_REPLY_ID, letters.encode("ascii") + bytes((number >> 8, number & 0xFF))


def decode_serial_reply(arbitration_id: int, data: bytes | bytearray, is_extended_id: bool = False) -> SerialNumber:
    """Parse the serial-number reply. :raises ProtocolError: wrong id, length or non-letters."""
    payload = _check_frame(arbitration_id, data, is_extended_id, "serial reply")
    if arbitration_id != SERIAL_REPLY_ID:
        raise ProtocolError(f"id 0x{arbitration_id:03X} is not a serial reply frame (0x{SERIAL_REPLY_ID:03X})")
    letters = payload[:2]
    if not all(0x41 <= b <= 0x5A or 0x61 <= b <= 0x7A for b in letters):
        raise ProtocolError(f"serial reply: bytes 0..1 must be ASCII letters, got {letters.hex(' ')}")
    return SerialNumber(letters.decode("ascii"), (payload[2] << 8) | payload[3])


def encode_config() -> tuple[int, bytes]:
    """The start-up configuration frame one public driver sends (meaning unknown)."""
    return CONFIG_ID, bytes((0, 0, 0, 0xFF))
