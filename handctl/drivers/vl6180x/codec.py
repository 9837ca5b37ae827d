"""VL6180X register map as data, ST's settings tables and the pure result codec.

Nothing here does I/O: the codec turns register bytes into typed readings and raises
:class:`~handctl.errors.ProtocolError` (only) for malformed input, so it can be fuzzed.
Names follow the datasheet (DocID026171); addresses are 16-bit, big-endian on the wire.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from ...errors import ProtocolError

__all__ = [
    "Register", "REGISTERS", "R", "RangeStatus", "RangeReading", "StatusBlock",
    "ST_API_PRIVATE_SETTINGS", "AN4545_REV2_PRIVATE_SETTINGS", "PRIVATE_SETTINGS", "PUBLIC_SETTINGS",
    "SCALER_VALUES", "MODEL_ID_VALUE", "DEFAULT_ADDRESS",
    "index_bytes", "encode_write", "decode_status_block", "decode_reading", "group_settings",
    "period_register", "offset_register",
]

MODEL_ID_VALUE = 0xB4
DEFAULT_ADDRESS = 0x29


@dataclass(frozen=True)
class Register:
    """One register: datasheet name, 16-bit address, width in bytes, what it holds."""

    name: str
    address: int
    width: int = 1
    doc: str = ""


REGISTERS: tuple[Register, ...] = (
    Register("IDENTIFICATION__MODEL_ID", 0x000, 1, "0xB4"),
    Register("SYSTEM__MODE_GPIO0", 0x010, 1, "GPIO0 function (chip enable by default)"),
    Register("SYSTEM__MODE_GPIO1", 0x011, 1, "0x10 = interrupt output, active low"),
    Register("SYSTEM__HISTORY_CTRL", 0x012, 1, "bit0 enable, bit1 ALS mode, bit2 clear"),
    Register("SYSTEM__INTERRUPT_CONFIG_GPIO", 0x014, 1, "bits 2:0 range: 4 = new sample ready"),
    Register("SYSTEM__INTERRUPT_CLEAR", 0x015, 1, "bit0 range, bit1 ALS, bit2 error"),
    Register("SYSTEM__FRESH_OUT_OF_RESET", 0x016, 1, "1 after boot; written 0 after the settings"),
    Register("SYSRANGE__START", 0x018, 1, "bit0 start/stop, bit1 continuous"),
    Register("SYSRANGE__THRESH_HIGH", 0x019, 1, "mm (scaled)"),
    Register("SYSRANGE__THRESH_LOW", 0x01A, 1, "mm (scaled)"),
    Register("SYSRANGE__INTERMEASUREMENT_PERIOD", 0x01B, 1, "(value + 1) x 10 ms"),
    Register("SYSRANGE__MAX_CONVERGENCE_TIME", 0x01C, 1, "ms"),
    Register("SYSRANGE__CROSSTALK_VALID_HEIGHT", 0x021, 1, "mm"),
    Register("SYSRANGE__EARLY_CONVERGENCE_ESTIMATE", 0x022, 2, "Mcps, 9.7 fixed point"),
    Register("SYSRANGE__PART_TO_PART_RANGE_OFFSET", 0x024, 1, "signed, mm / scale"),
    Register("SYSRANGE__RANGE_IGNORE_THRESHOLD", 0x026, 2, "Mcps, 9.7 fixed point"),
    Register("SYSRANGE__MAX_AMBIENT_LEVEL_MULT", 0x02C, 1, "4.4 fixed point"),
    Register("SYSRANGE__RANGE_CHECK_ENABLES", 0x02D, 1, "bit0 early convergence, bit1 ignore, bit4 SNR"),
    Register("SYSRANGE__VHV_RECALIBRATE", 0x02E, 1, ""),
    Register("SYSRANGE__VHV_REPEAT_RATE", 0x031, 1, ""),
    Register("SYSALS__INTERMEASUREMENT_PERIOD", 0x03E, 1, ""),
    Register("SYSALS__ANALOGUE_GAIN", 0x03F, 1, ""),
    Register("SYSALS__INTEGRATION_PERIOD", 0x040, 1, ""),
    Register("RESULT__RANGE_STATUS", 0x04D, 1, "bits 7:4 error code, bit0 device ready"),
    Register("RESULT__ALS_STATUS", 0x04E, 1, ""),
    Register("RESULT__INTERRUPT_STATUS_GPIO", 0x04F, 1, "bits 2:0 range, 5:3 ALS, 7:6 error"),
    Register("RESULT__HISTORY_BUFFER", 0x052, 16, "range history, newest first"),
    Register("RESULT__RANGE_VAL", 0x062, 1, "mm x scale"),
    Register("RESULT__RANGE_RAW", 0x064, 1, ""),
    Register("RANGE_SCALER", 0x096, 2, "253 / 127 / 84 for 1x / 2x / 3x"),
    Register("READOUT__AVERAGING_SAMPLE_PERIOD", 0x10A, 1, "default 48"),
    Register("I2C_SLAVE__DEVICE_ADDRESS", 0x212, 1, "7-bit address"),
    Register("INTERLEAVED_MODE__ENABLE", 0x2A3, 1, "0"),
)


class _Addresses:
    """Register addresses by short name (``R.RANGE_STATUS``...), built from ``REGISTERS``."""

    def __init__(self) -> None:
        for reg in REGISTERS:
            short = reg.name.split("__", 1)[-1]
            if reg.name.startswith("SYSALS__"):
                short = "ALS_" + short
            if short in self.__dict__:
                raise AssertionError(f"two registers are called {short}")
            setattr(self, short, reg.address)

    def __getattr__(self, name: str) -> int:  # for type checkers: every attribute is an int
        raise AttributeError(name)


R = _Addresses()
MODEL_ID = 0x000

#: ST's recommended "private" settings, revision of ST's VL6180x API (as Adafruit uses it).
ST_API_PRIVATE_SETTINGS: tuple[tuple[int, int], ...] = (
    (0x207, 0x01), (0x208, 0x01), (0x096, 0x00), (0x097, 0xFD), (0x0E3, 0x00), (0x0E4, 0x04),
    (0x0E5, 0x02), (0x0E6, 0x01), (0x0E7, 0x03), (0x0F5, 0x02), (0x0D9, 0x05), (0x0DB, 0xCE),
    (0x0DC, 0x03), (0x0DD, 0xF8), (0x09F, 0x00), (0x0A3, 0x3C), (0x0B7, 0x00), (0x0BB, 0x3C),
    (0x0B2, 0x09), (0x0CA, 0x09), (0x198, 0x01), (0x1B0, 0x17), (0x1AD, 0x00), (0x0FF, 0x05),
    (0x100, 0x05), (0x199, 0x05), (0x1A6, 0x1B), (0x1AC, 0x3E), (0x1A7, 0x1F), (0x030, 0x00),
)
#: AN4545 revision 2 (as Pololu uses it): differs in 0x0E3 = 0x01 and 0x0E4 = 0x03.
AN4545_REV2_PRIVATE_SETTINGS: tuple[tuple[int, int], ...] = tuple(
    (a, {0x0E3: 0x01, 0x0E4: 0x03}.get(a, v)) for a, v in ST_API_PRIVATE_SETTINGS)
PRIVATE_SETTINGS = {"st-api": ST_API_PRIVATE_SETTINGS, "an4545-rev2": AN4545_REV2_PRIVATE_SETTINGS}

#: recommended public settings: GPIO1 interrupt output (active low), averaging period 48,
#: ALS gain/period, VHV repeat rate and one VHV calibration, range interrupt on new sample.
PUBLIC_SETTINGS: tuple[tuple[int, int], ...] = (
    (0x011, 0x10), (0x10A, 0x30), (0x03F, 0x46), (0x031, 0xFF), (0x040, 0x63), (0x02E, 0x01),
    (0x03E, 0x31), (0x014, 0x24),
)

#: RANGE_SCALER value for each range scaling factor
SCALER_VALUES = {1: 253, 2: 127, 3: 84}


class RangeStatus(enum.IntEnum):
    """Why a range is (not) valid: ``RESULT__RANGE_STATUS`` bits 7:4, plus handctl's 255
    for a sensor that did not answer (or has no fresh sample)."""

    VALID = 0
    VCSEL_CONTINUITY = 1
    VCSEL_WATCHDOG_TEST = 2
    VCSEL_WATCHDOG = 3
    PLL1_LOCK = 4
    PLL2_LOCK = 5
    EARLY_CONVERGENCE = 6
    MAX_CONVERGENCE = 7  # no target in range
    RANGE_IGNORE = 8
    RESERVED_9 = 9
    RESERVED_10 = 10
    SNR = 11  # ambient light too high
    RAW_UNDERFLOW = 12
    RAW_OVERFLOW = 13
    RANGE_UNDERFLOW = 14
    RANGE_OVERFLOW = 15
    NO_ANSWER = 255

    @property
    def is_system_error(self) -> bool:
        """Errors 1-5 are hardware faults (laser driver, PLL), not scene conditions."""
        return 1 <= self.value <= 5

    @property
    def no_target(self) -> bool:
        """Nothing (usable) in range: max convergence, range ignore, overflows."""
        return self in (RangeStatus.MAX_CONVERGENCE, RangeStatus.RANGE_IGNORE, RangeStatus.RAW_OVERFLOW,
                        RangeStatus.RANGE_OVERFLOW, RangeStatus.EARLY_CONVERGENCE)


@dataclass(frozen=True)
class StatusBlock:
    """``RESULT__RANGE_STATUS`` .. ``RESULT__INTERRUPT_STATUS_GPIO`` (0x04D..0x04F) decoded."""

    status: RangeStatus
    device_ready: bool
    range_interrupt: int  # 0 none, 1 low, 2 high, 3 out of window, 4 new sample ready
    error_interrupt: int  # 0 none, 1 laser safety, 2 PLL

    @property
    def sample_ready(self) -> bool:
        return self.range_interrupt != 0


@dataclass(frozen=True)
class RangeReading:
    """One range measurement.

    :ivar distance_mm: mm after scaling; ``nan`` unless ``valid``.
    :ivar raw: ``RESULT__RANGE_VAL`` as read (0..255, in scaled units).
    :ivar status: the reason code.
    :ivar timestamp: s, when it was read.
    """

    distance_mm: float
    raw: int
    status: RangeStatus
    timestamp: float = 0.0

    @property
    def valid(self) -> bool:
        return self.status is RangeStatus.VALID


def index_bytes(register: int) -> bytes:
    """The 16-bit big-endian register index.

    :raises ProtocolError: outside 0..0xFFFF.
    """
    if not isinstance(register, int) or not 0 <= register <= 0xFFFF:
        raise ProtocolError(f"VL6180X register index must be 0..0xFFFF, got {register!r}")
    return bytes((register >> 8, register & 0xFF))


def encode_write(register: int, data: bytes | bytearray | list[int]) -> bytes:
    """The bytes of a register write (index then data, auto-incrementing).

    :raises ProtocolError: bad index, empty data or a value outside 0..255.
    """
    try:
        payload = bytes(data)
    except (ValueError, TypeError) as exc:
        raise ProtocolError(f"register data must be bytes 0..255: {exc}") from exc
    if not payload:
        raise ProtocolError("a register write needs at least one data byte")
    return index_bytes(register) + payload


def decode_status_block(block: bytes) -> StatusBlock:
    """Decode the three bytes read from 0x04D (range status, ALS status, interrupt status).

    :raises ProtocolError: when ``block`` is not three bytes.
    """
    if len(block) != 3:
        raise ProtocolError(f"expected 3 status bytes from 0x04D, got {len(block)}")
    code = block[0] >> 4
    return StatusBlock(RangeStatus(code), bool(block[0] & 0x01), block[2] & 0x07, (block[2] >> 6) & 0x03)


def decode_reading(status: RangeStatus, value: int, scale: int = 1, timestamp: float = 0.0) -> RangeReading:
    """A reading from the status code and ``RESULT__RANGE_VAL``.

    :raises ProtocolError: value outside 0..255 or a scale other than 1, 2, 3.
    """
    if not 0 <= value <= 255:
        raise ProtocolError(f"RESULT__RANGE_VAL is one byte, got {value!r}")
    if scale not in SCALER_VALUES:
        raise ProtocolError(f"range scaling is 1, 2 or 3, got {scale!r}")
    distance = float(value * scale) if status is RangeStatus.VALID else math.nan
    return RangeReading(distance, value, RangeStatus(status), timestamp)


def group_settings(settings: tuple[tuple[int, int], ...]) -> list[tuple[int, bytes]]:
    """Merge settings that follow each other at consecutive addresses into one
    auto-increment write, keeping ST's order (fewer transactions, same register writes)."""
    groups: list[tuple[int, bytearray]] = []
    for addr, value in settings:
        if groups and groups[-1][0] + len(groups[-1][1]) == addr:
            groups[-1][1].append(value)
        else:
            groups.append((addr, bytearray([value])))
    return [(a, bytes(b)) for a, b in groups]


def period_register(period_ms: int) -> int:
    """``SYSRANGE__INTERMEASUREMENT_PERIOD`` for ``period_ms`` (10..2560, a multiple of 10).

    :raises ProtocolError: for any other period.
    """
    if not isinstance(period_ms, int) or period_ms % 10 or not 10 <= period_ms <= 2560:
        raise ProtocolError(f"inter-measurement period must be 10..2560 ms in steps of 10, got {period_ms!r}")
    return period_ms // 10 - 1


def offset_register(offset_mm: float, scale: int = 1) -> int:
    """``SYSRANGE__PART_TO_PART_RANGE_OFFSET`` byte for ``offset_mm`` at ``scale``.

    :raises ProtocolError: when the offset does not fit a signed byte (or is not finite).
    """
    if not math.isfinite(offset_mm):
        raise ProtocolError(f"offset must be a finite number of mm, got {offset_mm!r}")
    value = round(offset_mm / scale)
    if not -128 <= value <= 127:
        raise ProtocolError(f"offset {offset_mm} mm at {scale}x does not fit the signed offset register")
    return value & 0xFF
