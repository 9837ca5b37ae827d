"""handctl serial bridge framing, version 2: a pure codec (no I/O).

The FSR bands and the SEM Glove reach the host through small microcontroller bridges on a
serial port (USB CDC-ACM or a UART). This module is the byte layer both bridges share; the
message set (which frame type means what) lives in :mod:`handctl.drivers.bridge.codec`.

Wire format of one frame::

    E = COBS(header ‖ payload)          no 0x00 byte inside E
    T = trailer(CRC-16(E), len(E))      4 bytes, each with bit 7 set (so never 0x00)
    wire = E ‖ T ‖ 0x00                 0x00 ends the frame

    header  = version u8 (=2) | type u8 | seq u16 little-endian | boot u8 | payload length u8
    trailer = the 28-bit value (crc16 << 12) | len(E), as four 7-bit groups, most
              significant first, each byte ``0x80 | group``

The CRC is CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor;
check value ``b"123456789" -> 0x29B1``), computed over the *stuffed* bytes E.

Why this shape rather than the usual COBS(body ‖ CRC): with the CRC over E, any single
flipped bit inside E is caught by the CRC (a CRC detects every 1-bit error), and the two
length fields catch the bit flips a CRC cannot see because they move frame boundaries. A
flip that turns a byte into 0x00 splits the frame: the head fails the header's payload
length, the tail fails the trailer's length of E. A flip that turns the delimiter into a
non-zero byte merges two frames, which fails the trailer's length. So every single-bit
error is rejected deterministically, not merely with probability 1 - 2**-16.

:class:`FrameDecoder` takes arbitrary chunks, resynchronises on the next 0x00 after any
damage, skips duplicated frames and counts CRC errors, malformed pieces and sequence gaps.

Version 2 added the ``boot`` byte: the sender's boot counter (a bridge keeps it in EEPROM
and adds one at every power-up; a host sends 0). It is the bridge's own evidence of a
restart, so a frame far behind the current sequence with the *same* boot, or a frame of
an earlier boot (up to 127 behind, modulo 256) that is not a HELLO, is an old frame
(dropped and counted as ``stale``), never a reboot. The C firmware in ``firmware/`` speaks
the same bytes (``firmware/core/protocol.h``; a test ties the two).
"""

from __future__ import annotations

import binascii
from collections import deque
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING

from ...errors import ProtocolError

if TYPE_CHECKING:
    from .batch import FrameRun

__all__ = [
    "PROTOCOL_VERSION",
    "HEADER_SIZE",
    "TRAILER_SIZE",
    "MAX_PAYLOAD",
    "MAX_WIRE_SIZE",
    "DUPLICATE_WINDOW",
    "CRCError",
    "Frame",
    "LinkStats",
    "FrameDecoder",
    "crc16_ccitt_false",
    "cobs_encode",
    "cobs_decode",
    "encode_frame",
    "decode_frame",
]

PROTOCOL_VERSION = 2
HEADER_SIZE = 6
TRAILER_SIZE = 4
MAX_PAYLOAD = 255
#: longest E: the header and payload plus COBS overhead (one code byte per 254 bytes)
MAX_STUFFED_SIZE = HEADER_SIZE + MAX_PAYLOAD + 2
MAX_WIRE_SIZE = MAX_STUFFED_SIZE + TRAILER_SIZE + 1
#: a frame whose sequence number is this close behind the newest one is a repeat
DUPLICATE_WINDOW = 16
_SEQ_MOD = 1 << 16
_BOOT_MOD = 1 << 8


def crc16_ccitt_false(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (``crc16_ccitt_false(b"123456789") == 0x29B1``).

    :param crc: running value, to continue a CRC over several pieces.
    """
    # binascii.crc_hqx is exactly this CRC (poly 0x1021, MSB first) with a chosen init.
    return binascii.crc_hqx(data, crc)


def cobs_encode(data: bytes) -> bytes:
    """Consistent Overhead Byte Stuffing: ``data`` with every 0x00 removed, at most one
    extra byte per 254."""
    out = bytearray()
    for part in bytes(data).split(b"\x00"):
        # a run longer than 254 non-zero bytes is cut into 0xFF blocks with no implied zero
        while len(part) >= 254:
            out.append(0xFF)
            out += part[:254]
            part = part[254:]
        out.append(len(part) + 1)
        out += part
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    """Undo :func:`cobs_encode`, strictly.

    :raises ProtocolError: for a 0x00 inside ``data``, an empty input or a block that
        runs past the end.
    """
    if not data:
        raise ProtocolError("empty COBS block")
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        code = data[i]
        if code == 0:
            raise ProtocolError(f"0x00 inside a COBS frame at offset {i}")
        end = i + code
        if end > n:
            raise ProtocolError(f"COBS block at offset {i} needs {code - 1} bytes, only {n - i - 1} left (truncated frame)")
        block = data[i + 1:end]
        if 0 in block:
            raise ProtocolError(f"0x00 inside a COBS frame near offset {i}")
        out += block
        if end < n and code != 0xFF:
            out.append(0)
        i = end
    return bytes(out)


def _trailer(stuffed: bytes) -> bytes:
    value = (crc16_ccitt_false(stuffed) << 12) | len(stuffed)
    return bytes(0x80 | ((value >> shift) & 0x7F) for shift in (21, 14, 7, 0))


@dataclass(frozen=True)
class Frame:
    """One decoded frame.

    :ivar type: frame type (meaning given by the device's message set).
    :ivar seq: sender's sequence number, 0..65535, wrapping.
    :ivar payload: the frame's payload bytes (0..255).
    :ivar boot: the sender's boot counter, 0..255, wrapping (0 from a host).
    :ivar version: protocol version of the frame.
    """

    type: int
    seq: int
    payload: bytes = b""
    boot: int = 0
    version: int = PROTOCOL_VERSION


def encode_frame(frame_type: int, seq: int, payload: bytes = b"", *, boot: int = 0,
                 version: int = PROTOCOL_VERSION) -> bytes:
    """The wire bytes of one frame, delimiter included.

    :param frame_type: 0..255. :param seq: 0..65535. :param payload: at most 255 bytes.
    :param boot: the sender's boot counter, 0..255.
    :raises ProtocolError: for a field out of range.
    """
    if not 0 <= frame_type <= 0xFF:
        raise ProtocolError(f"frame type must be 0..255, got {frame_type!r}")
    if not 0 <= seq < _SEQ_MOD:
        raise ProtocolError(f"sequence number must be 0..65535, got {seq!r}")
    if not 0 <= boot <= 0xFF:
        raise ProtocolError(f"boot counter must be 0..255, got {boot!r}")
    if not 0 <= version <= 0xFF:
        raise ProtocolError(f"version must be 0..255, got {version!r}")
    payload = bytes(payload)
    if len(payload) > MAX_PAYLOAD:
        raise ProtocolError(f"payload of {len(payload)} bytes exceeds the {MAX_PAYLOAD}-byte maximum")
    header = bytes((version, frame_type, seq & 0xFF, seq >> 8, boot, len(payload)))
    stuffed = cobs_encode(header + payload)
    return stuffed + _trailer(stuffed) + b"\x00"


class CRCError(ProtocolError):
    """The frame's CRC does not match its bytes."""


def _cobs_decode_clean(data: bytes) -> bytes:
    """:func:`cobs_decode` for a non-empty block known to hold no 0x00: the same bytes, by
    turning every code byte after the first into the zero it stands for (falls back to
    :func:`cobs_decode`, for its exact error or 0xFF blocks, whenever that is not the case)."""
    n = len(data)
    out = bytearray(data)
    i = data[0]
    while i < n:
        code = data[i]
        if code == 0xFF or i + code > n:
            return cobs_decode(data)
        out[i] = 0
        i += code
    if i != n or data[0] == 0xFF:
        return cobs_decode(data)
    del out[0]
    return bytes(out)


def decode_frame(piece: bytes) -> Frame:
    """Decode the bytes between two delimiters (without the 0x00).

    :raises CRCError: when the CRC does not match (a :class:`ProtocolError`).
    :raises ProtocolError: for anything else that is not a well-formed version-1 frame.
    """
    piece = bytes(piece)
    n = len(piece)
    if n < TRAILER_SIZE + 2:
        raise ProtocolError(f"{n}-byte piece is too short for a frame")
    if 0 in piece:
        raise ProtocolError("0x00 inside a frame")
    return _decode_piece(piece)


def _decode_piece(piece: bytes) -> Frame:
    """:func:`decode_frame` for bytes already known to be long enough and free of 0x00
    (what :meth:`FrameDecoder.feed` cuts at the delimiters)."""
    t0, t1, t2, t3 = piece[-TRAILER_SIZE:]
    if not (t0 & t1 & t2 & t3 & 0x80):
        raise ProtocolError("malformed trailer (a byte without bit 7)")
    value = ((t0 & 0x7F) << 21) | ((t1 & 0x7F) << 14) | ((t2 & 0x7F) << 7) | (t3 & 0x7F)
    stuffed = piece[:-TRAILER_SIZE]
    if (value & 0xFFF) != len(stuffed):
        raise ProtocolError(f"length mismatch: trailer says {value & 0xFFF} stuffed bytes, got {len(stuffed)} (truncated or merged frame)")
    crc = binascii.crc_hqx(stuffed, 0xFFFF)
    if (value >> 12) != crc:
        raise CRCError(f"CRC mismatch: trailer 0x{value >> 12:04X}, computed 0x{crc:04X}")
    body = _cobs_decode_clean(stuffed)
    if len(body) < HEADER_SIZE:
        raise ProtocolError(f"{len(body)}-byte body is shorter than the {HEADER_SIZE}-byte header")
    version, frame_type, seq_lo, seq_hi, boot, length = body[:HEADER_SIZE]
    if version != PROTOCOL_VERSION:
        raise ProtocolError(f"unsupported protocol version {version} (this handctl speaks {PROTOCOL_VERSION})")
    payload = body[HEADER_SIZE:]
    if len(payload) != length:
        raise ProtocolError(f"payload length mismatch: header says {length}, got {len(payload)}")
    return Frame(frame_type, seq_lo | (seq_hi << 8), payload, boot, version)


@dataclass
class LinkStats:
    """Counters of one receiving side of a link (all since construction or ``reset()``).

    :ivar frames: frames accepted and delivered.
    :ivar bytes: bytes fed in.
    :ivar crc_errors: pieces whose CRC did not match.
    :ivar malformed: pieces rejected for anything else (length, COBS, trailer, version).
    :ivar oversize: pieces longer than any frame, discarded up to the next delimiter.
    :ivar duplicates: well-formed frames skipped because their sequence number repeats.
    :ivar sequence_gaps: sequence numbers missing between accepted frames (lost frames).
    :ivar restarts: times the sender restarted, on its own evidence: a new boot counter,
        or a reset frame (HELLO / IDENTIFY) that does not continue the sequence.
    :ivar stale: well-formed frames dropped because their sequence number lies far behind
        the current one under the same boot counter (old frames, not a restart).
    """

    frames: int = 0
    bytes: int = 0
    crc_errors: int = 0
    malformed: int = 0
    oversize: int = 0
    duplicates: int = 0
    sequence_gaps: int = 0
    restarts: int = 0
    stale: int = 0

    @property
    def rejected(self) -> int:
        """Pieces that were not frames (CRC errors, malformed, oversize)."""
        return self.crc_errors + self.malformed + self.oversize

    def as_dict(self) -> dict[str, int]:
        return {f.name: int(getattr(self, f.name)) for f in fields(self)}


@dataclass
class FrameDecoder:
    """Incremental decoder: :meth:`feed` it any chunks, get the good frames back.

    Nothing is raised for bad input: every rejected piece is counted in :attr:`stats` and
    its :class:`ProtocolError` kept in :attr:`errors` (the newest ``keep_errors``).

    :param reset_types: frame types that re-base sequence tracking (a bridge's HELLO, a
        host's IDENTIFY: a host has no boot counter, and a new host process starts at 0);
        a change of the header's boot counter always starts a new sequence.
    :param keep_errors: how many recent errors to keep.
    :param run_types: frame types :meth:`feed_runs` may return as runs (a streaming
        bridge's sample frames); empty: frames one by one, as :meth:`feed` returns them.
    """

    reset_types: frozenset[int] = frozenset()
    keep_errors: int = 32
    stats: LinkStats = field(default_factory=LinkStats)
    run_types: frozenset[int] = frozenset()
    errors: deque[ProtocolError] = field(init=False)

    def __post_init__(self) -> None:
        self.errors = deque(maxlen=self.keep_errors)
        self._buffer = bytearray()
        self._discarding = False
        self._last_seq: int | None = None
        self._last_boot: int | None = None
        self._last_frame: Frame | None = None
        self._last_run: FrameRun | None = None  # when the newest frame came in a run: built on demand
        self._tables: dict[int, _batch.RunTables] = {}  # per piece length, for decode_run

    def prepare_run(self, payload_size: int) -> None:
        """Build now, not at the first run, the tables that check runs of frames with
        ``payload_size``-byte payloads (~1-5 ms once; below 248 bytes, where the frame's
        length does not depend on its bytes). Nothing changes in what is decoded."""
        body = HEADER_SIZE + payload_size
        if self.run_types and 0 <= payload_size and body < 254:  # COBS adds exactly one byte
            self._tables_for(body + 1 + TRAILER_SIZE)

    def reset(self) -> None:
        """Forget buffered bytes and the sequence state (e.g. after reopening a port)."""
        self._buffer.clear()
        self._discarding = False
        self._last_seq = None
        self._last_boot = None
        self._last_frame = None
        self._last_run = None

    def feed(self, data: bytes) -> list[Frame]:
        """Consume ``data`` and return the frames it completed, in order."""
        out = self.feed_runs(data)
        if not self.run_types:
            return out  # type: ignore[return-value]  # runs come only of run_types
        frames: list[Frame] = []
        for item in out:
            if isinstance(item, Frame):
                frames.append(item)
            else:
                frames += item.frames()
        return frames

    def feed_runs(self, data: bytes) -> list[Frame | FrameRun]:
        """:meth:`feed`, except that consecutive frames of one of :attr:`run_types` (same
        size, same boot, each ahead of the last) may come as one
        :class:`~.batch.FrameRun`, decoded together with numpy. Expanded, the runs are
        exactly the frames :meth:`feed` returns, with the same counters and errors."""
        data = bytes(data)
        self.stats.bytes += len(data)
        out: list[Frame | FrameRun] = []
        if self.run_types and not self._buffer and not self._discarding and self._take_chunk(data, out):
            return out
        parts = data.split(b"\x00")  # the pieces between delimiters, split in C
        buffer = self._buffer
        if len(parts) == 1:  # no delimiter yet
            self._hold(parts[0])
            return out
        # the first part ends a piece begun in an earlier chunk (or in the discarded tail
        # of an oversize run)
        first: bytes | None = None
        if not self._discarding:
            if buffer:
                buffer += parts[0]
                first = bytes(buffer)
            else:
                first = parts[0]
            if len(first) > MAX_WIRE_SIZE:
                self._reject(ProtocolError(f"more than {MAX_WIRE_SIZE} bytes without a delimiter"), oversize=True)
                first = None
        buffer.clear()
        self._discarding = False
        pieces = [first] if first else []
        pieces += filter(None, parts[1:-1])  # b"": idle delimiters
        if pieces:
            self._accept_all(pieces, out)
        self._hold(parts[-1])
        return out

    def _hold(self, part: bytes) -> None:
        """Keep ``part``, the bytes after the last delimiter, for the next chunk."""
        if self._discarding:
            return
        buffer = self._buffer
        if len(buffer) + len(part) > MAX_WIRE_SIZE:
            # no delimiter for longer than any frame: line noise or a lost 0x00
            self._reject(ProtocolError(f"more than {MAX_WIRE_SIZE} bytes without a delimiter"), oversize=True)
            buffer.clear()
            self._discarding = True
        else:
            buffer += part

    def _accept_all(self, pieces: list[bytes], out: list[Frame | FrameRun]) -> None:
        """Decode the complete ``pieces`` in order into ``out``: a piece longer than any
        frame is counted oversize, runs of one length go to :func:`~.batch.decode_run`
        when :attr:`run_types` asks for runs, everything else one by one."""
        if not self.run_types or len(pieces) < _batch.MIN_RUN:
            for piece in pieces:
                self._accept_one(piece, out)
            return
        lengths = list(map(len, pieces))
        if lengths.count(lengths[0]) == len(lengths):
            spans = [(0, len(pieces))]
        else:  # runs of one length
            cuts = [i for i in range(1, len(lengths)) if lengths[i] != lengths[i - 1]]
            spans = list(zip([0, *cuts], [*cuts, len(pieces)]))
        for lo, hi in spans:
            group = pieces[lo:hi] if len(spans) > 1 else pieces
            decoded = None
            if hi - lo >= _batch.MIN_RUN and HEADER_SIZE + 1 + TRAILER_SIZE <= lengths[lo] <= MAX_WIRE_SIZE:
                decoded = _batch.decode_run(group, self._last_seq, self._last_boot, self.reset_types,
                                            self.run_types, self._tables_for(lengths[lo]))
            if decoded is None:
                for piece in group:
                    self._accept_one(piece, out)
                continue
            self._take_run(*decoded, out)

    def _take_chunk(self, data: bytes, out: list[Frame | FrameRun]) -> bool:
        """The usual chunk of a streaming bridge, with nothing held from the last one: whole
        frames of one size, each followed by its delimiter, and no other 0x00 (no idle
        delimiters). Decoded in place as the one run :meth:`_accept_all` would make of its
        pieces; False, with nothing changed, for anything else (a damaged chunk is then cut
        and checked again by the general path, which decodes it frame by frame)."""
        n = len(data)
        m = data.count(0)
        if m < _batch.MIN_RUN or n % m or data[-1]:
            return False
        stride = n // m
        width = stride - 1
        if not HEADER_SIZE + 1 + TRAILER_SIZE <= width <= MAX_WIRE_SIZE or data[width::stride].count(0) != m:
            return False
        decoded = _batch.decode_chunk(data, m, width, self._last_seq, self._last_boot, self.reset_types,
                                      self.run_types, self._tables_for(width))
        if decoded is None:
            return False
        self._take_run(*decoded, out)
        return True

    def _tables_for(self, width: int) -> _batch.RunTables:
        """The run tables for pieces of ``width`` bytes, built on first use and kept."""
        tables = self._tables.get(width)
        if tables is None:
            tables = self._tables[width] = _batch.RunTables(width - TRAILER_SIZE)
        return tables

    def _take_run(self, run: FrameRun, gaps: int, out: list[Frame | FrameRun]) -> None:
        """Account for an accepted run and deliver it."""
        self.stats.sequence_gaps += gaps
        self.stats.frames += len(run.seq)
        self._last_seq, self._last_boot = run.seq[-1], run.boot
        self._last_frame, self._last_run = None, run
        out.append(run)

    def _accept_one(self, piece: bytes, out: list[Frame | FrameRun]) -> None:
        if len(piece) > MAX_WIRE_SIZE:
            self._reject(ProtocolError(f"more than {MAX_WIRE_SIZE} bytes without a delimiter"), oversize=True)
            return
        frame = self._accept(piece)
        if frame is not None:
            out.append(frame)

    def _reject(self, error: ProtocolError, *, oversize: bool = False) -> None:
        if oversize:
            self.stats.oversize += 1
        elif isinstance(error, CRCError):
            self.stats.crc_errors += 1
        else:
            self.stats.malformed += 1
        self.errors.append(error)

    def _accept(self, piece: bytes) -> Frame | None:
        try:  # a piece cut at the delimiters holds no 0x00: only the length is left to check
            frame = _decode_piece(piece) if len(piece) >= TRAILER_SIZE + 2 else decode_frame(piece)
        except ProtocolError as exc:
            self._reject(exc)
            return None
        last = self._last_seq
        previous = self._last_frame
        if self._last_run is not None:  # the run's last frame, as frame-by-frame decoding made it
            run, self._last_run = self._last_run, None
            previous = self._last_frame = Frame(run.type, run.seq[-1], run.payload(len(run) - 1), run.boot, run.version)
        if previous is not None and frame.seq == previous.seq and frame == previous:
            # an exact repeat of the previous frame, reset frames included (a repeated
            # HELLO must not look like a second reboot)
            self.stats.duplicates += 1
            return None
        boot_ahead = 0 if self._last_boot is None else (frame.boot - self._last_boot) % _BOOT_MOD
        if last is None:
            pass  # the first frame
        elif boot_ahead and (boot_ahead < _BOOT_MOD // 2 or frame.type in self.reset_types):
            # the sender's own evidence: it booted again (a HELLO counts even with a lower
            # counter: a reflashed bridge whose EEPROM was erased starts again at 0)
            self.stats.restarts += 1
        elif boot_ahead:
            self.stats.stale += 1  # a frame of an earlier boot, replayed: old, not new
            return None
        else:
            ahead = (frame.seq - last) % _SEQ_MOD
            forward = 0 < ahead < _SEQ_MOD // 2
            if frame.type in self.reset_types:
                if not forward:
                    self.stats.restarts += 1  # re-based by a HELLO / IDENTIFY
            elif ahead == 0 or _SEQ_MOD - ahead <= DUPLICATE_WINDOW:
                self.stats.duplicates += 1
                return None
            elif forward:
                self.stats.sequence_gaps += ahead - 1
            else:
                # far behind with the same boot counter: an old frame (a buffer replayed,
                # a delayed copy), not a restart; never deliver it as new
                self.stats.stale += 1
                return None
        self._last_seq = frame.seq
        self._last_boot = frame.boot
        self._last_frame = frame
        self.stats.frames += 1
        return frame


# the batch path builds on the names above, so it is imported last, as a module (a cycle:
# its names are looked up when a decoder runs, whichever of the two was imported first)
from . import batch as _batch  # noqa: E402
