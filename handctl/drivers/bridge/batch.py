"""Many bridge frames decoded at once: the fast path of :class:`~.framing.FrameDecoder`.

A streaming bridge sends a steady train of frames of one type and one size (an FSR band's
SAMPLES at 1 kHz), and a reader that comes back every 50 ms finds fifty of them waiting.
Decoding them one by one costs a few microseconds of Python each (trailer, CRC, COBS,
header, sequence check, a :class:`~.framing.Frame` object), more than the device's whole
budget. :func:`decode_run` does the same checks on the whole train at once (each CRC and
trailer with one table look-up and the COBS walk in one tight loop, the headers and
sequence numbers as numpy arrays) and returns one :class:`FrameRun` holding the payloads
side by side.

It is only a fast path: it either proves that every piece is a well-formed frame that the
frame-by-frame decoder would accept with no counter but ``frames`` and ``sequence_gaps``
moving, and returns exactly what that decoder would (payload bytes, sequence numbers, the
gap count), or it returns ``None`` having changed nothing, and the caller decodes the
pieces one by one. So every damaged, duplicated, stale or restarting stream takes the
reference path, and the two cannot disagree (property-tested in
``tests/bridge/test_framing_batch.py``).
"""

from __future__ import annotations

import binascii
from dataclasses import dataclass

import numpy as np

from .framing import HEADER_SIZE, PROTOCOL_VERSION, TRAILER_SIZE, Frame

__all__ = ["FrameRun", "decode_run", "trailers_for", "MIN_RUN"]

#: fewer pieces than this are decoded one by one (the array set-up costs ~40 us)
MIN_RUN = 8
_SEQ_MOD = 1 << 16


@dataclass(frozen=True, eq=False)
class FrameRun:
    """Consecutive accepted frames of one type, boot counter and payload size.

    :ivar type: frame type. :ivar boot: the sender's boot counter. :ivar version: protocol
        version. :ivar seq: (n,) sequence numbers, in arrival order.
    :ivar payload_size: bytes per payload. :ivar payloads: the n payloads joined end to end
        (``n * payload_size`` bytes).
    """

    type: int
    boot: int
    version: int
    seq: tuple[int, ...]
    payload_size: int
    payloads: bytes

    def __len__(self) -> int:
        return len(self.seq)

    def payload(self, i: int) -> bytes:
        """Payload of the ``i``-th frame of the run."""
        size = self.payload_size
        return self.payloads[i * size:(i + 1) * size]

    def frames(self) -> list[Frame]:
        """The run as :class:`~.framing.Frame` objects, exactly as frame-by-frame decoding gives them."""
        size, data = self.payload_size, self.payloads
        return [Frame(self.type, s, data[i * size:(i + 1) * size], self.boot, self.version)
                for i, s in enumerate(self.seq)]


def trailers_for(stuffed_n: int) -> bytes:
    """The trailer of every CRC value for a frame of ``stuffed_n`` stuffed bytes, end to
    end: bytes ``4 * crc .. 4 * crc + 3`` are ``(crc << 12) | stuffed_n`` in 7-bit groups
    with bit 7 set (256 KiB)."""
    value = (np.arange(1 << 16, dtype=np.int64) << 12) | stuffed_n
    groups = np.empty((1 << 16, TRAILER_SIZE), np.uint8)
    for k, shift in enumerate((21, 14, 7, 0)):
        groups[:, k] = 0x80 | ((value >> shift) & 0x7F)
    return groups.tobytes()


def decode_run(pieces: list[bytes], last_seq: int | None, last_boot: int | None,
               reset_types: frozenset[int], run_types: frozenset[int],
               trailers: bytes) -> tuple[FrameRun, int] | None:
    """Decode ``pieces`` (each the bytes between two delimiters, all of one length, none
    empty or holding 0x00) as one run, if they are one.

    :param last_seq: and ``last_boot``: the decoder's sequence state before the first piece
        (``None`` before any frame).
    :param reset_types: the decoder's reset frame types. :param run_types: frame types that
        may be returned as a run.
    :param trailers: :func:`trailers_for` the pieces' stuffed length.
    :returns: ``(run, sequence_gaps)``, or ``None`` when any piece would take another branch
        of the frame-by-frame decoder (damage, another type or boot, a duplicate, a stale or
        reset frame): then nothing was decided and the pieces must be decoded one by one.
    """
    m = len(pieces)
    if m == 0:
        return None
    width = len(pieces[0])
    stuffed_n = width - TRAILER_SIZE
    if stuffed_n - 1 < HEADER_SIZE or stuffed_n > 0xFFF or len(trailers) != TRAILER_SIZE << 16:
        return None
    # the trailer is a function of the CRC and the length: one look-up in the table checks
    # its four bit-7 flags, its length field and its CRC field at once
    crc = binascii.crc_hqx
    if not all(map(trailers.startswith, [p[stuffed_n:] for p in pieces],
                   [crc(p[:stuffed_n], 0xFFFF) << 2 for p in pieces])):
        return None
    # COBS, in place: each code byte becomes the zero it stands for (the first one is
    # dropped below). A chain that overruns its frame, or a 0xFF block, is left to the
    # one-by-one decoder; below 255 stuffed bytes a 0xFF code always overruns.
    joined = bytearray(b"".join(pieces))
    check_ff = stuffed_n >= 0xFF
    for start in range(0, m * width, width):
        end = start + stuffed_n
        i = start
        while i < end:
            code = joined[i]
            if check_ff and code == 0xFF:
                return None
            joined[i] = 0
            i += code
        if i != end:
            return None
    body = np.frombuffer(joined, np.uint8).reshape(m, width)[:, 1:stuffed_n]
    version, frame_type, _, _, boot, length = body[0, :HEADER_SIZE].tolist()
    payload_size = stuffed_n - 1 - HEADER_SIZE
    if (version != PROTOCOL_VERSION or frame_type not in run_types or frame_type in reset_types
            or length != payload_size or (last_boot is not None and boot != last_boot)):
        return None  # (another boot: a restart or a stale frame, the one-by-one decoder decides)
    # the header as three little-endian u16 per frame: version | type << 8, seq, boot | length << 8
    head = np.ascontiguousarray(body[:, :HEADER_SIZE]).view("<u2")
    fixed = head[:, ::2]  # version, type, boot, length: the same in every frame
    if not (fixed == fixed[0]).all():
        return None
    # every frame must be ahead of the one before it (0 < ahead < 2**15): never a
    # duplicate, a repeat of the previous frame or a stale one; a few dozen numbers, so in
    # Python (numpy's set-up per call costs more here)
    seq = head[:, 1].tolist()
    gaps = 0
    previous = seq[0] if last_seq is None else last_seq
    for s in seq if last_seq is not None else seq[1:]:
        ahead = (s - previous) % _SEQ_MOD
        if not 0 < ahead < _SEQ_MOD // 2:
            return None
        gaps += ahead - 1
        previous = s
    run = FrameRun(frame_type, boot, version, tuple(seq), payload_size, body[:, HEADER_SIZE:].tobytes())
    return run, gaps
