"""handctl.drivers.bridge.framing as it was before the speed-ups (commit 90cc152), unchanged: the
reference the faster decoder must match bit for bit (frames, counters and errors). Not used by the library."""

from __future__ import annotations

import binascii
from collections import deque
from dataclasses import dataclass, field, fields

from handctl.errors import ProtocolError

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
    trailer = piece[-TRAILER_SIZE:]
    if any(b < 0x80 for b in trailer):
        raise ProtocolError("malformed trailer (a byte without bit 7)")
    value = 0
    for b in trailer:
        value = (value << 7) | (b & 0x7F)
    stuffed = piece[:-TRAILER_SIZE]
    if (value & 0xFFF) != len(stuffed):
        raise ProtocolError(f"length mismatch: trailer says {value & 0xFFF} stuffed bytes, got {len(stuffed)} (truncated or merged frame)")
    if (value >> 12) != crc16_ccitt_false(stuffed):
        raise CRCError(f"CRC mismatch: trailer 0x{value >> 12:04X}, computed 0x{crc16_ccitt_false(stuffed):04X}")
    body = cobs_decode(stuffed)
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
    """

    reset_types: frozenset[int] = frozenset()
    keep_errors: int = 32
    stats: LinkStats = field(default_factory=LinkStats)
    errors: deque[ProtocolError] = field(init=False)

    def __post_init__(self) -> None:
        self.errors = deque(maxlen=self.keep_errors)
        self._buffer = bytearray()
        self._discarding = False
        self._last_seq: int | None = None
        self._last_boot: int | None = None
        self._last_frame: Frame | None = None

    def reset(self) -> None:
        """Forget buffered bytes and the sequence state (e.g. after reopening a port)."""
        self._buffer.clear()
        self._discarding = False
        self._last_seq = None
        self._last_boot = None
        self._last_frame = None

    def feed(self, data: bytes) -> list[Frame]:
        """Consume ``data`` and return the frames it completed, in order."""
        self.stats.bytes += len(data)
        frames: list[Frame] = []
        start = 0
        view = bytes(data)
        while True:
            end = view.find(b"\x00", start)
            chunk = view[start:] if end < 0 else view[start:end]
            if not self._discarding:
                self._buffer += chunk
                if len(self._buffer) > MAX_WIRE_SIZE:
                    # no delimiter for longer than any frame: line noise or a lost 0x00
                    self._reject(ProtocolError(f"more than {MAX_WIRE_SIZE} bytes without a delimiter"), oversize=True)
                    self._buffer.clear()
                    self._discarding = True
            if end < 0:
                return frames
            piece = bytes(self._buffer)
            self._buffer.clear()
            discarded, self._discarding = self._discarding, False
            start = end + 1
            if discarded or not piece:
                continue  # the tail of an oversize run, or idle delimiters
            frame = self._accept(piece)
            if frame is not None:
                frames.append(frame)

    def _reject(self, error: ProtocolError, *, oversize: bool = False) -> None:
        if oversize:
            self.stats.oversize += 1
        elif isinstance(error, CRCError):
            self.stats.crc_errors += 1
        else:
            self.stats.malformed += 1
        self.errors.append(error)

    def _accept(self, piece: bytes) -> Frame | None:
        try:
            frame = decode_frame(piece)
        except ProtocolError as exc:
            self._reject(exc)
            return None
        last = self._last_seq
        if frame == self._last_frame:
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
