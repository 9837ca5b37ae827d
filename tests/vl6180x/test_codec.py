"""Property tests of the pure VL6180X codec and the wire-clock arithmetic."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from handctl.drivers.i2c.bus import transaction_clocks
from handctl.drivers.vl6180x.buscost import PATTERNS, frame_cost
from handctl.drivers.vl6180x.codec import (
    ALS_INT_MODE,
    AN4545_REV2_PRIVATE_SETTINGS,
    ENABLE_EARLY_CONVERGENCE,
    GPIO_POLARITY,
    GPIO_SELECT,
    INT_CLEAR_ALL,
    RANGE_INT_MODE,
    REGISTERS,
    ST_API_PRIVATE_SETTINGS,
    SYSRANGE_MODE_SELECT,
    SYSRANGE_STARTSTOP,
    BitField,
    RangeStatus,
    Reg,
    decode_interrupt_status,
    decode_reading,
    decode_status_block,
    encode_write,
    group_settings,
    index_bytes,
    offset_register,
    period_register,
)
from handctl.errors import ProtocolError


# Datasheet vectors (DocID026171 section 6.2, RESULT__RANGE_STATUS: bits 7:4
# result__range_error_code, bit 0 result__range_device_ready; RESULT__INTERRUPT_STATUS_GPIO:
# bits 2:0 range, 5:3 ALS (4 = new sample ready), 7:6 error (1 laser safety, 2 PLL)).
@pytest.mark.parametrize("block,status,ready,range_int,error_int", [
    (b"\x01\x00\x04", RangeStatus.VALID, True, 4, 0),              # ready, new range sample
    (b"\x71\x00\x04", RangeStatus.MAX_CONVERGENCE, True, 4, 0),    # no target
    (b"\xf1\x00\x24", RangeStatus.RANGE_OVERFLOW, True, 4, 0),     # ALS new sample too (bits 5:3)
    (b"\xd0\x00\x00", RangeStatus.RAW_OVERFLOW, False, 0, 0),      # busy, nothing pending
    (b"\x31\x00\x44", RangeStatus.VCSEL_WATCHDOG, True, 4, 1),     # laser safety error
    (b"\x51\x00\x84", RangeStatus.PLL2_LOCK, True, 4, 2),          # PLL error
    (b"\xb1\x00\x01", RangeStatus.SNR, True, 1, 0),                # level-low threshold event
])
def test_status_block_datasheet_vectors(block, status, ready, range_int, error_int):
    s = decode_status_block(block)
    assert (s.status, s.device_ready, s.range_interrupt, s.error_interrupt) == (status, ready, range_int, error_int)
    assert decode_interrupt_status(block[2]) == (range_int, error_int)


@given(st.binary(min_size=3, max_size=3).filter(lambda b: b[0] >> 4 not in (9, 10)))
def test_status_block_decodes_every_byte_triple_within_the_field_ranges(block):
    s = decode_status_block(block)
    assert 0 <= s.range_interrupt <= 7 and 0 <= s.error_interrupt <= 3


def test_register_values_of_st_settings_and_commands_decode_as_documented():
    # protocol notes / ST recommended settings: 0x011 = 0x10 is "GPIO1 interrupt output,
    # active low"; 0x014 = 0x24 is "new sample ready (range and ambient)"; 0x015 = 0x07
    # clears all; SYSRANGE__START 0x01 single shot, 0x03 continuous.
    assert (GPIO_SELECT.get(0x10), GPIO_POLARITY.get(0x10)) == (8, 0)
    assert (RANGE_INT_MODE.get(0x24), ALS_INT_MODE.get(0x24)) == (4, 4)
    assert INT_CLEAR_ALL == 0x07
    assert SYSRANGE_STARTSTOP.put(1, SYSRANGE_MODE_SELECT.put(0)) == 0x01
    assert SYSRANGE_STARTSTOP.put(1, SYSRANGE_MODE_SELECT.put(1)) == 0x03
    # RANGE_CHECK_ENABLES reset value 0x11 (ECE and SNR on): clearing ECE gives 0x10
    assert ENABLE_EARLY_CONVERGENCE.put(0, 0x11) == 0x10


@given(st.integers(0, 7), st.integers(1, 8), st.integers(0, 255), st.integers(0, 255))
def test_bit_field_put_changes_only_its_bits(low, width, byte, value):
    if low + width > 8:
        with pytest.raises(ValueError):
            BitField(Reg.SYSRANGE__START, low, width, "x")
        return
    f = BitField(Reg.SYSRANGE__START, low, width, "x")
    if value > f.max:
        with pytest.raises(ProtocolError):
            f.put(value, byte)
        return
    out = f.put(value, byte)
    assert f.get(out) == value
    assert out & ~f.mask & 0xFF == byte & ~f.mask & 0xFF


@given(st.binary().filter(lambda b: len(b) != 3))
def test_status_block_wrong_length_is_a_protocol_error(block):
    with pytest.raises(ProtocolError):
        decode_status_block(block)


@given(st.integers(0, 15).filter(lambda c: c not in (9, 10)) | st.just(255), st.integers(0, 255), st.sampled_from([1, 2, 3]))
def test_reading_valid_only_for_code_0(code, value, scale):
    r = decode_reading(RangeStatus(code), value, scale)
    assert r.valid == (code == 0)
    assert r.raw == value
    if code == 0:
        assert r.distance_mm == value * scale
    else:
        assert math.isnan(r.distance_mm)


@given(st.integers())
def test_reading_value_outside_a_byte_raises(value):
    if 0 <= value <= 255:
        decode_reading(RangeStatus.VALID, value)
    else:
        with pytest.raises(ProtocolError):
            decode_reading(RangeStatus.VALID, value)


@given(st.integers(0, 0xFFFF), st.binary(min_size=1, max_size=40))
def test_write_encoding_big_endian_index(register, data):
    out = encode_write(register, data)
    assert (out[0] << 8 | out[1], out[2:]) == (register, data)
    assert index_bytes(register) == register.to_bytes(2, "big")


@given(st.integers().filter(lambda r: not 0 <= r <= 0xFFFF))
def test_index_out_of_range(register):
    with pytest.raises(ProtocolError):
        index_bytes(register)


def test_empty_write_and_bad_bytes_raise():
    with pytest.raises(ProtocolError):
        encode_write(0x18, b"")
    with pytest.raises(ProtocolError):
        encode_write(0x18, [256])


@given(st.lists(st.tuples(st.integers(0, 0x2FF), st.integers(0, 255)), max_size=40))
def test_grouped_settings_write_the_same_registers_in_the_same_order(settings):
    expanded = [(addr + i, b) for addr, data in group_settings(tuple(settings)) for i, b in enumerate(data)]
    assert expanded == list(settings)


def test_settings_revisions_differ_only_where_documented():
    assert len(ST_API_PRIVATE_SETTINGS) == 30
    diff = {a: (v1, v2) for (a, v1), (_, v2) in zip(ST_API_PRIVATE_SETTINGS, AN4545_REV2_PRIVATE_SETTINGS, strict=True) if v1 != v2}
    assert diff == {0x0E3: (0x00, 0x01), 0x0E4: (0x04, 0x03)}
    assert len(group_settings(ST_API_PRIVATE_SETTINGS)) < 30


@given(st.integers(-300, 3000))
def test_period_register(ms):
    if ms % 10 == 0 and 10 <= ms <= 2560:
        assert (period_register(ms) + 1) * 10 == ms
    else:
        with pytest.raises(ProtocolError):
            period_register(ms)


@given(st.floats(-400, 400, allow_nan=False), st.sampled_from([1, 2, 3]))
def test_offset_register_is_signed_scaled(offset, scale):
    value = round(offset / scale)
    if -128 <= value <= 127:
        byte = offset_register(offset, scale)
        assert (byte - 256 if byte > 127 else byte) == value
    else:
        with pytest.raises(ProtocolError):
            offset_register(offset, scale)


@given(st.sampled_from([math.nan, math.inf, -math.inf]), st.sampled_from([1, 2, 3]))
def test_offset_register_refuses_a_non_finite_offset(offset, scale):
    with pytest.raises(ProtocolError):
        offset_register(offset, scale)


def test_register_map_names_and_addresses_are_unique():
    assert len({r.address for r in REGISTERS}) == len(REGISTERS)
    assert {r.reg for r in REGISTERS} <= set(Reg)
    # datasheet addresses (DocID026171 section 6.1 register table)
    assert (Reg.RESULT__RANGE_STATUS, Reg.RESULT__INTERRUPT_STATUS_GPIO, Reg.RESULT__RANGE_VAL,
            Reg.I2C_SLAVE__DEVICE_ADDRESS) == (0x04D, 0x04F, 0x062, 0x212)
    assert (Reg.SYSRANGE__INTERMEASUREMENT_PERIOD, Reg.SYSALS__INTERMEASUREMENT_PERIOD) == (0x01B, 0x03E)


@given(st.integers(0, 64), st.integers(1, 64))
def test_transaction_clocks(n_w, n_r):
    assert transaction_clocks(n_w) == 2 + 9 * (n_w + 1)
    assert transaction_clocks(n_w, n_r) == transaction_clocks(n_w) + 1 + 9 * (n_r + 1)


def test_floor_figures_match_the_protocol_notes():
    # vl6180x.md: 10.9 ms Adafruit single shot, 5.4 ms continuous, 3.4 ms with GPIO1 ready.
    assert frame_cost("adafruit_single_shot")["wire_us"] == pytest.approx(10880)
    assert frame_cost("adafruit_single_shot")["transactions"] == 160
    assert frame_cost("continuous_status_range_clear")["wire_us"] == pytest.approx(5360)
    assert frame_cost("interrupt_pin_range_clear")["wire_us"] == pytest.approx(3440)
    with pytest.raises(KeyError):
        frame_cost("nope")
    assert set(PATTERNS) >= {"handctl_split", "handctl_block"}
