"""XDF 1.0 files (the format LabRecorder writes and pyxdf, MNE and EEGLAB read): write and read.

A file is the magic ``XDF:`` and a sequence of chunks::

    u8      n = bytes of the length field (1, 4 or 8)
    uN LE   length of what follows (tag + content)
    u16 LE  tag: 1 FileHeader, 2 StreamHeader, 3 Samples, 4 ClockOffset, 5 Boundary, 6 StreamFooter
    ...     content; every tag but 1 and 5 starts with the u32 LE stream id

Samples content: a variable-length count (u8 n + uN), then per sample a u8 (0, or 8 when
an f64 LE timestamp follows) and the values (little-endian numbers, or per channel a
variable-length byte count and UTF-8 text for ``string`` streams). Headers and footers are
XML; footers hold ``first_timestamp``, ``last_timestamp``, ``sample_count`` and the clock
offsets. XML is parsed with ``defusedxml``; nothing in a file can run code.

The writer flushes after each samples chunk it writes, so a killed recorder leaves a file
pyxdf still reads up to the last complete chunk (footers are written by ``close()``).
"""

from __future__ import annotations

import os
import struct
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO

import defusedxml.ElementTree as SafeET
import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, DataFileError

__all__ = ["XDFWriter", "XDFStream", "read_xdf", "BOUNDARY", "XDF_FORMATS"]

MAGIC = b"XDF:"
TAG_FILE_HEADER, TAG_STREAM_HEADER, TAG_SAMPLES, TAG_CLOCK_OFFSET, TAG_BOUNDARY, TAG_STREAM_FOOTER = 1, 2, 3, 4, 5, 6
#: the fixed 16-byte boundary chunk content of the XDF specification
BOUNDARY = bytes([0x43, 0xA5, 0x46, 0xDC, 0xCB, 0xF5, 0x41, 0x0F, 0xB3, 0x0E, 0xD5, 0x46, 0x73, 0x83, 0xCB, 0xE4])
#: XDF channel_format -> numpy little-endian dtype (``string`` is handled apart)
XDF_FORMATS = {"float32": "<f4", "double64": "<f8", "int8": "<i1", "int16": "<i2", "int32": "<i4", "int64": "<i8"}
_MAX_CHUNK = 1 << 31


def _varlen(n: int) -> bytes:
    if n < 256:
        return struct.pack("<BB", 1, n)
    if n < 1 << 32:
        return struct.pack("<BI", 4, n)
    return struct.pack("<BQ", 8, n)


def encode_chunk(tag: int, content: bytes) -> bytes:
    """One chunk: length field sized to fit, tag, content."""
    return _varlen(len(content) + 2) + struct.pack("<H", tag) + content


def encode_samples(stream_id: int, fmt: str, rows: Sequence[Any] | NDArray[Any], stamps: Sequence[float]) -> bytes:
    """A Samples chunk's content. Every sample carries its timestamp.

    :raises ValueError: rows and stamps of different lengths, or an unknown format.
    """
    if len(rows) != len(stamps):
        raise ConfigError(f"{len(rows)} samples but {len(stamps)} timestamps")
    out = [struct.pack("<I", stream_id), _varlen(len(rows))]
    if fmt == "string":
        for row, ts in zip(rows, stamps):
            out.append(struct.pack("<Bd", 8, float(ts)))
            for value in row:
                data = str(value).encode("utf-8")
                out.append(_varlen(len(data)) + data)
        return b"".join(out)
    if fmt not in XDF_FORMATS:
        raise ConfigError(f"unknown XDF channel format {fmt!r}")
    arr = np.asarray(rows, dtype=XDF_FORMATS[fmt])
    if arr.ndim != 2:
        raise ConfigError(f"samples must be 2-D (samples, channels), got shape {arr.shape}")
    head = np.empty(len(rows), dtype=[("n", "u1"), ("t", "<f8")])
    head["n"], head["t"] = 8, np.asarray(stamps, dtype=np.float64)
    rec = np.empty(len(rows), dtype=[("n", "u1"), ("t", "<f8"), ("v", arr.dtype, (arr.shape[1],))])
    rec["n"], rec["t"], rec["v"] = head["n"], head["t"], arr
    out.append(rec.tobytes())
    return b"".join(out)


@dataclass
class _Open:
    name: str
    fmt: str
    count: int = 0
    first: float | None = None
    last: float | None = None
    offsets: list[tuple[float, float]] = field(default_factory=list)


class XDFWriter:
    """Write streams to one XDF 1.0 file.

    :param path: file to create (overwritten).
    :param boundary_every: a boundary chunk after every this many samples chunks, so a
        reader can resynchronise after a corrupt region (LabRecorder writes one every 10 s).
    """

    def __init__(self, path: str | os.PathLike[str], *, boundary_every: int = 100) -> None:
        self.path = Path(path)
        self.boundary_every = boundary_every
        self._file: BinaryIO | None = None
        self._streams: dict[int, _Open] = {}
        self._chunks = 0

    def open(self) -> None:
        """Create the file and write the file header.

        :raises DataFileError: the file cannot be written.
        """
        if self._file is not None:
            return
        try:
            self._file = open(self.path, "wb")
            self._file.write(MAGIC)
            header = b'<?xml version="1.0"?><info><version>1.0</version><writer>handctl</writer></info>'
            self._file.write(encode_chunk(TAG_FILE_HEADER, header))
        except OSError as exc:
            raise DataFileError(f"{self.path}: cannot write ({exc.strerror or exc})") from exc

    def _write(self, data: bytes) -> None:
        if self._file is None:
            self.open()
        assert self._file is not None
        try:
            self._file.write(data)
            self._file.flush()
        except OSError as exc:
            raise DataFileError(f"{self.path}: cannot write ({exc.strerror or exc})") from exc

    def add_stream(self, header: ET.Element) -> int:
        """Declare a stream from its ``<info>`` element (name, type, channel_count,
        nominal_srate, channel_format, source_id, desc...). Returns its stream id.

        :raises ValueError: a header without a known channel_format or channel_count.
        """
        fmt = header.findtext("channel_format") or ""
        if fmt != "string" and fmt not in XDF_FORMATS:
            raise ConfigError(f"stream header has channel_format {fmt!r}; expected one of {sorted(XDF_FORMATS)}, string")
        int(header.findtext("channel_count") or "x")
        stream_id = len(self._streams) + 1
        self._streams[stream_id] = _Open(header.findtext("name") or "", fmt)
        xml = b'<?xml version="1.0"?>' + ET.tostring(header, encoding="utf-8", xml_declaration=False)
        self._write(encode_chunk(TAG_STREAM_HEADER, struct.pack("<I", stream_id) + xml))
        return stream_id

    def write_samples(self, stream_id: int, rows: Sequence[Any] | NDArray[Any], stamps: Sequence[float]) -> None:
        """Append samples (one row per sample) with their timestamps, s."""
        s = self._streams[stream_id]
        if len(stamps) == 0:
            return
        self._write(encode_chunk(TAG_SAMPLES, encode_samples(stream_id, s.fmt, list(rows) if s.fmt == "string"
                                                              else rows, stamps)))
        s.count += len(stamps)
        s.first = float(stamps[0]) if s.first is None else s.first
        s.last = float(stamps[-1])
        self._chunks += 1
        if self._chunks % self.boundary_every == 0:
            self._write(encode_chunk(TAG_BOUNDARY, BOUNDARY))

    def write_clock_offset(self, stream_id: int, collection_time: float, offset_s: float) -> None:
        """Record that at ``collection_time`` (recorder clock) the stream's clock was
        ``offset_s`` behind (readers add it to the stream's timestamps)."""
        self._streams[stream_id].offsets.append((float(collection_time), float(offset_s)))
        self._write(encode_chunk(TAG_CLOCK_OFFSET, struct.pack("<Idd", stream_id, collection_time, offset_s)))

    def close(self) -> None:
        """Write every stream's footer and close (idempotent)."""
        if self._file is None:
            return
        try:
            for stream_id, s in self._streams.items():
                info = ET.Element("info")
                ET.SubElement(info, "first_timestamp").text = repr(s.first if s.first is not None else 0.0)
                ET.SubElement(info, "last_timestamp").text = repr(s.last if s.last is not None else 0.0)
                ET.SubElement(info, "sample_count").text = str(s.count)
                offsets = ET.SubElement(info, "clock_offsets")
                for t, v in s.offsets:
                    node = ET.SubElement(offsets, "offset")
                    ET.SubElement(node, "time").text = repr(t)
                    ET.SubElement(node, "value").text = repr(v)
                xml = b'<?xml version="1.0"?>' + ET.tostring(info, encoding="utf-8")
                self._write(encode_chunk(TAG_STREAM_FOOTER, struct.pack("<I", stream_id) + xml))
        finally:
            self._file.close()
            self._file = None

    def __enter__(self) -> XDFWriter:
        self.open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


@dataclass
class XDFStream:
    """One stream of an XDF file.

    :ivar stream_id: the file's id for it.
    :ivar header: the stream header's ``<info>`` element.
    :ivar samples: (n, channels) numbers, or a list of string rows for ``string`` streams.
    :ivar timestamps: (n,) s, as recorded (no clock offsets applied).
    :ivar clock_offsets: ``(collection_time, offset)`` pairs.
    :ivar footer: the footer's ``<info>`` element, ``None`` when the file has none (a crash).
    """

    stream_id: int
    header: ET.Element
    samples: Any
    timestamps: NDArray[np.float64]
    clock_offsets: list[tuple[float, float]]
    footer: ET.Element | None = None

    @property
    def name(self) -> str:
        return self.header.findtext("name") or ""

    @property
    def type(self) -> str:
        return self.header.findtext("type") or ""

    @property
    def channel_format(self) -> str:
        return self.header.findtext("channel_format") or ""


def _read_varlen(buf: bytes, pos: int, where: str) -> tuple[int, int]:
    if pos >= len(buf):
        raise DataFileError(f"{where}: file ends inside a length field")
    n = buf[pos]
    if n not in (1, 4, 8):
        raise DataFileError(f"{where}: bad length-field size {n} at byte {pos}")
    if pos + 1 + n > len(buf):
        raise DataFileError(f"{where}: file ends inside a length field")
    value = int.from_bytes(buf[pos + 1:pos + 1 + n], "little")
    return value, pos + 1 + n


def _xml(data: bytes, where: str) -> ET.Element:
    try:
        return SafeET.fromstring(data)  # type: ignore[no-any-return]
    except Exception as exc:  # defusedxml raises several error types for hostile XML
        raise DataFileError(f"{where}: bad XML ({exc})") from exc


def _decode_samples(content: bytes, fmt: str, channels: int, where: str) -> tuple[list[Any], list[float]]:
    count, pos = _read_varlen(content, 4, where)
    rows: list[Any] = []
    stamps: list[float] = []
    last = 0.0
    size = np.dtype(XDF_FORMATS[fmt]).itemsize * channels if fmt != "string" else 0
    for _ in range(count):
        if pos >= len(content):
            raise DataFileError(f"{where}: samples chunk ends early")
        has_ts = content[pos]
        pos += 1
        if has_ts == 8:
            (last,) = struct.unpack_from("<d", content, pos)
            pos += 8
        elif has_ts != 0:
            raise DataFileError(f"{where}: bad timestamp size {has_ts}")
        else:
            last = float("nan")  # filled in from the nominal rate below
        stamps.append(last)
        if fmt == "string":
            row = []
            for _c in range(channels):
                n, pos = _read_varlen(content, pos, where)
                row.append(content[pos:pos + n].decode("utf-8", errors="replace"))
                pos += n
            rows.append(row)
        else:
            if pos + size > len(content):
                raise DataFileError(f"{where}: samples chunk ends early")
            rows.append(np.frombuffer(content, dtype=XDF_FORMATS[fmt], count=channels, offset=pos))
            pos += size
    return rows, stamps


def read_xdf(path: str | os.PathLike[str]) -> list[XDFStream]:
    """Every stream of an XDF file, in stream-id order.

    Samples written without a timestamp get ``previous + 1 / nominal_srate``. A file cut
    off inside a chunk (a crashed recorder) is read up to its last complete chunk.

    :raises DataFileError: a missing file, a wrong magic, or a malformed chunk.
    """
    p = Path(path)
    try:
        buf = p.read_bytes()
    except OSError as exc:
        raise DataFileError(f"{p}: cannot read ({exc.strerror or exc})") from exc
    if not buf.startswith(MAGIC):
        raise DataFileError(f"{p}: not an XDF file (no 'XDF:' magic)")
    pos = len(MAGIC)
    headers: dict[int, ET.Element] = {}
    data: dict[int, tuple[list[Any], list[float]]] = {}
    offsets: dict[int, list[tuple[float, float]]] = {}
    footers: dict[int, ET.Element] = {}
    while pos < len(buf):
        where = f"{p} at byte {pos}"
        try:
            length, body = _read_varlen(buf, pos, where)
        except DataFileError:
            break  # torn tail
        if length < 2 or length > _MAX_CHUNK or body + length > len(buf):
            if body + length > len(buf):
                break  # torn tail
            raise DataFileError(f"{where}: bad chunk length {length}")
        (tag,) = struct.unpack_from("<H", buf, body)
        content = buf[body + 2:body + length]
        pos = body + length
        if tag in (TAG_FILE_HEADER, TAG_BOUNDARY):
            continue
        if len(content) < 4:
            raise DataFileError(f"{where}: chunk with tag {tag} too short for a stream id")
        (sid,) = struct.unpack_from("<I", content, 0)
        if tag == TAG_STREAM_HEADER:
            headers[sid] = _xml(content[4:], where)
            data[sid] = ([], [])
            offsets[sid] = []
        elif sid not in headers:
            raise DataFileError(f"{where}: chunk for stream {sid} before its header")
        elif tag == TAG_SAMPLES:
            h = headers[sid]
            fmt = h.findtext("channel_format") or ""
            if fmt != "string" and fmt not in XDF_FORMATS:
                raise DataFileError(f"{where}: stream {sid} has unsupported channel_format {fmt!r}")
            rows, stamps = _decode_samples(content, fmt, int(h.findtext("channel_count") or 0), where)
            data[sid][0].extend(rows)
            data[sid][1].extend(stamps)
        elif tag == TAG_CLOCK_OFFSET:
            if len(content) < 20:
                raise DataFileError(f"{where}: short clock offset chunk")
            offsets[sid].append(struct.unpack_from("<dd", content, 4))
        elif tag == TAG_STREAM_FOOTER:
            footers[sid] = _xml(content[4:], where)
    out = []
    for sid in sorted(headers):
        h = headers[sid]
        rows, stamps = data[sid]
        ts = np.asarray(stamps, dtype=np.float64)
        rate = float(h.findtext("nominal_srate") or 0)
        for i in np.flatnonzero(np.isnan(ts)):
            ts[i] = (ts[i - 1] + 1.0 / rate) if i > 0 and rate > 0 else 0.0
        n = int(h.findtext("channel_count") or 0)
        fmt = h.findtext("channel_format") or ""
        samples: Any = rows if fmt == "string" else (np.asarray(rows, dtype=np.float64).reshape(len(rows), n)
                                                      if rows else np.zeros((0, n)))
        out.append(XDFStream(sid, h, samples, ts, offsets[sid], footers.get(sid)))
    return out


def header_element(fields: Iterable[tuple[str, str]], desc: ET.Element | None = None) -> ET.Element:
    """An ``<info>`` stream header from ``(tag, text)`` pairs and an optional ``<desc>``."""
    info = ET.Element("info")
    for tag, text in fields:
        ET.SubElement(info, tag).text = text
    if desc is not None:
        info.append(desc)
    return info
