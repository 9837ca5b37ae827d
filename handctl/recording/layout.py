"""How each handctl frame type becomes channels of samples and back (LSL streams, XDF files).

Pure functions, no pylsl.

One :class:`StreamLayout` per interface says the LSL content type, the channels (label,
unit, type, following the XDF meta-data conventions: ``desc/channels/channel/{label,unit,
type}``) and how a frame maps to sample rows. The outlet, the inlets, the XDF writer and
``replay://FILE.xdf`` all use these, so a frame published, recorded or replayed has one
meaning everywhere.

=================  ==============  ====================================================
interface          content type    channels (per sensor / digit, then per device)
=================  ==============  ====================================================
EMGChannel         ``EMG``         one per electrode, microvolts
FSRBand            ``FSR``         ``<sensor>`` volts, then ``<sensor>_excitation`` volts
ProximityArray     ``Proximity``   ``<sensor>`` millimeters (NaN = no valid range), then
                                   ``<sensor>_status`` (device status code)
PoseTracker        ``MoCap``       position (m), orientation quaternion x y z w,
                                   velocity (m/s), angular velocity (rad/s), confidences
Hand               ``HandState``   ``<digit>_status``, ``_current`` (A), ``_closure``,
                                   ``_force`` (N), ``_feedback_age`` (s); ``<joint>_angle``
                                   (rad); ``assist_level``; ``enabled``
=================  ==============  ====================================================

An EMG chunk or an FSR block of *n* samples is *n* LSL samples (stamped ``timestamp + i /
rate``; an FSR sample carries its block's excitation); every other frame is one sample.
Back from samples, :meth:`StreamLayout.fsr_blocks` cuts FSR rows into blocks wherever the
excitation changes or the stamps leave the sampling period. Values are ``double64``; a value a frame does not have (a
hand without force sensing) is NaN.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlsplit

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError
from ..types import DeviceInfo, EMGChunk, FSRFrame, HandState, Pose, ProximityFrame

__all__ = ["Channel", "StreamLayout", "layout_for", "info_to_json", "info_from_json", "CONTENT_TYPES", "volts_per_unit",
           "default_source_id"]

#: interface -> LSL content type
CONTENT_TYPES = {"EMGChannel": "EMG", "FSRBand": "FSR", "ProximityArray": "Proximity", "PoseTracker": "MoCap",
                 "Hand": "HandState"}
_POSE = (("PositionX", "meters"), ("PositionY", "meters"), ("PositionZ", "meters"),
         ("OrientationX", "quaternion"), ("OrientationY", "quaternion"), ("OrientationZ", "quaternion"),
         ("OrientationW", "quaternion"),
         ("VelocityX", "meters_per_second"), ("VelocityY", "meters_per_second"), ("VelocityZ", "meters_per_second"),
         ("AngularVelocityX", "radians_per_second"), ("AngularVelocityY", "radians_per_second"),
         ("AngularVelocityZ", "radians_per_second"),
         ("TrackerConfidence", "level"), ("MapperConfidence", "level"), ("Confident", "boolean"))
_HAND_DIGIT = (("status", "code"), ("current", "amperes"), ("closure", "normalized"), ("force", "newtons"),
               ("feedback_age", "seconds"))


@dataclass(frozen=True)
class Channel:
    """One LSL channel as the XDF meta-data conventions describe it."""

    label: str
    unit: str
    type: str


def _names(info: DeviceInfo, what: str) -> tuple[str, ...]:
    if not info.channels:
        raise ConfigError(f"{info.backend}: its DeviceInfo lists no {what}, so its LSL channels cannot be labelled; "
                          "open the device before publishing it")
    return tuple(info.channels)


@dataclass(frozen=True)
class StreamLayout:
    """The LSL shape of one device's frames.

    :ivar interface: the handctl interface (``"FSRBand"``...).
    :ivar content_type: the LSL stream type.
    :ivar channels: channel descriptions, in sample order.
    :ivar sample_rate_hz: nominal rate (0 = irregular, as LSL's ``IRREGULAR_RATE``).
    :ivar info: the device description the layout was built from.
    """

    interface: str
    content_type: str
    channels: tuple[Channel, ...]
    sample_rate_hz: float
    info: DeviceInfo

    @property
    def channel_count(self) -> int:
        return len(self.channels)

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(c.label for c in self.channels)

    # -- frame -> samples ------------------------------------------------------------
    def rows(self, frame: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(samples (n, channels), timestamps (n,))`` of one frame, on the frame's clock.

        :raises ValueError: a frame of another type or shape than this layout's device sends.
        """
        if self.interface == "EMGChannel":
            if not isinstance(frame, EMGChunk):
                raise ConfigError(f"expected an EMGChunk, got {type(frame).__name__}")
            self._width(frame.n_channels, "EMG channels")
            return frame.samples_v * 1e6, frame.sample_times()
        if self.interface == "FSRBand":
            if not isinstance(frame, FSRFrame):
                raise ConfigError(f"expected an FSRFrame, got {type(frame).__name__}")
            self._width(2 * frame.n_channels, "values per sample")
            excitation = np.broadcast_to(frame.excitation_v, frame.voltage_v.shape)
            return np.concatenate([frame.voltage_v, excitation], axis=1), frame.sample_times()
        row = self._row(frame)
        if row.shape != (self.channel_count,):
            raise ConfigError(f"a {type(frame).__name__} of {row.size} values does not fit the {self.channel_count} "
                             f"channels of {self.info.backend}")
        return row[None, :], np.array([float(frame.timestamp)])

    def _width(self, n: int, what: str) -> None:
        if n != self.channel_count:
            raise ConfigError(f"frame has {n} {what}; the stream of {self.info.backend} has {self.channel_count}")

    def _row(self, frame: Any) -> NDArray[np.float64]:
        if self.interface == "ProximityArray" and isinstance(frame, ProximityFrame):
            return np.concatenate([np.where(frame.valid, frame.distance_mm, np.nan), frame.status.astype(np.float64)])
        if self.interface == "PoseTracker" and isinstance(frame, Pose):
            return np.concatenate([frame.position_m, frame.orientation_xyzw, frame.velocity_m_s,
                                   frame.angular_velocity_rad_s,
                                   [frame.tracker_confidence, frame.mapper_confidence, float(frame.confident)]])
        if self.interface == "Hand" and isinstance(frame, HandState):
            n = len(self.info.digits)
            if frame.digits != self.info.digits:
                raise ConfigError(f"hand state digits {frame.digits} are not the device's {self.info.digits}")
            nan = np.full(n, np.nan)
            per_digit = [frame.status.astype(np.float64), frame.current_a, frame.closure,
                         nan if frame.force_n is None else frame.force_n,
                         nan if frame.feedback_age_s is None else frame.feedback_age_s]
            joints = np.full(len(self.info.joints), np.nan) if frame.joint_angles_rad is None else frame.joint_angles_rad
            tail = [np.nan if frame.assist_level is None else frame.assist_level, float(frame.enabled)]
            return np.concatenate([np.stack(per_digit, axis=1).ravel(), joints, tail])
        raise ConfigError(f"a {type(frame).__name__} is not a {self.interface} frame")

    # -- samples -> frame ------------------------------------------------------------
    def frame(self, row: Sequence[float] | NDArray[np.float64], timestamp: float) -> Any:
        """The frame one sample stands for (every interface but EMG, see :meth:`chunk`; an
        FSR sample becomes a one-sample block, see :meth:`fsr_blocks` for many).

        :raises ValueError: a sample of the wrong width.
        """
        r = np.asarray(row, dtype=np.float64)
        self._width(r.size, "values")
        if self.interface == "FSRBand":
            n = r.size // 2
            return FSRFrame(timestamp, r[None, :n], r[n:], self._fsr_rate())
        if self.interface == "ProximityArray":
            n = r.size // 2
            status = np.nan_to_num(r[n:], nan=255.0).clip(0, 255).astype(np.uint8)
            return ProximityFrame(timestamp, r[:n], np.isfinite(r[:n]), status)
        if self.interface == "PoseTracker":
            return Pose(timestamp, r[0:3], r[3:7], r[7:10], r[10:13], int(r[13]), int(r[14]), bool(r[15] >= 0.5))
        if self.interface == "Hand":
            digits, joints = self.info.digits, self.info.joints
            n = len(digits)
            per = r[:5 * n].reshape(n, 5)
            j = r[5 * n:5 * n + len(joints)]
            assist, enabled = r[5 * n + len(joints)], r[5 * n + len(joints) + 1]
            status = np.nan_to_num(per[:, 0], nan=255.0).clip(0, 255).astype(np.uint8)
            return HandState(timestamp, digits, status, per[:, 1], per[:, 2],
                             feedback_age_s=None if np.isnan(per[:, 4]).all() else per[:, 4],
                             joint_angles_rad=j if joints else None,
                             force_n=None if np.isnan(per[:, 3]).all() else per[:, 3],
                             assist_level=None if math.isnan(assist) else float(assist), enabled=bool(enabled >= 0.5))
        raise ConfigError(f"{self.interface} samples are read as chunks")

    def _fsr_rate(self) -> float:
        if not self.sample_rate_hz > 0:
            raise ConfigError(f"{self.info.backend}: an FSR stream without a nominal sample rate cannot be read as "
                              "blocks (publish it with the device's sample_rate_hz)")
        return self.sample_rate_hz

    def fsr_blocks(self, rows: NDArray[np.float64], timestamps: NDArray[np.float64]) -> list[FSRFrame]:
        """FSR blocks from consecutive samples ``rows`` (n, 2 * sensors) stamped ``timestamps`` (n,).

        A new block starts wherever the excitation changes or a stamp step is off the
        sampling period by more than half a period (a lost sample, a restart).

        :raises ConfigError: rows of the wrong width, or a stream without a sample rate.
        """
        r = np.asarray(rows, dtype=np.float64)
        ts = np.asarray(timestamps, dtype=np.float64)
        if r.shape[0] == 0:
            return []
        self._width(r.shape[1], "values per sample")
        rate = self._fsr_rate()
        n = r.shape[1] // 2
        period = 1.0 / rate
        exc = r[:, n:]
        changed = np.any((exc[1:] != exc[:-1]) & ~(np.isnan(exc[1:]) & np.isnan(exc[:-1])), axis=1)
        cut = np.flatnonzero(changed | (np.abs(np.diff(ts) - period) > period / 2)) + 1
        return [FSRFrame(float(ts[a]), r[a:b, :n], r[a, n:], rate)
                for a, b in zip(np.r_[0, cut].astype(int), np.r_[cut, r.shape[0]].astype(int))]

    def chunk(self, rows: NDArray[np.float64], first_timestamp: float) -> EMGChunk:
        """An EMG chunk from consecutive samples (microvolts -> volts)."""
        r = np.asarray(rows, dtype=np.float64)
        self._width(r.shape[1], "EMG channels")
        return EMGChunk(first_timestamp, r * 1e-6, self.sample_rate_hz)


def layout_for(info: DeviceInfo) -> StreamLayout:
    """The layout of a device's frames.

    :raises ConfigError: an interface that has no LSL layout (Camera), or a description
        without the channel / digit names the labels need.
    """
    rate = float(info.sample_rate_hz) if info.sample_rate_hz and math.isfinite(info.sample_rate_hz) else 0.0
    ch: list[Channel] = []
    if info.interface == "EMGChannel":
        ch = [Channel(n, "microvolts", "EMG") for n in _names(info, "EMG channels")]
    elif info.interface == "FSRBand":
        names = _names(info, "FSR sensors")
        ch = [Channel(n, "volts", "FSR") for n in names] + [Channel(f"{n}_excitation", "volts", "Excitation")
                                                              for n in names]
    elif info.interface == "ProximityArray":
        names = _names(info, "proximity sensors")
        ch = [Channel(n, "millimeters", "Distance") for n in names] + [Channel(f"{n}_status", "code", "Status")
                                                                       for n in names]
    elif info.interface == "PoseTracker":
        ch = [Channel(label, unit, label) for label, unit in _POSE]
    elif info.interface == "Hand":
        if not info.digits:
            raise ConfigError(f"{info.backend}: its DeviceInfo lists no digits; open the hand before publishing it")
        ch = [Channel(f"{d}_{what}", unit, what) for d in info.digits for what, unit in _HAND_DIGIT]
        ch += [Channel(f"{j}_angle", "radians", "angle") for j in info.joints]
        ch += [Channel("assist_level", "normalized", "assist_level"), Channel("enabled", "boolean", "enabled")]
    else:
        raise ConfigError(f"{info.backend}: a {info.interface} has no LSL stream layout (LSL carries "
                          f"{', '.join(sorted(CONTENT_TYPES))})")
    return StreamLayout(info.interface, CONTENT_TYPES[info.interface], tuple(ch), rate, info)


def info_to_json(info: DeviceInfo) -> str:
    """``DeviceInfo`` as the JSON text stored in ``desc/handctl/device_info``."""
    return json.dumps(info.to_dict(), sort_keys=True, default=str)


def info_from_json(text: str, *, source: str) -> DeviceInfo:
    """The inverse of :func:`info_to_json`.

    :raises ConfigError: text that is not a handctl device description, naming ``source``.
    """
    try:
        raw = json.loads(text)
        return DeviceInfo(
            interface=str(raw["interface"]), backend=str(raw["backend"]), model=str(raw["model"]),
            channels=tuple(raw.get("channels", ())), units=str(raw.get("units", "")),
            sample_rate_hz=raw.get("sample_rate_hz"), digits=tuple(raw.get("digits", ())),
            joints=tuple(raw.get("joints", ())), command_modes=frozenset(raw.get("command_modes", ())),
            limits={k: tuple(v) for k, v in raw.get("limits", {}).items()},
            serial_number=raw.get("serial_number"), extra=dict(raw.get("extra", {})),
        )
    except (ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"{source}: desc/handctl/device_info is not a handctl device description ({exc}); "
                          "was the stream published by handctl?") from exc


#: unit spellings -> volts per unit. Symbols are case-sensitive apart from an all-lowercase
#: spelling ("mv" is read as millivolts; "MV" would be megavolts and is refused as unknown).
_SYMBOLS = {"V": 1.0, "v": 1.0, "mV": 1e-3, "mv": 1e-3, "uV": 1e-6, "uv": 1e-6, "\u00b5V": 1e-6, "\u00b5v": 1e-6,
            "\u03bcV": 1e-6, "\u03bcv": 1e-6, "nV": 1e-9, "nv": 1e-9}
_WORDS = {"volt": 1.0, "volts": 1.0, "millivolt": 1e-3, "millivolts": 1e-3, "microvolt": 1e-6,
          "microvolts": 1e-6, "nanovolt": 1e-9, "nanovolts": 1e-9}


def volts_per_unit(unit: str) -> float | None:
    """Volts per unit of ``unit``, or ``None`` when the spelling is not a known voltage unit.

    Accepts symbols (``V``, ``mV``, ``uV``, ``µV``, ``nV``), words (``microvolts``, the XDF
    meta-data recommendation) and the power-of-ten exponents pylsl's
    ``StreamInfo.set_channel_units`` documents (``"-6"`` = 1e-6 V).
    """
    text = unit.strip()
    if text in _SYMBOLS:
        return _SYMBOLS[text]
    if text.lower() in _WORDS:
        return _WORDS[text.lower()]
    try:
        exponent = int(text)
    except ValueError:
        return None
    return 10.0**exponent if -12 <= exponent <= 3 else None


def default_source_id(info: DeviceInfo) -> str:
    """A source id that names the device, stable across restarts of the publisher.

    The backend URL's query (``seed=``, rates...) is left out: options do not change which
    device it is; the serial number, when the device reports one, is kept.
    """
    parts = urlsplit(info.backend)
    where = f"{parts.scheme}://{parts.netloc}{parts.path}" if parts.scheme else info.backend
    return f"handctl:{info.interface}:{where}" + (f":{info.serial_number}" if info.serial_number else "")
