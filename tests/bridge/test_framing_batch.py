"""The batch path of the framing (``FrameDecoder(run_types=...)``, ``batch.decode_run``) against
the frame-by-frame code it replaced (``framing_reference.py``, unchanged): the same frames,
sequence-gap, CRC-error, duplicate, stale, restart and oversize counts, and the same errors in
the same order, for streams of sample frames with every kind of damage, in any chunking."""

from __future__ import annotations

import random

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.drivers.bridge import batch
from handctl.drivers.bridge import framing as fast

from . import framing_reference as ref

SAMPLES, OTHER, HELLO = 0x20, 0x21, 0x02


def _stream(rng: random.Random, n: int, size: int, damage: float) -> bytes:
    """``n`` frames of ``size``-byte payloads, mostly one type in sequence (a bridge's
    sample train); with probability ``damage`` per frame one fault: a bit flip, a byte
    lost, a lost delimiter, garbage before it, a repeat, a sequence jump or step back, a
    frame of another type of the same size, a HELLO, a new boot counter."""
    out = bytearray()
    seq, boot = rng.randrange(65536), rng.randrange(256)
    for _ in range(n):
        # payloads with many zeros and 0xFF bytes, so the COBS chains vary frame to frame
        payload = bytes(rng.choice([0, 0, 1, 0x7F, 0x80, 0xFF, rng.randrange(256)]) for _ in range(size))
        kind = SAMPLES
        roll = rng.random() if rng.random() < damage else 1.0
        if roll < 0.05:
            kind = OTHER
        elif roll < 0.08:
            kind = HELLO
        elif roll < 0.11:
            boot = (boot + rng.choice([1, 200])) % 256
        elif roll < 0.16:
            seq = (seq + rng.choice([2, 5, 300, 40000, 65535 - 3])) % 65536
        wire = bytearray(ref.encode_frame(kind, seq, payload, boot=boot))
        if roll < 0.16:
            pass  # (the fault was in the header fields)
        elif roll < 0.2:
            wire[rng.randrange(len(wire))] ^= 1 << rng.randrange(8)
        elif roll < 0.23:
            del wire[rng.randrange(len(wire))]
        elif roll < 0.26:
            wire = wire[:-1]  # the delimiter lost: two frames merge
        elif roll < 0.29:
            wire = wire * 2  # a repeat
        elif roll < 0.31:
            wire = bytearray(rng.randrange(1, 256) for _ in range(rng.randrange(1, 700))) + wire
        elif roll < 0.33:
            wire += b"\x00" * rng.randrange(1, 4)  # idle delimiters
        out += wire
        seq = (seq + 1) % 65536
    return bytes(out)


def _expand(items: list[object]) -> list[dict[str, object]]:
    frames: list[dict[str, object]] = []
    for item in items:
        if isinstance(item, batch.FrameRun):
            frames += [vars(f) for f in item.frames()]
        else:
            frames.append(vars(item))
    return frames


def _same_as_reference(wire: bytes, cuts: list[int]) -> int:
    """Feed ``wire`` cut at ``cuts`` to the reference and to the batch decoder (both
    ``feed`` and ``feed_runs``); assert they agree; return how many runs were formed."""
    edges = [0, *sorted(min(c, len(wire)) for c in cuts), len(wire)]
    a = ref.FrameDecoder(reset_types=frozenset({HELLO}))
    b = fast.FrameDecoder(reset_types=frozenset({HELLO}), run_types=frozenset({SAMPLES}))
    c = fast.FrameDecoder(reset_types=frozenset({HELLO}), run_types=frozenset({SAMPLES}))
    runs = 0
    for lo, hi in zip(edges, edges[1:]):
        want = [vars(f) for f in a.feed(wire[lo:hi])]
        assert [vars(f) for f in b.feed(wire[lo:hi])] == want
        items = c.feed_runs(wire[lo:hi])
        runs += sum(isinstance(i, batch.FrameRun) for i in items)
        assert _expand(items) == want
    for d in (b, c):
        assert d.stats.as_dict() == a.stats.as_dict()
        assert [(type(e).__name__, str(e)) for e in d.errors] == [(type(e).__name__, str(e)) for e in a.errors]
    return runs


@settings(max_examples=120, deadline=None)
@given(seed=st.integers(0, 2**32), n=st.integers(0, 150), size=st.sampled_from([0, 1, 7, 32, 40, 120, 247, 248, 255]),
       damage=st.sampled_from([0.0, 0.02, 0.1, 0.5]), cuts=st.lists(st.integers(0, 40000), max_size=12))
def test_runs_are_the_reference_for_damaged_streams_in_any_chunking(seed: int, n: int, size: int, damage: float,
                                                                   cuts: list[int]) -> None:
    _same_as_reference(_stream(random.Random(seed), n, size, damage), cuts)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32), size=st.sampled_from([8, 32, 44]), chunk=st.integers(1, 5000))
def test_an_undamaged_train_is_decoded_as_runs(seed: int, size: int, chunk: int) -> None:
    wire = _stream(random.Random(seed), 200, size, 0.0)
    runs = _same_as_reference(wire, list(range(chunk, len(wire), chunk)))
    frame_bytes = len(wire) // 200
    if chunk >= batch.MIN_RUN * frame_bytes + 2 * frame_bytes:  # room for a whole run in a chunk
        assert runs >= 1


def test_a_run_is_the_frames_of_the_reference_decoder() -> None:
    """A hand-made train with a sequence gap and a wrap: one run, its gap counted as the
    reference counts it, its payloads byte for byte."""
    payloads = [bytes([k, 0, 0xFF, k ^ 0x55]) * 5 for k in range(12)]
    seqs = [65530 + k for k in range(6)] + [(65536 + 3 + k) % 65536 for k in range(6)]  # wraps, skips 65536..65538
    wire = b"".join(ref.encode_frame(SAMPLES, s % 65536, p, boot=9) for s, p in zip(seqs, payloads))
    dec = fast.FrameDecoder(run_types=frozenset({SAMPLES}))
    (run,) = dec.feed_runs(wire)
    assert isinstance(run, batch.FrameRun)
    assert run.seq == tuple(s % 65536 for s in seqs) and run.boot == 9 and run.type == SAMPLES
    assert [run.payload(i) for i in range(len(run))] == payloads
    reference = ref.FrameDecoder()
    assert [vars(f) for f in reference.feed(wire)] == [vars(f) for f in run.frames()]
    assert dec.stats.as_dict() == reference.stats.as_dict()
    assert dec.stats.sequence_gaps == 3


def test_trailer_table_matches_the_reference_encoder() -> None:
    """Each table entry is the trailer docs/backends/serial-bridge.md specifies for that CRC
    and length (28-bit ``(crc16 << 12) | len(E)``, four 7-bit groups, MSB first, bit 7 set)."""
    for stuffed_n in (8, 39, 300):
        table = batch.trailers_for(stuffed_n)
        for crc in (0, 1, 0x29B1, 0xFFFF, *np.random.default_rng(stuffed_n).integers(0, 65536, 20).tolist()):
            value = (crc << 12) | stuffed_n
            want = bytes(0x80 | ((value >> shift) & 0x7F) for shift in (21, 14, 7, 0))
            assert table[4 * crc:4 * crc + 4] == want


@settings(max_examples=40, deadline=None)
@given(boots=st.lists(st.integers(0, 255), min_size=2, max_size=5), jumps=st.lists(st.integers(0, 65535), min_size=5,
                                                                                    max_size=5))
def test_a_train_after_a_new_boot_or_a_far_jump_is_judged_as_the_reference_does(boots: list[int], jumps: list[int]) -> None:
    """Trains that each arrive in a chunk of their own, under another boot counter (a
    restart, or an old boot: stale) or after a sequence jump (gap, duplicate or stale):
    the first frame of each chunk is where the batch path must defer to the reference."""
    chunks, seq = [], 0
    for k, boot in enumerate(boots):
        seq = (seq + jumps[k]) % 65536
        chunks.append(b"".join(ref.encode_frame(SAMPLES, (seq + i) % 65536, bytes([i, 0, 7]) * 4, boot=boot)
                               for i in range(2 * batch.MIN_RUN)))
    wire = b"".join(chunks)
    cuts, at = [], 0
    for c in chunks:
        at += len(c)
        cuts.append(at)
    _same_as_reference(wire, cuts)


def test_prepare_run_builds_the_table_decode_uses() -> None:
    """The table made ahead (at a driver's configure) is the one a run of that size needs."""
    dec = fast.FrameDecoder(run_types=frozenset({SAMPLES}))
    dec.prepare_run(32)
    assert list(dec._tables) == [6 + 32 + 1 + 4]
    wire = b"".join(ref.encode_frame(SAMPLES, k, bytes([k, 0]) * 16, boot=1) for k in range(20))
    (run,) = dec.feed_runs(wire)
    assert isinstance(run, batch.FrameRun) and len(run) == 20 and list(dec._tables) == [43]


@settings(max_examples=200, deadline=None)
@given(stuffed_n=st.integers(1, 300), data=st.data())
def test_crc_tables_are_binascii_crc_hqx(stuffed_n: int, data: st.DataObject) -> None:
    """The per-position CRC shares of ``RunTables`` give CRC-16/CCITT-FALSE of every row, as
    ``binascii.crc_hqx`` (an independent C implementation) computes it from 0xFFFF; and the
    trailer looked up from a row's shares is the one the reference encoder writes."""
    import binascii

    tables = batch.RunTables(stuffed_n)
    rows = data.draw(st.lists(st.binary(min_size=stuffed_n, max_size=stuffed_n), min_size=1, max_size=5))
    block = np.frombuffer(b"".join(rows), np.uint8).reshape(len(rows), stuffed_n)
    assert tables.crc(block).tolist() == [binascii.crc_hqx(r, 0xFFFF) for r in rows]
    shares = np.bitwise_xor.reduce(tables.terms.take(block + tables.offsets), axis=1)
    for row, looked_up in zip(rows, tables.trailers.take(shares).tolist()):
        assert looked_up.to_bytes(4, "little") == ref._trailer(row)
    assert binascii.crc_hqx(b"123456789", 0xFFFF) == 0x29B1  # the check value the protocol names


@settings(max_examples=150, deadline=None)
@given(start=st.integers(0, 65535), steps=st.lists(st.sampled_from([1, 1, 1, 0, 2, 7, 32767, 32768, 40000, 65535]),
                                                    min_size=batch.MIN_RUN, max_size=40),
       zeros=st.lists(st.integers(0, 31), max_size=6), seed=st.integers(0, 2**32))
def test_sequence_and_cobs_branches_of_a_run_are_the_reference(start: int, steps: list[int], zeros: list[int],
                                                               seed: int) -> None:
    """One chunk of same-size sample frames whose sequence numbers step by 1 (the bytes
    shortcut), by gaps, by 0 (a repeat), by half the sequence space or more (stale) and across
    the 65535 -> 0 wrap, with zero bytes at random places in the payloads (so frames differ in
    their COBS code bytes): the batch decoder's frames and counters are the reference's."""
    rng = random.Random(seed)
    seq, wire = start, bytearray()
    for step in steps:
        payload = bytearray(rng.randrange(1, 256) for _ in range(32))
        for z in zeros:
            if rng.random() < 0.5:
                payload[z] = 0
        wire += ref.encode_frame(SAMPLES, seq, bytes(payload), boot=3)
        seq = (seq + step) % 65536
    _same_as_reference(bytes(wire), [])
    _same_as_reference(bytes(wire), [len(wire) // 2])


@settings(max_examples=120, deadline=None)
@given(seed=st.integers(0, 2**32), n=st.integers(8, 120), size=st.sampled_from([7, 32, 40, 120, 247, 248]),
       damage=st.sampled_from([0.0, 0.02, 0.1, 0.3]), data=st.data())
def test_chunks_of_whole_frames_are_the_reference(seed: int, n: int, size: int, damage: float,
                                                  data: st.DataObject) -> None:
    """Chunks cut right after delimiters, as a streaming bridge's reads usually are, so the
    decoder's whole-chunk path (``decode_chunk``: no split, no join) is taken whenever a
    chunk is whole frames of one size, and everything it declines (damage, a merged or
    truncated frame, garbage, idle delimiters, another type, a new boot) goes the general
    way: the frames, counters and errors are the reference's."""
    wire = _stream(random.Random(seed), n, size, damage)
    ends = [i + 1 for i, b in enumerate(wire) if b == 0]
    cuts = sorted(data.draw(st.lists(st.sampled_from(ends), max_size=12, unique=True))) if ends else []
    _same_as_reference(wire, cuts)
