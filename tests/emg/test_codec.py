"""EMG bridge message set: the documented wire table (docs/backends/emg.md), byte by byte."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from handctl.drivers.bridge.framing import FrameDecoder, encode_frame
from handctl.drivers.emg.codec import EMGConfigure, EMGLayout, EMGProtocol, packets_to_counts
from handctl.errors import ProtocolError

P = EMGProtocol()


def test_layout_bytes_follow_the_table() -> None:
    # offsets and types as docs/backends/emg.md lists them, packed independently
    expected = bytes([1, 16]) + struct.pack("<I", 2_500_000) + struct.pack("<H", 30000) + struct.pack("<H", 250) \
        + bytes([64, 4, 1, 2, 4, 8])
    assert P.encode_layout(EMGLayout()) == expected
    assert expected.hex(" ") == "01 10 a0 25 26 00 30 75 fa 00 40 04 01 02 04 08"  # the doc's worked example
    assert P.decode_layout(expected) == EMGLayout()


def test_worked_example_frame() -> None:
    payload = P.encode_samples(1000, 16, 0, np.array([[1], [-2], [300], [-32768]]))
    assert payload.hex(" ") == "e8 03 00 00 10 00 00 00 00 04 01 00 fe ff 2c 01 00 80"
    wire = encode_frame(P.EMG_SAMPLES, 5, payload)
    # bridge protocol v2 (boot counter 0 in the header); firmware/build/decode_stdin, the C side, decodes
    # these bytes to type 0x30, seq 5, boot 0 and the payload above
    assert wire.hex(" ") == "04 02 30 05 01 04 12 e8 03 01 02 10 01 01 01 03 04 01 05 fe ff 2c 01 02 80 cf d3 80 99 00"
    (frame,) = FrameDecoder().feed(wire)
    pkt = P.decode_samples(frame.payload, EMGLayout())
    assert (pkt.tick, pkt.first_sample, pkt.status) == (1000, 16, 0)
    assert pkt.counts[:, 0].tolist() == [1, -2, 300, -32768]


def test_configure_bytes() -> None:
    assert P.encode_configure(EMGConfigure(500, 16, 2)) == bytes.fromhex("f4011002")
    assert P.decode_configure(bytes.fromhex("f4011002")) == EMGConfigure(500, 16, 2)


def test_volts_per_count_from_the_front_end() -> None:
    # 2.5 V over 2**15 counts, divided by the Y03's gain of 300
    assert EMGLayout().volts_per_count(1) == pytest.approx(2.5 / 32768 / 300)


@pytest.mark.parametrize("bad", [b"", bytes(11), bytes.fromhex("00 10 a0 25 26 00 30 75 fa 00 40 01 01"),
                                 bytes.fromhex("01 10 a0 25 26 00 30 75 fa 00 40 02 01")])
def test_bad_layouts_raise(bad: bytes) -> None:
    with pytest.raises(ProtocolError):
        P.decode_layout(bad)


def test_bad_samples_raise() -> None:
    lay = EMGLayout(channels=2)
    good = P.encode_samples(0, 0, 0, np.zeros((3, 2), int))
    with pytest.raises(ProtocolError):
        P.decode_samples(good[:-1], lay)
    with pytest.raises(ProtocolError):
        P.decode_samples(good[:8] + b"\x04" + good[9:], lay)  # reserved status bit
    with pytest.raises(ProtocolError):
        P.decode_samples(P.encode_samples(0, 0, 0, np.full((1, 2), 3000)), EMGLayout(channels=2, adc_bits=12))


layouts = st.builds(EMGLayout, channels=st.integers(1, 16), adc_bits=st.integers(2, 16),
                    vref_uv=st.integers(1, 2**32 - 1), front_end_gain_x100=st.integers(1, 65535),
                    min_sample_period_us=st.integers(250, 1000), max_samples_per_packet=st.integers(1, 255),
                    pga_gains=st.lists(st.integers(1, 255), min_size=1, max_size=8).map(tuple))


@given(layouts)
def test_layout_round_trip(layout: EMGLayout) -> None:
    assert P.decode_layout(P.encode_layout(layout)) == layout


@given(st.integers(1, 8).flatmap(lambda ch: st.tuples(
    st.just(ch), st.lists(st.lists(st.integers(-32768, 32767), min_size=ch, max_size=ch),
                          min_size=1, max_size=122 // ch))),
       st.integers(0, 2**32 - 1), st.integers(0, 2**32 - 1), st.sampled_from([0, 1, 2, 3]))
def test_samples_round_trip_and_batch_decode(data: tuple[int, list[list[int]]], tick: int, first: int, status: int) -> None:
    ch, rows = data
    counts = np.array(rows, np.int64)
    payload = P.encode_samples(tick, first, status, counts)
    pkt = P.decode_samples(payload, EMGLayout(channels=ch))
    assert (pkt.tick, pkt.first_sample, pkt.status) == (tick, first, status)
    np.testing.assert_array_equal(pkt.counts, counts)
    head, many = packets_to_counts([payload, payload], ch)
    assert head[1].tolist() == [tick, first, status, len(rows)]
    np.testing.assert_array_equal(many[1], counts)


@given(st.binary(max_size=300))
def test_decode_never_raises_anything_but_protocol_error(blob: bytes) -> None:
    for decode in (P.decode_layout, lambda b: P.decode_samples(b, EMGLayout(channels=2))):
        try:
            decode(blob)
        except ProtocolError:
            pass
