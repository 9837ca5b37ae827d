"""Two implementations of one receiver: the C firmware's decoder (firmware/core/frame.c)
and the Python driver's (handctl.drivers.bridge.framing), fed the same damaged streams,
must deliver the same frames and count the same rejections."""

from __future__ import annotations

import subprocess

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handctl.drivers.bridge.framing import FrameDecoder, encode_frame

frames = st.lists(st.tuples(st.integers(0, 255), st.integers(0, 65535), st.integers(0, 3), st.binary(max_size=40)),
                  max_size=12)
damage = st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 255), st.sampled_from(["flip", "drop", "insert"])),
                  max_size=4)


def _damaged(stream: bytes, edits: list[tuple[int, int, str]]) -> bytes:
    buf = bytearray(stream)
    for pos, value, kind in edits:
        if not buf:
            break
        i = pos % len(buf)
        if kind == "flip":
            buf[i] ^= value or 1
        elif kind == "drop":
            del buf[i]
        else:
            buf.insert(i, value)
    return bytes(buf)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(frames, damage, st.sampled_from([2, 0xFF]), st.integers(0, 2))
def test_c_and_python_decoders_agree_on_damaged_streams(c_decoder, sent, edits, reset_type, repeat) -> None:
    stream = b"".join(encode_frame(t, s, p, boot=b) for t, s, b, p in sent)
    stream = _damaged(stream + stream[: len(stream) * repeat // 3], edits)  # replayed tails too
    out = subprocess.run([str(c_decoder), str(reset_type)], input=stream, capture_output=True, check=True).stdout
    *lines, stats = out.decode().splitlines()
    c_frames = [tuple(line.split(" ")) for line in lines]
    dec = FrameDecoder(reset_types=frozenset({reset_type}))
    py_frames = [(str(f.type), str(f.seq), str(f.boot), f.payload.hex()) for f in dec.feed(stream)]
    assert [tuple(x for x in f if x != "") for f in c_frames] == [tuple(x for x in f if x != "") for f in py_frames]
    s = dec.stats
    assert stats.split()[1:] == [str(v) for v in (s.frames, s.crc_errors, s.malformed, s.oversize, s.duplicates,
                                                 s.sequence_gaps, s.restarts, s.stale)]
