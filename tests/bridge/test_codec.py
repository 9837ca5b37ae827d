"""Bridge message payloads and the device-tick to host-clock mapping."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from handctl.drivers.bridge.codec import Ack, AckStatus, Hello
from handctl.drivers.bridge.link import TickMapper
from handctl.drivers.fsrband.codec import FSRBandLayout, FSRBandProtocol
from handctl.drivers.semglove.codec import GloveLayout, GloveState, SEMGloveProtocol
from handctl.errors import ProtocolError

FSR, GLOVE = FSRBandProtocol(), SEMGloveProtocol()
LAYOUT = FSRBandLayout((8, 4))


def test_payload_round_trips() -> None:
    hello = Hello(1, (2, 7), 1_000_000, "AB12", FSR.encode_layout(LAYOUT))
    assert FSR.decode_hello(FSR.encode_hello(hello)) == hello
    assert FSR.decode_layout(hello.layout) == LAYOUT
    assert FSR.decode_ack(FSR.encode_ack(Ack(65535, AckStatus.OUT_OF_RANGE, 1234))) == Ack(65535, AckStatus.OUT_OF_RANGE, 1234)
    counts = np.arange(12) * 300
    s = FSR.decode_samples(FSR.encode_samples(2**32 - 1, np.array([100, 4000]), counts), LAYOUT)
    assert s.tick == 2**32 - 1 and s.vin_mv.tolist() == [100, 4000] and s.counts.tolist() == counts.tolist()
    state = GloveState(7, True, False, True, 500, 420, np.array([1, 2, 65535]))
    back = GLOVE.decode_state(GLOVE.encode_state(state), GloveLayout())
    assert (back.enabled, back.watchdog_tripped, back.sensor_fault, back.applied_permille) == (True, False, True, 420)
    assert back.force_mn.tolist() == [1, 2, 65535]


def test_samples_layout_is_the_documented_one() -> None:
    payload = FSR.encode_samples(0x01020304, np.array([100, 200]), np.arange(12))
    assert payload[:4] == bytes([4, 3, 2, 1]) and payload[4:8] == bytes([100, 0, 200, 0]) and len(payload) == 32


@given(st.binary(max_size=80))
def test_payload_decoders_raise_only_protocol_errors(payload: bytes) -> None:
    decoders = [FSR.decode_hello, FSR.decode_ack, FSR.decode_layout, FSR.decode_start_stream, FSR.decode_set_excitation,
                lambda p: FSR.decode_samples(p, LAYOUT), GLOVE.decode_layout, GLOVE.decode_enable, GLOVE.decode_set_assist,
                lambda p: GLOVE.decode_state(p, GloveLayout())]
    for decode in decoders:
        try:
            decode(payload)
        except ProtocolError:
            pass


@given(st.integers(-(2**40), 2**40))
def test_payload_encoders_raise_only_protocol_errors(value: int) -> None:
    # a value that does not fit its wire field is a ProtocolError, never struct.error
    encoders = [GLOVE.encode_set_assist, lambda v: GLOVE.encode_enable(500, v), lambda v: GLOVE.encode_enable(v, 100),
                FSR.encode_start_stream, lambda v: FSR.encode_set_excitation(0, v),
                lambda v: FSR.encode_ack(Ack(v, AckStatus.OK, 0))]
    for encode in encoders:
        try:
            encode(value)
        except ProtocolError:
            pass


def test_counts_beyond_the_adc_are_refused() -> None:
    with pytest.raises(ProtocolError, match="12-bit"):
        FSR.decode_samples(FSR.encode_samples(0, np.array([0, 0]), np.full(12, 4096)), LAYOUT)


def test_tick_mapper_unwraps_the_32_bit_counter() -> None:
    m = TickMapper(1_000_000)
    start = 2**32 - 2500  # 2.5 ms before the wrap
    ticks = [(start + 1000 * k) % 2**32 for k in range(6)]
    stamps = m.to_host(ticks, [10.0 + 0.001 * k for k in range(6)])
    assert np.diff(stamps) == pytest.approx([0.001] * 5)


def test_tick_mapper_keeps_spacing_of_a_late_batch_and_never_stamps_after_arrival() -> None:
    m = TickMapper(1000)
    # 50 frames 1 ms apart that all arrive together at t = 5.0 (the newest one on time)
    stamps = m.to_host(list(range(50)), [5.0] * 50)
    assert stamps[-1] == pytest.approx(5.0) and np.diff(stamps) == pytest.approx([0.001] * 49)
    # tick 60 is 11 ms after tick 49; arriving 3 ms late it is stamped at its tick time
    # (plus at most the 200 ppm drift allowance), not at its arrival
    assert m.to_host([60], [5.014])[0] == pytest.approx(5.011, abs=1e-5)


def test_tick_mapper_follows_a_slow_device_crystal() -> None:
    m = TickMapper(1000, drift_ppm=200)
    # the device clock runs 100 ppm slow: its ticks fall behind host time
    host = np.arange(0, 600.0, 0.5)
    ticks = np.rint(host * 1000 * (1 - 100e-6)).astype(int)
    errors = [m.to_host([int(k)], [float(h)])[0] - h for k, h in zip(ticks, host)]
    assert abs(errors[-1]) < 0.002  # 60 ms of accumulated drift absorbed to within 2 ms
