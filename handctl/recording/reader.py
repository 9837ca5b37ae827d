"""Reading ``.hrec`` recordings."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import DataFileError
from .format import MAGIC, RecordingHeader, decode_frame, decode_header, split_record

__all__ = ["Recording", "read_recording"]


@dataclass(frozen=True)
class Recording:
    """A decoded recording.

    :ivar header: interface, frame type and device info.
    :ivar frames: the frames, in recorded order.
    :ivar truncated: True when the file ended inside a record (a crash mid-write); the
        partial record is ignored.
    :ivar valid_bytes: length of the well-formed prefix of the file.
    """

    header: RecordingHeader
    frames: list[Any]
    truncated: bool
    valid_bytes: int


def read_recording(path: str | os.PathLike[str]) -> Recording:
    """Read a whole recording.

    :raises DataFileError: naming the file for a missing file, a wrong magic, a bad header
        or a corrupt record before the end of the file.
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise DataFileError(f"{p}: cannot read ({exc.strerror or exc})") from exc
    if not data.startswith(MAGIC):
        raise DataFileError(f"{p}: not a handctl recording (bad magic)")
    offset = len(MAGIC)
    try:
        first = split_record(data, offset)
        if first is None:
            raise DataFileError(f"{p}: recording has no complete header")
        header = decode_header(first[0], str(p))
        rate = header.info.get("sample_rate_hz")  # for the one-sample FSR frames of older recordings
        offset = first[1]
        frames = []
        while True:
            rec = split_record(data, offset)
            if rec is None:
                break
            frames.append(decode_frame(rec[0], source=f"{p} at byte {offset}", sample_rate_hz=rate))
            offset = rec[1]
    except DataFileError as exc:
        raise DataFileError(f"{p}: {exc}" if str(p) not in str(exc) else str(exc)) from exc
    return Recording(header, frames, truncated=offset < len(data), valid_bytes=offset)
