"""Choosing and checking an LSL stream: identity (name, source id, host), format, units.

Pure functions over objects with the pylsl ``StreamInfo`` methods (``name()``, ``type()``,
``channel_count()``, ``nominal_srate()``, ``channel_format()``, ``source_id()``,
``hostname()``, ``uid()``, ``desc()``), so the rules can be read and tested on their own.
pylsl itself is never imported here.

Why the identity rule matters: LSL discovery is a multicast on the local network and any
machine can publish a stream with any name. A prosthesis controller that opened "the
stream called MyoEMG" would follow whichever machine answered first. So a stream is
accepted only when its source id (and, when pinned, its host) is the configured one, or,
when no source id is configured, when it is the *only* stream with that name.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ...errors import ConfigError, DeviceNotFoundError
from ...recording.layout import volts_per_unit

__all__ = ["StreamIdentity", "describe", "select_stream", "check_format", "volts_per_unit", "channel_desc"]

@dataclass(frozen=True)
class StreamIdentity:
    """What a stream says it is, as seen by the resolver."""

    name: str
    source_id: str
    hostname: str
    uid: str

    def __str__(self) -> str:
        return f"source_id={self.source_id!r} on host {self.hostname!r}"


def describe(info: Any) -> StreamIdentity:
    return StreamIdentity(str(info.name()), str(info.source_id()), str(info.hostname()), str(info.uid()))


def select_stream(found: Sequence[Any], *, name: str, source_id: str | None, hostname: str | None,
                  waited_s: float) -> Any:
    """The one stream of ``found`` that may be opened.

    :param found: resolver results (duplicates by uid are merged).
    :param waited_s: how long the resolver listened, quoted in errors.
    :raises DeviceNotFoundError: no stream with that name, or none with the pinned identity.
    :raises ConfigError: more than one stream qualifies (the caller must pin which one).
    """
    unique: dict[str, Any] = {}
    for info in found:
        if info.name() == name:
            unique.setdefault(str(info.uid()), info)
    named = list(unique.values())
    if not named:
        raise DeviceNotFoundError(f"no LSL stream named {name!r} answered within {waited_s:g} s")
    seen = ", ".join(str(describe(i)) for i in named)
    matches = [i for i in named
               if (source_id is None or i.source_id() == source_id) and (hostname is None or i.hostname() == hostname)]
    pinned = " and ".join(p for p in (f"source_id={source_id!r}" if source_id is not None else "",
                                      f"hostname={hostname!r}" if hostname is not None else "") if p)
    if not matches:
        raise DeviceNotFoundError(
            f"{len(named)} LSL stream(s) named {name!r} answered ({seen}) but none has {pinned}; "
            "a stream with the right name but another identity is never opened"
        )
    if len(matches) > 1:
        how = "pin hostname= as well, or stop the duplicate sender" if source_id is not None else \
            "add ?source_id=<id> (and &hostname=<host>) to the URL to say which one is yours"
        raise ConfigError(
            f"{len(matches)} LSL streams named {name!r}{' with ' + pinned if pinned else ''} answered ({seen}); "
            f"refusing to guess which one controls the device: {how}"
        )
    return matches[0]


def check_format(info: Any, *, stream_type: str, channels: int | None, sample_rate_hz: float | None,
                 channel_format: str | None, format_names: dict[int, str]) -> None:
    """Refuse a stream whose declaration differs from the configuration.

    :param format_names: pylsl ``cf_*`` constant -> name (``"float32"``...).
    :raises ConfigError: naming each difference and the option that would accept it.
    """
    problems = []
    if info.type() != stream_type:
        problems.append(f"type is {info.type()!r}, expected {stream_type!r} (type=)")
    n = int(info.channel_count())
    if channels is not None and n != channels:
        problems.append(f"it has {n} channels, expected {channels} (channels=)")
    rate = float(info.nominal_srate())
    if not (math.isfinite(rate) and rate > 0):
        problems.append("it has an irregular rate (nominal_srate 0); EMG needs a fixed sampling rate")
    elif sample_rate_hz is not None and abs(rate - sample_rate_hz) > 1e-9 * sample_rate_hz:
        problems.append(f"its nominal rate is {rate:g} Hz, expected {sample_rate_hz:g} Hz (sample_rate_hz=)")
    fmt = format_names.get(int(info.channel_format()), f"format code {info.channel_format()}")
    if fmt == "string" or fmt not in format_names.values():
        problems.append(f"its channel format is {fmt}; EMG needs a numeric format")
    elif channel_format is not None and fmt != channel_format:
        problems.append(f"its channel format is {fmt}, expected {channel_format} (channel_format=)")
    if problems:
        raise ConfigError(f"LSL stream {info.name()!r} ({describe(info)}) does not match the configuration: "
                          + "; ".join(problems))


def channel_desc(full_info: Any, unit: str | None) -> tuple[tuple[str, ...], tuple[float, ...], tuple[str, ...]]:
    """Channel labels, volts-per-unit scale and declared unit per channel, from the full
    stream description (``desc()/channels/channel/{label,unit}``).

    A resolver's ``StreamInfo`` has an empty ``desc()``; pass ``StreamInlet.info()``.

    :param unit: the URL's ``unit=``: used for channels whose unit is missing or not a
        known voltage unit; it must agree with every channel that declares a known unit.
    :raises ConfigError: a channel's unit is unknown and no ``unit=`` is given, or a
        declared unit contradicts ``unit=``.
    """
    n = int(full_info.channel_count())
    labels: list[str] = []
    declared: list[str] = []
    ch = full_info.desc().child("channels").child("channel")
    while not ch.empty() and len(labels) < n:
        labels.append(ch.child_value("label").strip() or f"ch{len(labels)}")
        declared.append(ch.child_value("unit").strip())
        ch = ch.next_sibling("channel")
    labels += [f"ch{i}" for i in range(len(labels), n)]
    declared += [""] * (n - len(declared))
    override = volts_per_unit(unit) if unit is not None else None
    scales: list[float] = []
    for label, text in zip(labels, declared):
        scale = volts_per_unit(text) if text else None
        if scale is not None and override is not None and not math.isclose(scale, override):
            raise ConfigError(f"LSL stream {full_info.name()!r}: channel {label} declares unit {text!r} but the URL says "
                              f"unit={unit}; remove unit= or fix the sender's metadata")
        if scale is None and override is None:
            what = f"declares unit {text!r}, which is not a voltage unit handctl knows" if text else "declares no unit"
            raise ConfigError(f"LSL stream {full_info.name()!r}: channel {label} {what}; add unit=uV (or mV, V) to the "
                              "URL to say what its numbers are")
        scales.append(scale if scale is not None else float(override))  # type: ignore[arg-type]
    return tuple(labels), tuple(scales), tuple(declared)
