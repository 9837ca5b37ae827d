"""Many bridge frames decoded at once: the fast path of :class:`~.framing.FrameDecoder`.

A streaming bridge sends a steady train of frames of one type and one size (an FSR band's
SAMPLES at 1 kHz), and a reader that comes back every 50 ms finds fifty of them waiting.
Decoding them one by one costs a few microseconds of Python each (trailer, CRC, COBS,
header, sequence check, a :class:`~.framing.Frame` object), more than the device's whole
budget. :func:`decode_run` does the same checks on the whole train at once, as numpy
operations on the (frames, bytes) array of the train: every CRC from a table of each byte
position's share in it (:class:`RunTables`), every trailer with one look-up, the headers
and sequence numbers as columns; only the COBS walk is a loop (a few code bytes a frame).
It returns one :class:`FrameRun` holding the payloads side by side.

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
import struct
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from ...errors import ProtocolError
from .framing import HEADER_SIZE, PROTOCOL_VERSION, TRAILER_SIZE, Frame

__all__ = ["FrameRun", "RunTables", "decode_run", "decode_chunk", "trailers_for", "MIN_RUN"]

#: fewer pieces than this are decoded one by one (the array set-up costs ~20 us)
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


class RunTables:
    """What :func:`decode_run` looks up for frames of ``stuffed_n`` stuffed bytes (~300 KiB,
    built in ~1 ms).

    CRC-16/CCITT-FALSE is affine in the message bits: the CRC of ``n`` bytes is the CRC of
    ``n`` zero bytes (init 0xFFFF) xor, for each position ``j``, the CRC (init 0) of byte
    ``b_j`` followed by ``n - 1 - j`` zeros. :attr:`terms` holds that share for every
    position and byte value (row ``j``, column ``b``, flattened), so a frame's CRC is one
    gather and one xor-reduction. :attr:`trailers` is indexed by the xor of a frame's
    shares: the trailer (as a little-endian u32 of its four bytes) of the CRC that xor
    stands for.

    :ivar stuffed_n: the frames' stuffed length (1..4095).
    :ivar terms: (stuffed_n * 256,) u16. :ivar offsets: (stuffed_n,) start of each row.
    :ivar zeros: the CRC of ``stuffed_n`` zero bytes.
    :ivar trailers: (65536,) u32.
    :raises ProtocolError: for a length outside 1..4095.
    """

    def __init__(self, stuffed_n: int) -> None:
        if not 1 <= stuffed_n <= 0xFFF:
            raise ProtocolError(f"a frame's stuffed length is 1..4095 bytes (the trailer's 12-bit field), got {stuffed_n}")
        self.stuffed_n = stuffed_n
        # one byte's CRC (init 0), then each zero byte after it: crc' = (crc << 8) ^ T[crc >> 8]
        byte = np.array([binascii.crc_hqx(bytes([b]), 0) for b in range(256)], np.uint16)
        terms = np.empty((stuffed_n, 256), np.uint16)
        row = byte
        for j in range(stuffed_n - 1, -1, -1):
            terms[j] = row
            row = (row << 8) ^ byte[row >> 8]
        self.terms: NDArray[np.uint16] = terms.ravel()
        self.offsets: NDArray[np.intp] = np.arange(stuffed_n, dtype=np.intp) * 256
        #: the CRC of ``stuffed_n`` zero bytes: a frame's CRC is this xor its shares
        self.zeros = binascii.crc_hqx(bytes(stuffed_n), 0xFFFF)
        by_crc = np.frombuffer(trailers_for(stuffed_n), "<u4")
        self.trailers: NDArray[np.uint32] = by_crc[np.arange(1 << 16) ^ self.zeros]

    def shares(self, stuffed: NDArray[np.uint8]) -> NDArray[np.uint16]:
        """The xor of each row's per-position shares (``stuffed``: (m, stuffed_n) bytes, or
        a strided view of them): the index into :attr:`trailers`."""
        return np.bitwise_xor.reduce(self.terms.take(stuffed + self.offsets), axis=1)

    def crc(self, stuffed: NDArray[np.uint8]) -> NDArray[np.uint16]:
        """CRC-16/CCITT-FALSE of each row of ``stuffed`` (m, stuffed_n)."""
        return self.shares(stuffed) ^ np.uint16(self.zeros)


@lru_cache(maxsize=64)
def _seq_reader(stride: int, m: int) -> struct.Struct:
    """Reads the little-endian sequence number (header bytes 2-3, after the COBS code byte)
    of each of ``m`` decoded rows that start every ``stride`` bytes, in one call."""
    return struct.Struct("<" + f"3xH{stride - 5}x" * (m - 1) + "3xH")


def decode_run(pieces: list[bytes], last_seq: int | None, last_boot: int | None,
               reset_types: frozenset[int], run_types: frozenset[int],
               tables: RunTables) -> tuple[FrameRun, int] | None:
    """Decode ``pieces`` (each the bytes between two delimiters, all of one length, none
    empty or holding 0x00) as one run, if they are one.

    :param last_seq: and ``last_boot``: the decoder's sequence state before the first piece
        (``None`` before any frame).
    :param reset_types: the decoder's reset frame types. :param run_types: frame types that
        may be returned as a run.
    :param tables: :class:`RunTables` of the pieces' stuffed length.
    :returns: ``(run, sequence_gaps)``, or ``None`` when any piece would take another branch
        of the frame-by-frame decoder (damage, another type or boot, a duplicate, a stale or
        reset frame): then nothing was decided and the pieces must be decoded one by one.
    """
    m = len(pieces)
    if m == 0:
        return None
    width = len(pieces[0])
    return _decode(bytearray(b"".join(pieces)), m, width, width, last_seq, last_boot, reset_types, run_types, tables)


def decode_chunk(chunk: bytes, m: int, width: int, last_seq: int | None, last_boot: int | None,
                 reset_types: frozenset[int], run_types: frozenset[int],
                 tables: RunTables) -> tuple[FrameRun, int] | None:
    """:func:`decode_run` for a chunk that is exactly ``m`` pieces of ``width`` bytes, each
    followed by its delimiter (the caller has checked that its only 0x00 bytes are those
    delimiters): the same answer, without cutting the chunk into pieces and joining them."""
    return _decode(bytearray(chunk), m, width, width + 1, last_seq, last_boot, reset_types, run_types, tables)


def _decode(joined: bytearray, m: int, width: int, stride: int, last_seq: int | None, last_boot: int | None,
            reset_types: frozenset[int], run_types: frozenset[int],
            tables: RunTables) -> tuple[FrameRun, int] | None:
    """The run check on ``m`` pieces of ``width`` bytes that start every ``stride`` bytes of
    ``joined`` (decoded there in place)."""
    stuffed_n = width - TRAILER_SIZE
    if m == 0 or stuffed_n - 1 < HEADER_SIZE or stuffed_n != tables.stuffed_n:
        return None
    rows = np.frombuffer(joined, np.uint8).reshape(m, stride)
    # the trailer is a function of the CRC and the length: one look-up of each frame's CRC
    # shares checks its four bit-7 flags, its length field and its CRC field at once
    shares = tables.shares(rows[:, :stuffed_n])
    trailer = np.ndarray((m,), "<u4", joined, stuffed_n, (stride,))
    if tables.trailers.take(shares).tobytes() != trailer.tobytes():
        return None
    # COBS, in place: each code byte becomes the zero it stands for (the first one is
    # dropped below). A chain that overruns its frame, or a 0xFF block, is left to the
    # one-by-one decoder; below 255 stuffed bytes a 0xFF code always overruns. (In Python:
    # a few code bytes per frame, where numpy's set-up per step costs more than the walk.)
    if stuffed_n >= 0xFF:
        for start in range(0, m * stride, stride):
            end = start + stuffed_n
            i = start
            while i < end:
                code = joined[i]
                if code == 0xFF:
                    return None
                joined[i] = 0
                i += code
            if i != end:
                return None
    else:
        for start in range(0, m * stride, stride):
            end = start + stuffed_n
            i = start + joined[start]  # (the first code byte is dropped: it need not become 0)
            while i < end:
                code = joined[i]
                joined[i] = 0
                i += code
            if i != end:
                return None
    version, frame_type, _, _, boot, length = joined[1:1 + HEADER_SIZE]
    payload_size = stuffed_n - 1 - HEADER_SIZE
    if (version != PROTOCOL_VERSION or frame_type not in run_types or frame_type in reset_types
            or length != payload_size or (last_boot is not None and boot != last_boot)):
        return None  # (another boot: a restart or a stale frame, the one-by-one decoder decides)
    # version, type, boot and length the same in every frame: each a column of the rows,
    # sliced with a stride (after the code byte: header byte k is at 1 + k)
    for k in (0, 1, 4, 5):
        column = joined[1 + k::stride]
        if column.count(column[0]) != m:
            return None
    # every frame must be ahead of the one before it (0 < ahead < 2**15, modulo 2**16):
    # never a duplicate, a repeat of the previous frame or a stale one
    numbers = _seq_reader(stride, m).unpack_from(joined)
    gaps = 0
    if last_seq is not None:
        ahead = (numbers[0] - last_seq) % _SEQ_MOD
        if not 0 < ahead < _SEQ_MOD // 2:
            return None
        gaps = ahead - 1
    s0 = numbers[0]
    if m > 1 and not (s0 + m <= _SEQ_MOD and numbers == tuple(range(s0, s0 + m))):  # not simply one after another
        seq = np.array(numbers, np.uint16)
        steps = seq[1:] - seq[:-1]  # u16: the step modulo 2**16
        if steps.view(np.int16).min() <= 0:
            return None
        gaps += int(steps.sum(dtype=np.int64)) - (m - 1)
    run = FrameRun(frame_type, boot, version, numbers, payload_size,
                   rows[:, 1 + HEADER_SIZE:stuffed_n].tobytes())
    return run, gaps
