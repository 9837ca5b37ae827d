"""The ``.hrec`` recording format: pure encode/decode functions, no I/O.

A file is the 8-byte magic ``HCREC01\\n`` followed by records. Each record is::

    u32 LE  payload length
    u32 LE  CRC-32 of the payload
    payload

The first record is the UTF-8 JSON header (schema, version, interface, frame type, the
device's ``DeviceInfo``). Every further record is one frame: ``u32 LE`` length of a JSON
description (timestamp, scalar fields, and name / dtype / shape of each array field),
the JSON, then the raw bytes of the arrays in order. Only handctl's own frame types can
be decoded (looked up by name from a fixed table) and arrays are plain numeric dtypes, so
a recording from someone else can never run code.
"""

from __future__ import annotations

import dataclasses
import json
import struct
import zlib
from typing import Any

import numpy as np

from ..errors import ConfigError, DataFileError
from ..types import DigitMotion, EMGChunk, FaultKind, FSRFrame, HandFault, HandState, ImageFrame, Pose, ProximityFrame

__all__ = ["MAGIC", "RECORDING_SUFFIX", "FRAME_CLASSES", "RecordingHeader", "encode_record", "split_record",
           "encode_frame", "decode_frame", "encode_header", "decode_header"]

MAGIC = b"HCREC01\n"
RECORDING_SUFFIX = ".hrec"
SCHEMA_VERSION = 1
_REC = struct.Struct("<II")
_LEN = struct.Struct("<I")
#: frame type name -> class; the only types a recording may contain
FRAME_CLASSES: dict[str, type[Any]] = {c.__name__: c for c in (ProximityFrame, Pose, EMGChunk, FSRFrame, HandState, ImageFrame)}
_DTYPES = {"<f8", "<f4", "|b1", "|u1", "<i8", "<i4", "<u2", "<i2"}
MAX_RECORD_BYTES = 256 * 1024 * 1024


@dataclasses.dataclass(frozen=True)
class RecordingHeader:
    """What a recording holds: the interface, the frame type and the device's capabilities."""

    interface: str
    frame_type: str
    info: dict[str, Any]
    version: int = SCHEMA_VERSION


def encode_record(payload: bytes) -> bytes:
    """Length + CRC-32 + payload."""
    return _REC.pack(len(payload), zlib.crc32(payload)) + payload


def split_record(buf: bytes | memoryview, offset: int) -> tuple[bytes, int] | None:
    """The record at ``offset`` and the next offset; ``None`` when the buffer ends inside it.

    :raises DataFileError: when the CRC does not match (the record is corrupt).
    """
    if offset + _REC.size > len(buf):
        return None
    length, crc = _REC.unpack_from(buf, offset)
    if length > MAX_RECORD_BYTES:
        raise DataFileError(f"record at byte {offset} claims {length} bytes: corrupt length")
    end = offset + _REC.size + length
    if end > len(buf):
        return None
    payload = bytes(buf[offset + _REC.size:end])
    if zlib.crc32(payload) != crc:
        raise DataFileError(f"record at byte {offset}: CRC mismatch (corrupt data)")
    return payload, end


def encode_header(header: RecordingHeader) -> bytes:
    return json.dumps({"schema": "handctl.recording", **dataclasses.asdict(header)}, sort_keys=True).encode()


def decode_header(payload: bytes, source: str) -> RecordingHeader:
    try:
        raw = json.loads(payload)
        if raw.get("schema") != "handctl.recording":
            raise ConfigError("not a handctl recording header")
        if not isinstance(raw.get("version"), int) or raw["version"] > SCHEMA_VERSION:
            raise ConfigError(f"version {raw.get('version')!r} is newer than this handctl reads ({SCHEMA_VERSION})")
        if raw.get("frame_type") not in FRAME_CLASSES:
            raise ConfigError(f"unknown frame type {raw.get('frame_type')!r}")
        return RecordingHeader(str(raw["interface"]), str(raw["frame_type"]), dict(raw["info"]), int(raw["version"]))
    except (ValueError, KeyError, TypeError) as exc:
        raise DataFileError(f"{source}: bad recording header: {exc}") from exc


def _scalar(value: Any) -> Any:
    if isinstance(value, HandFault):
        return {"kind": value.kind.value, "timestamp": value.timestamp, "digit": value.digit, "detail": value.detail,
                "motion": None if value.motion is None else int(value.motion)}
    if isinstance(value, tuple):
        return [_scalar(v) for v in value]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    return value


def encode_frame(frame: Any) -> bytes:
    """Serialise a handctl frame.

    :raises TypeError: for an object that is not a handctl frame.
    """
    name = type(frame).__name__
    if FRAME_CLASSES.get(name) is not type(frame):
        raise TypeError(f"can only record handctl frames ({sorted(FRAME_CLASSES)}), got {name}")
    scalars: dict[str, Any] = {}
    arrays: list[list[Any]] = []
    blobs: list[bytes] = []
    for f in dataclasses.fields(frame):
        value = getattr(frame, f.name)
        if isinstance(value, np.ndarray):
            arr = np.ascontiguousarray(value)
            arr = arr.astype(arr.dtype.newbyteorder("<")) if arr.dtype.byteorder == ">" else arr
            arrays.append([f.name, arr.dtype.str, list(arr.shape)])
            blobs.append(arr.tobytes())
        else:
            scalars[f.name] = _scalar(value)
    meta = json.dumps({"type": name, "scalars": scalars, "arrays": arrays}, sort_keys=True, allow_nan=True).encode()
    return _LEN.pack(len(meta)) + meta + b"".join(blobs)


def decode_frame(payload: bytes, *, source: str = "<recording>", sample_rate_hz: float | None = None) -> Any:
    """Rebuild a frame written by :func:`encode_frame`.

    An ``FSRFrame`` recorded before FSR frames became blocks (one sample: ``voltage_v``
    (N,), no ``sample_rate_hz``) is read as a one-sample block at ``sample_rate_hz`` (the
    recording header's ``info["sample_rate_hz"]``).

    :raises DataFileError: for anything that is not a well-formed handctl frame, or an old
        FSR frame without a ``sample_rate_hz`` to read it at.
    """
    try:
        (n,) = _LEN.unpack_from(payload, 0)
        meta = json.loads(payload[_LEN.size:_LEN.size + n])
        cls = FRAME_CLASSES[meta["type"]]
        kwargs: dict[str, Any] = dict(meta["scalars"])
        offset = _LEN.size + n
        for name, dtype, shape in meta["arrays"]:
            if dtype not in _DTYPES:
                raise ConfigError(f"array {name!r} has unsupported dtype {dtype!r}")
            count = int(np.prod(shape, dtype=np.int64))
            size = count * np.dtype(dtype).itemsize
            if offset + size > len(payload):
                raise ConfigError(f"array {name!r} runs past the end of the record")
            kwargs[name] = np.frombuffer(payload, dtype=dtype, count=count, offset=offset).reshape(shape)
            offset += size
        if offset != len(payload):
            raise ConfigError("trailing bytes after the arrays")
        if cls is FSRFrame and "sample_rate_hz" not in kwargs:  # a one-sample frame of before the blocks
            if not sample_rate_hz:
                raise DataFileError(f"{source}: an FSRFrame of an older handctl (one sample, no sample_rate_hz) and no "
                                    "sample_rate_hz in the recording header to read it at")
            kwargs["voltage_v"] = np.asarray(kwargs["voltage_v"])[None, :]
            kwargs["sample_rate_hz"] = float(sample_rate_hz)
        if cls is HandState:
            kwargs["digits"] = tuple(kwargs["digits"])
            for key in ("faults", "latched"):  # recordings from before the latch rule have no "latched"
                kwargs[key] = tuple(HandFault(FaultKind(f["kind"]), f["timestamp"], f["digit"], f["detail"],
                                              None if f.get("motion") is None else DigitMotion(f["motion"]))
                                    for f in kwargs.get(key, ()))
        return cls(**kwargs)
    except DataFileError:
        raise
    except (ValueError, KeyError, TypeError, struct.error, json.JSONDecodeError) as exc:
        raise DataFileError(f"{source}: bad frame record: {exc}") from exc
