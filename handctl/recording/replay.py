"""``replay:///path/file.hrec`` (or ``.xdf``): a recording played back through the interface it came from.

Frame *i* is delivered when the clock reaches ``t_open + (t_i - t_0) / speed``, stamped with
that time, so a controller sees the same stream, with the same spacing, as it did live.

Which clock: the one passed as ``clock=``; otherwise, when the URL gives ``speed=``, the
wall clock (real-time playback, ``speed=1`` as recorded, ``speed=2`` twice as fast);
otherwise a :class:`~handctl.clock.SimClock`, which waiting advances, as with the fakes
(tests and offline analysis run as fast as the machine goes).

End of file: iterating (``for frame in replay``) stops after the last frame; ``read()``
past the end raises :class:`~handctl.errors.DeviceTimeoutError`; ``loop=true`` starts over.

XDF files: ``replay:///path/session.xdf?stream=NAME`` plays one stream: any stream handctl
wrote (``handctl record --format xdf``, or a LabRecorder file of ``handctl stream``
outlets), or an EMG stream of another program whose channels declare voltage units.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path
from typing import Any, ClassVar

from pydantic import Field

from ..clock import Clock, SimClock, WallClock
from ..config import BackendConfig
from ..errors import CommandRangeError, ConfigError, DeviceTimeoutError, UnsupportedCommandError
from ..lifecycle import SensorBase
from ..registry import BackendURL, config_from_url, url_form_of
from ..types import DeviceInfo
from .reader import read_recording
from .xdf_session import xdf_frames

__all__ = ["ReplaySensor", "ReplayConfig"]


class ReplayConfig(BackendConfig):
    path: str = Field(min_length=1, description="the .hrec or .xdf file")
    speed: float | None = Field(None, gt=0, le=1000,
                                description="playback speed factor; given: real time on the wall clock")
    loop: bool = Field(False, description="start again after the last frame")
    stream: str | None = Field(None, min_length=1, description="the XDF stream to play (by name)")


class ReplaySensor(SensorBase[Any]):
    """Plays a recorded sensor stream; its ``info.interface`` is the recorded one."""

    interface: ClassVar[str] = "*"
    url_form: ClassVar[str] = url_form_of("replay")
    description: ClassVar[str] = "play back a handctl recording through its interface"

    def __init__(self, config: ReplayConfig, *, clock: Clock | None = None) -> None:
        if clock is None:
            clock = WallClock() if config.speed is not None else SimClock()
        super().__init__(clock=clock)
        self.config = config
        self._speed = config.speed if config.speed is not None else 1.0
        # reading a local file is not device I/O
        if Path(config.path).suffix.lower() == ".xdf":
            device, frames = xdf_frames(config.path, stream=config.stream)
            interface, info = device.interface, device.to_dict()
        else:
            if config.stream is not None:
                raise ConfigError(f"{config.path}: stream= selects a stream of an .xdf file; an .hrec holds one")
            recording = read_recording(config.path)
            interface, info, frames = recording.header.interface, dict(recording.header.info), recording.frames
        if interface == "Hand":
            raise ConfigError(f"{config.path}: hand recordings cannot be replayed as a device (commands have no effect)")
        self._frames = frames
        self._info = DeviceInfo(
            interface=interface, backend=f"replay://{config.path}", model=f"replay of {info.get('model', '?')}",
            channels=tuple(info.get("channels", ())), units=str(info.get("units", "")),
            sample_rate_hz=info.get("sample_rate_hz"),
            limits={k: tuple(v) for k, v in info.get("limits", {}).items()},
            extra={**info.get("extra", {}), "recorded_backend": info.get("backend"), "frames": len(frames)},
        )
        if not frames:
            raise ConfigError(f"{config.path}: the recording holds no frames")
        self._schedule_s = _schedule([f.timestamp for f in frames])

    @classmethod
    def from_url(cls, url: BackendURL, **kwargs: Any) -> ReplaySensor:
        if url.host:
            raise ConfigError(f"{url.raw!r}: use an absolute path with three slashes; expected {cls.url_form}")
        config = config_from_url(ReplayConfig, url, cls.url_form, path=str(Path(url.path)))
        return cls(config, **kwargs)

    def _open(self) -> None:
        self._t_open = self.clock.now()
        self._next = 0
        self._lap_offset = 0.0

    def _due(self, i: int) -> float:
        return self._t_open + (self._lap_offset + self._schedule_s[i]) / self._speed

    def __iter__(self) -> Iterator[Any]:
        """The frames in order; ends after the last one (unless ``loop=true``)."""
        while self._is_open and (self.config.loop or self._next < len(self._frames)):
            yield self.read()

    @property
    def remaining(self) -> int:
        """Frames not yet delivered in this lap."""
        return len(self._frames) - self._next

    def _read(self, timeout: float | None) -> Any:
        frames = self._frames
        if self._next >= len(frames):
            if not self.config.loop:
                raise DeviceTimeoutError(f"{self._info.backend}: the recording has ended ({len(frames)} frames)")
            # Loop: the next lap starts one mean frame period after the last frame.
            span = self._schedule_s[-1]
            self._lap_offset += span + (span / max(len(frames) - 1, 1))
            self._next = 0
        due = self._due(self._next)
        now = self.clock.now()
        if timeout is not None and due - now > timeout:
            self._wait(now + timeout)
            raise DeviceTimeoutError(f"{self._info.backend}: next frame due in {due - now:.4f} s, beyond the timeout")
        self._wait(due)
        frame = frames[self._next]
        self._next += 1
        return dataclasses.replace(frame, timestamp=due)

    def _wait(self, when: float) -> None:
        if isinstance(self.clock, SimClock):
            self.clock.advance_to(when)
        else:
            self.clock.sleep(when - self.clock.now())

    def set_excitation(self, band: str, volts: float) -> None:
        """A recording cannot change its excitation; out-of-range requests still raise
        :class:`CommandRangeError` first, as on the device."""
        self._require_open()
        lo, hi = self._info.limits.get("excitation_v", (float("-inf"), float("inf")))
        if band not in self._info.extra.get("bands", ()) or not (lo <= float(volts) <= hi):
            raise CommandRangeError(f"excitation {volts!r} V for band {band!r} is outside the recorded device's limits")
        raise UnsupportedCommandError("a replayed recording cannot change its excitation voltage")


def _schedule(timestamps: list[float]) -> list[float]:
    """Delivery time of each frame after the first, s.

    The recorded spacing, except where the timestamps step back: a file appended to by a
    second session starts its clock again, and replaying that literally would deliver
    frames with timestamps that go backwards. Such a step becomes the median forward step.
    """
    steps = [b - a for a, b in zip(timestamps, timestamps[1:])]
    forward = sorted(d for d in steps if d > 0)
    typical = forward[len(forward) // 2] if forward else 0.0
    out = [0.0]
    for d in steps:
        out.append(out[-1] + (d if d >= 0 else typical))
    return out
