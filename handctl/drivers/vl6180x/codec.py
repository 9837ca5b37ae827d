"""VL6180X register map and bit fields as data, ST's settings tables and the pure result codec.

Nothing here does I/O: the codec turns register bytes into typed readings and raises
:class:`~handctl.errors.ProtocolError` (only) for malformed input, so it can be fuzzed.
Names follow the datasheet (DocID026171 section 6, "Device registers"); addresses are
16-bit, big-endian on the wire.

Registers are :class:`Reg` members (an ``IntEnum``, so a misspelt name is an error for
mypy and at import, not a silent ``AttributeError`` at run time); bit fields are
:class:`BitField` values (register, lowest bit, width: the Adafruit ``RWBits`` idea), and
every mask in the drivers and the model comes from one of them.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from ...errors import ConfigError, ProtocolError

__all__ = [
    "Reg", "Register", "REGISTERS", "BitField", "RangeStatus", "RangeReading", "StatusBlock",
    "ST_API_PRIVATE_SETTINGS", "AN4545_REV2_PRIVATE_SETTINGS", "PRIVATE_SETTINGS", "PUBLIC_SETTINGS",
    "SCALER_VALUES", "RANGE_LIMIT_MM", "MODEL_ID_VALUE", "DEFAULT_ADDRESS", "NEW_SAMPLE_READY",
    "FRESH_OUT_OF_RESET", "SYSRANGE_STARTSTOP", "SYSRANGE_MODE_SELECT", "RANGE_DEVICE_READY",
    "RANGE_ERROR_CODE", "INT_RANGE", "INT_ALS", "INT_ERROR", "INT_CLEAR_SIG", "INT_CLEAR_ALL",
    "RANGE_INT_MODE", "ALS_INT_MODE", "GPIO_SELECT", "GPIO_POLARITY", "ENABLE_EARLY_CONVERGENCE",
    "ENABLE_RANGE_IGNORE", "ENABLE_SNR", "HISTORY_BUFFER_ENABLE", "HISTORY_BUFFER_MODE",
    "HISTORY_BUFFER_CLEAR", "I2C_SLAVE_ADDRESS", "ALS_GAIN_LIGHT",
    "index_bytes", "encode_write", "decode_status_block", "decode_interrupt_status", "decode_reading",
    "group_settings", "period_register", "offset_register",
]

MODEL_ID_VALUE = 0xB4
DEFAULT_ADDRESS = 0x29


class Reg(enum.IntEnum):
    """Register addresses under their datasheet names (DocID026171 section 6.2)."""

    IDENTIFICATION__MODEL_ID = 0x000
    SYSTEM__MODE_GPIO0 = 0x010
    SYSTEM__MODE_GPIO1 = 0x011
    SYSTEM__HISTORY_CTRL = 0x012
    SYSTEM__INTERRUPT_CONFIG_GPIO = 0x014
    SYSTEM__INTERRUPT_CLEAR = 0x015
    SYSTEM__FRESH_OUT_OF_RESET = 0x016
    SYSRANGE__START = 0x018
    SYSRANGE__THRESH_HIGH = 0x019
    SYSRANGE__THRESH_LOW = 0x01A
    SYSRANGE__INTERMEASUREMENT_PERIOD = 0x01B
    SYSRANGE__MAX_CONVERGENCE_TIME = 0x01C
    SYSRANGE__CROSSTALK_VALID_HEIGHT = 0x021
    SYSRANGE__EARLY_CONVERGENCE_ESTIMATE = 0x022
    SYSRANGE__PART_TO_PART_RANGE_OFFSET = 0x024
    SYSRANGE__RANGE_IGNORE_THRESHOLD = 0x026
    SYSRANGE__MAX_AMBIENT_LEVEL_MULT = 0x02C
    SYSRANGE__RANGE_CHECK_ENABLES = 0x02D
    SYSRANGE__VHV_RECALIBRATE = 0x02E
    SYSRANGE__VHV_REPEAT_RATE = 0x031
    SYSALS__START = 0x038
    SYSALS__INTERMEASUREMENT_PERIOD = 0x03E
    SYSALS__ANALOGUE_GAIN = 0x03F
    SYSALS__INTEGRATION_PERIOD = 0x040
    RESULT__RANGE_STATUS = 0x04D
    RESULT__ALS_STATUS = 0x04E
    RESULT__INTERRUPT_STATUS_GPIO = 0x04F
    RESULT__ALS_VAL = 0x050
    RESULT__HISTORY_BUFFER = 0x052
    RESULT__RANGE_VAL = 0x062
    RESULT__RANGE_RAW = 0x064
    RESULT__RANGE_RETURN_RATE = 0x066
    RANGE_SCALER = 0x096
    READOUT__AVERAGING_SAMPLE_PERIOD = 0x10A
    I2C_SLAVE__DEVICE_ADDRESS = 0x212
    INTERLEAVED_MODE__ENABLE = 0x2A3


@dataclass(frozen=True)
class Register:
    """One register: its address, width in bytes and what it holds."""

    reg: Reg
    width: int = 1
    doc: str = ""

    @property
    def name(self) -> str:
        return self.reg.name

    @property
    def address(self) -> int:
        return int(self.reg)


REGISTERS: tuple[Register, ...] = (
    Register(Reg.IDENTIFICATION__MODEL_ID, 1, "0xB4"),
    Register(Reg.SYSTEM__MODE_GPIO0, 1, "GPIO0 function (chip enable by default)"),
    Register(Reg.SYSTEM__MODE_GPIO1, 1, "0x10 = interrupt output, active low"),
    Register(Reg.SYSTEM__HISTORY_CTRL, 1, "bit0 enable, bit1 ALS mode, bit2 clear"),
    Register(Reg.SYSTEM__INTERRUPT_CONFIG_GPIO, 1, "bits 2:0 range: 4 = new sample ready"),
    Register(Reg.SYSTEM__INTERRUPT_CLEAR, 1, "bit0 range, bit1 ALS, bit2 error"),
    Register(Reg.SYSTEM__FRESH_OUT_OF_RESET, 1, "1 after boot; written 0 after the settings"),
    Register(Reg.SYSRANGE__START, 1, "bit0 start/stop (auto-cleared), bit1 continuous"),
    Register(Reg.SYSRANGE__THRESH_HIGH, 1, "mm (scaled)"),
    Register(Reg.SYSRANGE__THRESH_LOW, 1, "mm (scaled)"),
    Register(Reg.SYSRANGE__INTERMEASUREMENT_PERIOD, 1, "(value + 1) x 10 ms"),
    Register(Reg.SYSRANGE__MAX_CONVERGENCE_TIME, 1, "ms"),
    Register(Reg.SYSRANGE__CROSSTALK_VALID_HEIGHT, 1, "mm"),
    Register(Reg.SYSRANGE__EARLY_CONVERGENCE_ESTIMATE, 2, "Mcps, 9.7 fixed point"),
    Register(Reg.SYSRANGE__PART_TO_PART_RANGE_OFFSET, 1, "signed, mm / scale"),
    Register(Reg.SYSRANGE__RANGE_IGNORE_THRESHOLD, 2, "Mcps, 9.7 fixed point"),
    Register(Reg.SYSRANGE__MAX_AMBIENT_LEVEL_MULT, 1, "4.4 fixed point"),
    Register(Reg.SYSRANGE__RANGE_CHECK_ENABLES, 1, "bit0 early convergence, bit1 ignore, bit4 SNR"),
    Register(Reg.SYSRANGE__VHV_RECALIBRATE, 1, ""),
    Register(Reg.SYSRANGE__VHV_REPEAT_RATE, 1, ""),
    Register(Reg.SYSALS__START, 1, "bit0 start/stop, bit1 continuous"),
    Register(Reg.SYSALS__INTERMEASUREMENT_PERIOD, 1, ""),
    Register(Reg.SYSALS__ANALOGUE_GAIN, 1, "bits 2:0 light channel gain"),
    Register(Reg.SYSALS__INTEGRATION_PERIOD, 2, "ms - 1"),
    Register(Reg.RESULT__RANGE_STATUS, 1, "bits 7:4 error code, bit0 device ready"),
    Register(Reg.RESULT__ALS_STATUS, 1, ""),
    Register(Reg.RESULT__INTERRUPT_STATUS_GPIO, 1, "bits 2:0 range, 5:3 ALS, 7:6 error"),
    Register(Reg.RESULT__ALS_VAL, 2, "counts"),
    Register(Reg.RESULT__HISTORY_BUFFER, 16, "range history, newest first"),
    Register(Reg.RESULT__RANGE_VAL, 1, "mm x scale"),
    Register(Reg.RESULT__RANGE_RAW, 1, "before the offset"),
    Register(Reg.RESULT__RANGE_RETURN_RATE, 2, "Mcps, 9.7 fixed point"),
    Register(Reg.RANGE_SCALER, 2, "253 / 127 / 84 for 1x / 2x / 3x"),
    Register(Reg.READOUT__AVERAGING_SAMPLE_PERIOD, 1, "default 48"),
    Register(Reg.I2C_SLAVE__DEVICE_ADDRESS, 1, "7-bit address"),
    Register(Reg.INTERLEAVED_MODE__ENABLE, 1, "0"),
)


@dataclass(frozen=True)
class BitField:
    """A field of a one-byte register: ``width`` bits from ``lowest_bit`` up.

    :ivar reg: the register holding it.
    :ivar lowest_bit: 0..7.
    :ivar width: 1..8 bits.
    :ivar name: the datasheet's name of the field.
    """

    reg: Reg
    lowest_bit: int
    width: int
    name: str

    def __post_init__(self) -> None:
        if not (0 <= self.lowest_bit and 1 <= self.width and self.lowest_bit + self.width <= 8):
            raise ConfigError(f"{self.name}: bits {self.lowest_bit}+{self.width} do not fit a byte")

    @property
    def mask(self) -> int:
        """The field's bits in place in the register byte."""
        return ((1 << self.width) - 1) << self.lowest_bit

    @property
    def max(self) -> int:
        """The largest value the field holds."""
        return (1 << self.width) - 1

    def get(self, byte: int) -> int:
        """The field's value in the register byte ``byte``."""
        return (byte >> self.lowest_bit) & self.max

    def put(self, value: int, byte: int = 0) -> int:
        """``byte`` with the field set to ``value`` (other bits kept).

        :raises ProtocolError: when ``value`` does not fit the field.
        """
        if not 0 <= value <= self.max:
            raise ProtocolError(f"{self.name} holds 0..{self.max}, got {value!r}")
        return (byte & ~self.mask & 0xFF) | (value << self.lowest_bit)


# Fields, with the datasheet's names (DocID026171 section 6.2).
GPIO_SELECT = BitField(Reg.SYSTEM__MODE_GPIO1, 1, 4, "gpio_select")  # 8 = interrupt output
GPIO_POLARITY = BitField(Reg.SYSTEM__MODE_GPIO1, 5, 1, "gpio_polarity")  # 0 active low
HISTORY_BUFFER_ENABLE = BitField(Reg.SYSTEM__HISTORY_CTRL, 0, 1, "history_buffer_enable")
HISTORY_BUFFER_MODE = BitField(Reg.SYSTEM__HISTORY_CTRL, 1, 1, "history_buffer_mode")  # 1 = ALS
HISTORY_BUFFER_CLEAR = BitField(Reg.SYSTEM__HISTORY_CTRL, 2, 1, "history_buffer_clear")
RANGE_INT_MODE = BitField(Reg.SYSTEM__INTERRUPT_CONFIG_GPIO, 0, 3, "range_int_mode")
ALS_INT_MODE = BitField(Reg.SYSTEM__INTERRUPT_CONFIG_GPIO, 3, 3, "als_int_mode")
INT_CLEAR_SIG = BitField(Reg.SYSTEM__INTERRUPT_CLEAR, 0, 3, "int_clear_sig")  # bit0 range, 1 ALS, 2 error
FRESH_OUT_OF_RESET = BitField(Reg.SYSTEM__FRESH_OUT_OF_RESET, 0, 1, "fresh_out_of_reset")
SYSRANGE_STARTSTOP = BitField(Reg.SYSRANGE__START, 0, 1, "sysrange__startstop")  # auto-cleared
SYSRANGE_MODE_SELECT = BitField(Reg.SYSRANGE__START, 1, 1, "sysrange__mode_select")  # 1 continuous
ENABLE_EARLY_CONVERGENCE = BitField(Reg.SYSRANGE__RANGE_CHECK_ENABLES, 0, 1, "enable_early_convergence_estimate")
ENABLE_RANGE_IGNORE = BitField(Reg.SYSRANGE__RANGE_CHECK_ENABLES, 1, 1, "enable_range_ignore")
ENABLE_SNR = BitField(Reg.SYSRANGE__RANGE_CHECK_ENABLES, 4, 1, "enable_max_ambient_level_mult")
ALS_GAIN_LIGHT = BitField(Reg.SYSALS__ANALOGUE_GAIN, 0, 3, "sysals__analogue_gain_light")
RANGE_DEVICE_READY = BitField(Reg.RESULT__RANGE_STATUS, 0, 1, "result__range_device_ready")
RANGE_ERROR_CODE = BitField(Reg.RESULT__RANGE_STATUS, 4, 4, "result__range_error_code")
INT_RANGE = BitField(Reg.RESULT__INTERRUPT_STATUS_GPIO, 0, 3, "result_int_range_gpio")
INT_ALS = BitField(Reg.RESULT__INTERRUPT_STATUS_GPIO, 3, 3, "result_int_als_gpio")
INT_ERROR = BitField(Reg.RESULT__INTERRUPT_STATUS_GPIO, 6, 2, "result_int_error_gpio")
I2C_SLAVE_ADDRESS = BitField(Reg.I2C_SLAVE__DEVICE_ADDRESS, 0, 7, "i2c_slave__device_address")

#: interrupt mode / status value "new sample ready" (range_int_mode, result_int_range_gpio)
NEW_SAMPLE_READY = 4
#: SYSTEM__INTERRUPT_CLEAR value clearing the range, ALS and error interrupts
INT_CLEAR_ALL = INT_CLEAR_SIG.mask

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

#: Farthest distance (mm) the chip ranges at each scaling factor before reporting an
#: overflow (error 13 raw / 15 final, RESULT__RANGE_VAL 255). 1x: AN4545 Rev 1 Table 1,
#: "range overflow occurs typically around 200 mm" (valid results 0-200). 2x and 3x: the
#: hardware limit at scale in ST's VL6180x API (``UpperLimitLookUP = {185, 370, 580}`` in
#: vl6180x_api.c; its 1x entry, 185, is a conservative clip of the same ~200 mm).
RANGE_LIMIT_MM = {1: 200, 2: 370, 3: 580}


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


def decode_interrupt_status(byte: int) -> tuple[int, int]:
    """``(range interrupt, error interrupt)`` from RESULT__INTERRUPT_STATUS_GPIO (0x04F)."""
    return INT_RANGE.get(byte), INT_ERROR.get(byte)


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
    range_int, error_int = decode_interrupt_status(block[2])
    return StatusBlock(RangeStatus(RANGE_ERROR_CODE.get(block[0])), bool(RANGE_DEVICE_READY.get(block[0])),
                       range_int, error_int)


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
