"""The serial bridge framing: vectors, round trip, byte soup, single-bit errors."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.drivers.bridge.framing import (
    MAX_PAYLOAD,
    Frame,
    FrameDecoder,
    cobs_decode,
    cobs_encode,
    crc16_ccitt_false,
    decode_frame,
    encode_frame,
)
from handctl.errors import ProtocolError


def _crc_bitwise(data: bytes) -> int:
    """Textbook bit-by-bit CRC-16/CCITT-FALSE, independent of binascii."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def test_crc_standard_check_value() -> None:
    assert crc16_ccitt_false(b"123456789") == 0x29B1
    assert crc16_ccitt_false(b"") == 0xFFFF


@given(st.binary(max_size=300))
def test_crc_matches_bitwise_reference(data: bytes) -> None:
    assert crc16_ccitt_false(data) == _crc_bitwise(data)


@pytest.mark.parametrize(
    ("raw", "stuffed"),
    [  # vectors from the COBS paper / Wikipedia examples
        (b"\x00", b"\x01\x01"),
        (b"\x00\x00", b"\x01\x01\x01"),
        (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
        (b"\x11\x22\x33\x44", b"\x05\x11\x22\x33\x44"),
        (b"\x11\x00\x00\x00", b"\x02\x11\x01\x01\x01"),
        (bytes(range(1, 255)), b"\xff" + bytes(range(1, 255)) + b"\x01"),
    ],
)
def test_cobs_vectors(raw: bytes, stuffed: bytes) -> None:
    assert cobs_encode(raw) == stuffed
    assert cobs_decode(stuffed) == raw


@given(st.binary(max_size=700))
def test_cobs_round_trip_has_no_zero(data: bytes) -> None:
    enc = cobs_encode(data)
    assert 0 not in enc
    assert cobs_decode(enc) == data


def test_frame_layout_is_documented_one() -> None:
    wire = encode_frame(0x21, 0x0102, b"\x00\x07", boot=5)
    assert wire[-1] == 0 and 0 not in wire[:-1]
    body = cobs_decode(wire[:-5])
    assert body == bytes([2, 0x21, 0x02, 0x01, 5, 2, 0x00, 0x07])  # version, type, seq LE, boot, length, payload
    trailer = wire[-5:-1]
    value = 0
    for b in trailer:
        assert b & 0x80
        value = (value << 7) | (b & 0x7F)
    assert value >> 12 == _crc_bitwise(wire[:-5]) and value & 0xFFF == len(wire) - 5


frames_st = st.builds(Frame, st.integers(0, 255), st.integers(0, 65535), st.binary(max_size=MAX_PAYLOAD),
                      st.integers(0, 255))


@given(frames_st)
def test_round_trip(frame: Frame) -> None:
    wire = encode_frame(frame.type, frame.seq, frame.payload, boot=frame.boot)
    assert decode_frame(wire[:-1]) == frame
    assert FrameDecoder().feed(wire) == [frame]


@given(st.lists(st.binary(max_size=MAX_PAYLOAD), max_size=8), st.data())
def test_round_trip_through_arbitrary_chunks(payloads: list[bytes], data: st.DataObject) -> None:
    stream = b"".join(encode_frame(7, i, p) for i, p in enumerate(payloads))
    cuts = sorted(data.draw(st.lists(st.integers(0, len(stream)), max_size=10)))
    dec = FrameDecoder()
    got = []
    for a, b in zip([0, *cuts], [*cuts, len(stream)]):
        got += dec.feed(stream[a:b])
    assert [f.payload for f in got] == payloads
    assert dec.stats.frames == len(payloads) and dec.stats.rejected == 0 and dec.stats.sequence_gaps == 0


@settings(max_examples=300)
@given(st.lists(st.binary(max_size=400), max_size=6))
def test_byte_soup_never_raises(chunks: list[bytes]) -> None:
    dec = FrameDecoder()
    for chunk in chunks:
        for frame in dec.feed(chunk):
            assert isinstance(frame, Frame)
    for chunk in chunks:
        for piece in chunk.split(b"\x00"):
            try:
                decode_frame(piece)
            except ProtocolError:
                pass


@settings(max_examples=400)
@given(frames_st, st.data())
def test_single_flipped_bit_is_never_accepted(frame: Frame, data: st.DataObject) -> None:
    wire = bytearray(encode_frame(frame.type, frame.seq, frame.payload, boot=frame.boot))
    bit = data.draw(st.integers(0, len(wire) * 8 - 1))
    wire[bit // 8] ^= 1 << (bit % 8)
    # whether the flip split the frame, merged it or stayed inside it, nothing gets through
    assert FrameDecoder().feed(bytes(wire)) == []


def test_every_single_bit_of_one_frame_is_caught_exhaustively() -> None:
    wire = encode_frame(0x20, 513, bytes([1, 0, 2, 128, 0, 0, 255, 64, 0]) * 3)
    for bit in range(len(wire) * 8):
        bad = bytearray(wire)
        bad[bit // 8] ^= 1 << (bit % 8)
        # followed by a good frame: a merged or split frame must not leak through, and the
        # next good frame is delivered unless the flip removed the delimiter between them
        good = encode_frame(0x20, 514, b"ok")
        got = FrameDecoder().feed(bytes(bad) + good)
        assert all(f.payload == b"ok" for f in got)
        assert len(got) == (0 if bad[-1] != 0 else 1)


def test_decoder_resyncs_after_corruption_and_counts() -> None:
    dec = FrameDecoder()
    good = [encode_frame(1, i, bytes([i]) * 4) for i in range(6)]
    broken = bytearray(good[2])
    broken[3] ^= 0x10  # damage inside frame 2
    stream = good[0] + good[1] + bytes(broken) + good[3] + good[3] + good[5] + b"\x01\x02\x03"
    got = dec.feed(stream)
    assert [f.seq for f in got] == [0, 1, 3, 5]
    assert dec.stats.crc_errors == 1
    assert dec.stats.duplicates == 1  # frame 3 twice
    assert dec.stats.sequence_gaps == 2  # 2 and 4 never arrived intact
    assert len(dec.errors) == 1 and isinstance(dec.errors[0], ProtocolError)


def test_truncated_frame_is_rejected_and_next_one_delivered() -> None:
    dec = FrameDecoder()
    a, b = encode_frame(1, 0, b"abcdef"), encode_frame(1, 1, b"ghij")
    got = dec.feed(a[:7] + b"\x00" + b)
    assert [f.payload for f in got] == [b"ghij"]
    assert dec.stats.malformed == 1


def test_oversize_run_is_discarded_up_to_the_next_delimiter() -> None:
    dec = FrameDecoder()
    got = dec.feed(b"\x55" * 2000 + b"\x00" + encode_frame(3, 9, b"x"))
    assert [f.seq for f in got] == [9]
    assert dec.stats.oversize == 1


def test_reset_type_restarts_sequence_without_a_gap() -> None:
    dec = FrameDecoder(reset_types=frozenset({2}))
    stream = encode_frame(1, 500, b"") + encode_frame(1, 501, b"") + encode_frame(2, 0, b"hello") + encode_frame(1, 1, b"")
    got = dec.feed(stream)
    assert [f.seq for f in got] == [500, 501, 0, 1]
    assert dec.stats.sequence_gaps == 0 and dec.stats.restarts == 1


def test_sequence_wraps_without_a_gap() -> None:
    dec = FrameDecoder()
    got = dec.feed(b"".join(encode_frame(1, s % 65536, b"") for s in range(65534, 65539)))
    assert len(got) == 5 and dec.stats.sequence_gaps == 0


@pytest.mark.parametrize(("kw", "match"), [({"frame_type": 256}, "type"), ({"seq": 65536}, "sequence"),
                                           ({"payload": bytes(256)}, "payload")])
def test_encode_refuses_out_of_range_fields(kw: dict, match: str) -> None:
    args = {"frame_type": 1, "seq": 0, "payload": b""} | kw
    with pytest.raises(ProtocolError, match=match):
        encode_frame(args["frame_type"], args["seq"], args["payload"])


def test_unknown_version_is_rejected() -> None:
    wire = encode_frame(1, 0, b"", version=1)  # version 1 had no boot byte: never misread it
    with pytest.raises(ProtocolError, match="version"):
        decode_frame(wire[:-1])


def test_a_repeated_reset_frame_is_a_duplicate_not_a_second_restart() -> None:
    dec = FrameDecoder(reset_types=frozenset({2}))
    hello = encode_frame(2, 0, b"hello")
    got = dec.feed(encode_frame(1, 40, b"") + hello + hello + encode_frame(1, 1, b""))
    assert [f.seq for f in got] == [40, 0, 1]
    assert dec.stats.duplicates == 1 and dec.stats.restarts == 1


def test_a_frame_far_behind_under_the_same_boot_is_stale_not_a_restart() -> None:
    # issue 11 item 9: old frames are not new. 1000 frames in, a copy of frame 3 arrives
    dec = FrameDecoder(reset_types=frozenset({2}))
    stream = b"".join(encode_frame(0x20, s, bytes([s & 0xFF]), boot=7) for s in range(1000))
    assert len(dec.feed(stream)) == 1000
    got = dec.feed(encode_frame(0x20, 3, b"\x03", boot=7) + encode_frame(0x20, 1000, b"new", boot=7))
    assert [f.seq for f in got] == [1000]
    assert dec.stats.stale == 1 and dec.stats.restarts == 0 and dec.stats.sequence_gaps == 0


def test_a_new_boot_counter_is_a_restart_even_without_a_hello() -> None:
    dec = FrameDecoder(reset_types=frozenset({2}))
    got = dec.feed(encode_frame(0x20, 500, b"", boot=7) + encode_frame(0x03, 0, b"ack", boot=8)
                   + encode_frame(0x20, 1, b"", boot=8))
    assert [(f.boot, f.seq) for f in got] == [(7, 500), (8, 0), (8, 1)]
    assert dec.stats.restarts == 1 and dec.stats.stale == 0 and dec.stats.sequence_gaps == 0


def test_a_hello_that_continues_the_sequence_is_not_a_restart() -> None:
    # the answer to an IDENTIFY from the same boot: just the next frame
    dec = FrameDecoder(reset_types=frozenset({2}))
    got = dec.feed(encode_frame(0x20, 40, b"", boot=3) + encode_frame(2, 41, b"hello", boot=3))
    assert len(got) == 2 and dec.stats.restarts == 0


@settings(max_examples=200)
@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 65535)), min_size=1, max_size=60))
def test_property_delivered_frames_never_go_back_within_one_boot(headers: list[tuple[int, int]]) -> None:
    # whatever order frames arrive in, a receiver never delivers one that lies behind the
    # newest delivered frame of the same boot (stale and duplicate frames are dropped), and
    # counts every frame it was given exactly once
    dec = FrameDecoder(reset_types=frozenset({2}))
    delivered = []
    for boot, seq in headers:
        delivered += dec.feed(encode_frame(0x20, seq, b"", boot=boot))
    s = dec.stats
    assert s.frames == len(delivered) and s.frames + s.duplicates + s.stale == len(headers)
    for prev, cur in zip(delivered, delivered[1:]):
        if cur.boot == prev.boot:
            assert 0 < (cur.seq - prev.seq) % 65536 < 32768  # forward only


def test_a_frame_of_an_earlier_boot_is_stale_unless_it_is_a_hello() -> None:
    dec = FrameDecoder(reset_types=frozenset({2}))
    got = dec.feed(encode_frame(0x20, 500, b"", boot=5) + encode_frame(0x20, 0, b"", boot=6)  # rebooted
                   + encode_frame(0x20, 501, b"", boot=5)  # replayed from boot 5: old, not a second reboot
                   + encode_frame(0x20, 1, b"", boot=6))
    assert [(f.boot, f.seq) for f in got] == [(5, 500), (6, 0), (6, 1)]
    assert dec.stats.stale == 1 and dec.stats.restarts == 1
    # a reflashed bridge (EEPROM erased) announces itself with a HELLO of a lower counter
    got = dec.feed(encode_frame(2, 0, b"hello", boot=0) + encode_frame(0x20, 1, b"", boot=0))
    assert [(f.boot, f.seq) for f in got] == [(0, 0), (0, 1)] and dec.stats.restarts == 2
