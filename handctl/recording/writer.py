"""Append-only, crash-safe recording of frames."""

from __future__ import annotations

import json
import os
from pathlib import Path
from types import TracebackType
from typing import Any

from ..clock import Clock, WallClock
from ..errors import ConfigError, DataFileError
from ..types import DeviceInfo
from .format import FRAME_CLASSES, MAGIC, RecordingHeader, encode_frame, encode_header, encode_record
from .reader import read_recording

__all__ = ["Recorder"]


class Recorder:
    """Write frames to an ``.hrec`` file.

    Frames are buffered and written (and ``fsync``-ed) at least every ``flush_interval_s``
    of the clock, so a killed process loses at most that much; a torn last record is
    ignored on reading. Opening an existing file appends to it when its header matches.

    :param path: file to create or append to.
    :param info: ``DeviceInfo`` of the recorded device (stored in the header).
    :param frame_type: frame class name; taken from the first frame when omitted.
    :param flush_interval_s: longest time frames stay in memory, s.
    :param clock: decides when to flush; the device's clock is the natural choice.
    """

    def __init__(self, path: str | os.PathLike[str], info: DeviceInfo, *, flush_interval_s: float = 1.0,
                 clock: Clock | None = None, fsync: bool = True) -> None:
        if flush_interval_s < 0:
            raise ConfigError(f"flush_interval_s must be >= 0, got {flush_interval_s}")
        self.path = Path(path)
        self.info = info
        self.flush_interval_s = flush_interval_s
        self.clock = clock if clock is not None else WallClock()
        self.fsync = fsync
        self.frames_written = 0
        self._file: Any = None
        self._buffer: list[bytes] = []
        self._last_flush = 0.0
        self._frame_type: str | None = None

    def open(self) -> None:
        if self._file is not None:
            return
        try:
            if self.path.exists() and self.path.stat().st_size > 0:
                existing = read_recording(self.path)
                if existing.header.interface != self.info.interface:
                    raise DataFileError(f"{self.path}: holds a {existing.header.interface} recording, not {self.info.interface}")
                # the one header describes every frame: appending another device's frames (other
                # channels, rate, units) would make replay announce a layout its frames do not have
                ours = json.loads(json.dumps(self.info.to_dict(), sort_keys=True))
                if json.dumps(existing.header.info, sort_keys=True) != json.dumps(ours, sort_keys=True):  # NaN-safe
                    changed = sorted(k for k in set(ours) | set(existing.header.info)
                                     if ours.get(k) != existing.header.info.get(k))
                    raise DataFileError(f"{self.path}: recorded from a device with other capabilities "
                                        f"({', '.join(changed)} differ); record to a new file")
                self._frame_type = existing.header.frame_type
                self._file = open(self.path, "ab")
                self._file.truncate(existing.valid_bytes)  # drop a torn tail before appending
            else:
                self._file = open(self.path, "wb")
                self._file.write(MAGIC)
        except OSError as exc:
            raise DataFileError(f"{self.path}: cannot write ({exc.strerror or exc})") from exc
        self._last_flush = self.clock.now()

    def write(self, frame: Any) -> None:
        """Append one frame (buffered until the next flush).

        :raises TypeError: for a frame of another type than the recording holds.
        """
        if self._file is None:
            self.open()
        name = type(frame).__name__
        if self._frame_type is None:
            if name not in FRAME_CLASSES:
                raise TypeError(f"can only record handctl frames, got {name}")
            self._frame_type = name
            header = RecordingHeader(self.info.interface, name, self.info.to_dict())
            self._file.write(encode_record(encode_header(header)))
        elif name != self._frame_type:
            raise TypeError(f"this recording holds {self._frame_type} frames, got {name}")
        self._buffer.append(encode_record(encode_frame(frame)))
        self.frames_written += 1
        if self.clock.now() - self._last_flush >= self.flush_interval_s:
            self.flush()

    def flush(self) -> None:
        """Write buffered frames to disk now."""
        if self._file is None:
            return
        if self._buffer:
            self._file.write(b"".join(self._buffer))
            self._buffer.clear()
        self._file.flush()
        if self.fsync:
            os.fsync(self._file.fileno())
        self._last_flush = self.clock.now()

    def close(self) -> None:
        if self._file is None:
            return
        try:
            self.flush()
        finally:
            self._file.close()
            self._file = None

    def __enter__(self) -> Recorder:
        self.open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()
