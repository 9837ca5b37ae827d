"""The faster framing code against the code it replaced (``framing_reference.py``, unchanged):
the same frames, counters and errors for any bytes in any chunks."""

from __future__ import annotations

import random

from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.drivers.bridge import framing as fast
from handctl.errors import ProtocolError

from . import framing_reference as ref


def _wire(rng: random.Random, n: int) -> bytes:
    """Frames of every size (0xFF COBS blocks included), some damaged, some merged, noise between."""
    out = bytearray()
    for seq in range(n):
        size = rng.choice([0, 1, 7, 32, 253, 254, 255, rng.randrange(256)])
        payload = bytes(rng.choice([0, 0, 1, 0x80, 0xFF, rng.randrange(256)]) for _ in range(size))
        wire = bytearray(ref.encode_frame(rng.randrange(256), seq % 65536, payload, boot=rng.randrange(3)))
        roll = rng.random()
        if roll < 0.1:
            wire[rng.randrange(len(wire))] ^= 1 << rng.randrange(8)
        elif roll < 0.15:
            del wire[rng.randrange(len(wire))]
        elif roll < 0.18:
            wire = wire * 2
        elif roll < 0.2:
            wire = bytearray(rng.randrange(1, 256) for _ in range(rng.randrange(300, 700))) + wire
        out += wire
    return bytes(out)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32), frames=st.integers(0, 60), cuts=st.lists(st.integers(0, 20000), max_size=30))
def test_feed_is_the_reference_for_any_wire_and_any_chunking(seed: int, frames: int, cuts: list[int]) -> None:
    wire = _wire(random.Random(seed), frames)
    edges = [0, *sorted(min(c, len(wire)) for c in cuts), len(wire)]
    a, b = ref.FrameDecoder(reset_types=frozenset({1})), fast.FrameDecoder(reset_types=frozenset({1}))
    for lo, hi in zip(edges, edges[1:]):
        want, got = a.feed(wire[lo:hi]), b.feed(wire[lo:hi])
        assert [vars(f) for f in want] == [vars(f) for f in got]
    assert a.stats.as_dict() == b.stats.as_dict()
    assert [(type(e).__name__, str(e)) for e in a.errors] == [(type(e).__name__, str(e)) for e in b.errors]


@settings(max_examples=300, deadline=None)
@given(piece=st.binary(max_size=300))
def test_decode_frame_is_the_reference_for_any_piece(piece: bytes) -> None:
    def outcome(decode) -> object:  # type: ignore[no-untyped-def]
        try:
            return vars(decode(piece))
        except ProtocolError as exc:
            return type(exc).__name__, str(exc)
    assert outcome(fast.decode_frame) == outcome(ref.decode_frame)


@settings(max_examples=200, deadline=None)
@given(payload=st.binary(max_size=255), flip=st.integers(0, 10**6))
def test_decode_of_real_and_damaged_frames_is_the_reference(payload: bytes, flip: int) -> None:
    wire = bytearray(ref.encode_frame(0x20, 7, payload, boot=1)[:-1])
    for piece in (bytes(wire), bytes(wire[: flip % len(wire)] + wire[flip % len(wire) + 1:])):
        for decode in (fast.decode_frame, ref.decode_frame):
            try:
                result: object = vars(decode(piece))
            except ProtocolError as exc:
                result = (type(exc).__name__, str(exc))
            if decode is fast.decode_frame:
                got = result
            else:
                assert got == result


@settings(max_examples=500, deadline=None)
@given(data=st.one_of(st.binary(min_size=1, max_size=300).map(lambda b: bytes(x or 1 for x in b)),
                      st.binary(max_size=300).map(ref.cobs_encode)))
def test_cobs_decode_of_zero_free_blocks_is_the_reference(data: bytes) -> None:
    def outcome(decode) -> object:  # type: ignore[no-untyped-def]
        try:
            return decode(data)
        except ProtocolError as exc:
            return str(exc)
    assert outcome(fast._cobs_decode_clean) == outcome(ref.cobs_decode)
