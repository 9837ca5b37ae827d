"""handctl frames in XDF files: write devices' frames and markers, export ``.hrec``, read back.

A stream's header carries the same description as its LSL outlet (XDF channel
conventions, ``desc/acquisition``, ``desc/handctl/device_info``), so a file written here
and one LabRecorder wrote from ``handctl stream`` outlets read back the same way.

Timestamps are written as the frames carry them (the device's clock, or this machine's
LSL clock for frames from LSL inlets), with a clock offset of 0 at the first and last
sample of each stream: XDF readers such as ``pyxdf.load_xdf`` add the interpolated
offset, which leaves them unchanged.
"""

from __future__ import annotations

import dataclasses
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from ..errors import ConfigError, DataFileError
from ..types import DeviceInfo, EMGChunk
from .layout import StreamLayout, default_source_id, info_from_json, info_to_json, layout_for, volts_per_unit
from .reader import read_recording
from .xdf import XDFStream, XDFWriter, header_element, read_xdf

__all__ = ["XDFSession", "export_xdf", "xdf_frames", "stream_header"]


def stream_header(layout: StreamLayout, *, name: str, source_id: str) -> ET.Element:
    """The XDF ``<info>`` of a device's stream (as its LSL outlet describes it)."""
    info = layout.info
    desc = ET.Element("desc")
    chans = ET.SubElement(desc, "channels")
    for c in layout.channels:
        node = ET.SubElement(chans, "channel")
        ET.SubElement(node, "label").text = c.label
        ET.SubElement(node, "unit").text = c.unit
        ET.SubElement(node, "type").text = c.type
    acq = ET.SubElement(desc, "acquisition")
    ET.SubElement(acq, "manufacturer").text = "handctl"
    ET.SubElement(acq, "model").text = info.model
    if info.serial_number:
        ET.SubElement(acq, "serial_number").text = info.serial_number
    own = ET.SubElement(desc, "handctl")
    ET.SubElement(own, "interface").text = info.interface
    ET.SubElement(own, "device_info").text = info_to_json(info)
    return header_element([("name", name), ("type", layout.content_type), ("channel_count", str(layout.channel_count)),
                           ("nominal_srate", repr(layout.sample_rate_hz)), ("channel_format", "double64"),
                           ("source_id", source_id)], desc)


@dataclass
class _Stream:
    sid: int
    layout: StreamLayout | None
    first: float | None = None
    last: float | None = None


class XDFSession:
    """Several devices' frames (and marker strings) in one XDF file.

        with XDFSession("session.xdf") as xdf:
            emg_id = xdf.add_device(emg.info, name="EMG")
            xdf.write(emg_id, emg.read())

    :param path: the file (overwritten).
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._writer = XDFWriter(path)
        self._streams: dict[int, _Stream] = {}

    def add_device(self, info: DeviceInfo, *, name: str | None = None, source_id: str | None = None) -> int:
        """Declare a device's stream; returns the handle for :meth:`write`.

        :raises ConfigError: an interface XDF streams do not carry here (Camera).
        """
        layout = layout_for(info)
        sid = self._writer.add_stream(stream_header(layout, name=name or info.backend,
                                                    source_id=source_id or default_source_id(info)))
        self._streams[sid] = _Stream(sid, layout)
        return sid

    def add_markers(self, name: str = "handctl-markers") -> int:
        """Declare an irregular string stream of markers; returns its handle."""
        sid = self._writer.add_stream(header_element([("name", name), ("type", "Markers"), ("channel_count", "1"),
                                                      ("nominal_srate", "0.0"), ("channel_format", "string"),
                                                      ("source_id", f"handctl:markers:{name}")]))
        self._streams[sid] = _Stream(sid, None)
        return sid

    def write(self, handle: int, frame: Any) -> None:
        """Append one frame of the device behind ``handle``.

        :raises ValueError: a frame that does not fit the device's layout.
        """
        s = self._streams[handle]
        if s.layout is None:
            raise ConfigError("this handle is a marker stream: use mark()")
        rows, stamps = s.layout.rows(frame)
        self._writer.write_samples(handle, rows, stamps.tolist())
        self._note(s, float(stamps[0]), float(stamps[-1]))

    def mark(self, handle: int, text: str, timestamp: float) -> None:
        """Append one marker string at ``timestamp``, s."""
        s = self._streams[handle]
        self._writer.write_samples(handle, [[text]], [timestamp])
        self._note(s, timestamp, timestamp)

    def _note(self, s: _Stream, first: float, last: float) -> None:
        if s.first is None:
            s.first = first
            self._writer.write_clock_offset(s.sid, first, 0.0)
        s.last = last

    def close(self) -> None:
        """Write closing clock offsets and the footers (idempotent)."""
        for s in self._streams.values():
            if s.last is not None and s.last != s.first:
                self._writer.write_clock_offset(s.sid, s.last, 0.0)
        self._writer.close()

    def __enter__(self) -> XDFSession:
        self._writer.open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def export_xdf(hrec: str | os.PathLike[str], xdf: str | os.PathLike[str], *, name: str | None = None) -> int:
    """Convert an ``.hrec`` recording to an XDF file with one stream. Returns the frame count.

    :raises DataFileError: an unreadable recording. :raises ConfigError: a Camera recording.
    """
    rec = read_recording(hrec)
    info = info_from_json(_json(rec.header.info), source=str(hrec))
    with XDFSession(xdf) as out:
        sid = out.add_device(info, name=name or Path(hrec).stem)
        for frame in rec.frames:
            out.write(sid, frame)
    return len(rec.frames)


def _json(raw: dict[str, Any]) -> str:
    import json

    return json.dumps(raw, default=str)


def _foreign_emg(stream: XDFStream, source: str) -> DeviceInfo:
    """A DeviceInfo for an EMG stream another program wrote (units from its channel desc)."""
    n = int(stream.header.findtext("channel_count") or 0)
    labels, scales = [], []
    chans = stream.header.find("desc/channels")
    nodes = list(chans.findall("channel")) if chans is not None else []
    for i in range(n):
        node = nodes[i] if i < len(nodes) else None
        labels.append((node.findtext("label") if node is not None else None) or f"ch{i}")
        unit = (node.findtext("unit") if node is not None else None) or ""
        scale = volts_per_unit(unit)
        if scale is None:
            raise ConfigError(f"{source}: EMG stream {stream.name!r} channel {labels[-1]} declares unit {unit!r}, "
                              "not a voltage unit handctl knows")
        scales.append(scale)
    rate = float(stream.header.findtext("nominal_srate") or 0)
    if rate <= 0:
        raise ConfigError(f"{source}: EMG stream {stream.name!r} has no nominal rate; EMG replay needs one")
    return DeviceInfo(interface="EMGChannel", backend=f"xdf:{stream.name}", model=f"XDF stream {stream.name!r}",
                      channels=tuple(labels), units="V", sample_rate_hz=rate,
                      extra={"volts_per_unit": scales, "source_id": stream.header.findtext("source_id") or ""})


def xdf_frames(path: str | os.PathLike[str], *, stream: str | None = None,
               chunk_s: float = 0.01) -> tuple[DeviceInfo, list[Any]]:
    """The frames of one stream of an XDF file: streams handctl wrote (any interface) and
    EMG streams of other programs (channel units from their description).

    :param stream: the stream's name; may be omitted when one stream qualifies.
    :param chunk_s: EMG samples and FSR blocks are cut into pieces of this length (and at every gap),
        since XDF does not keep the original chunking.
    :raises ConfigError: no such stream, several candidates, or one that cannot be replayed.
    :raises DataFileError: a malformed file.
    """
    streams = read_xdf(path)
    usable = [s for s in streams if s.header.find("desc/handctl/device_info") is not None or s.type == "EMG"]
    names = [s.name for s in streams]
    if stream is not None:
        chosen = [s for s in streams if s.name == stream]
        if not chosen:
            raise ConfigError(f"{path}: no stream named {stream!r}; the file has {names}")
    else:
        chosen = usable
        if len(chosen) != 1:
            raise ConfigError(f"{path}: {len(chosen)} replayable streams ({[s.name for s in chosen]} of {names}); "
                              "say which with ?stream=NAME")
    s = chosen[0]
    text = s.header.findtext("desc/handctl/device_info")
    if text:
        info = info_from_json(text, source=f"{path} stream {s.name!r}")
        layout = layout_for(info)
        scale = None
    elif s.type == "EMG" and s.channel_format != "string":
        info = _foreign_emg(s, str(path))
        layout = layout_for(info)
        scale = np.asarray(info.extra["volts_per_unit"]) * 1e6  # layout.chunk reads microvolts
    else:
        raise ConfigError(f"{path}: stream {s.name!r} (type {s.type!r}) was not written by handctl and is not EMG; "
                          "it cannot be replayed as a device")
    if layout.channel_count != s.samples.shape[1]:
        raise DataFileError(f"{path}: stream {s.name!r} has {s.samples.shape[1]} channels, its description {layout.channel_count}")
    if info.interface == "FSRBand":
        return info, _fsr_blocks(layout, s.samples, s.timestamps, chunk_s)
    if info.interface != "EMGChannel":
        return info, [layout.frame(row, float(t)) for row, t in zip(s.samples, s.timestamps)]
    rows = s.samples if scale is None else s.samples * scale[None, :]
    return info, _emg_chunks(layout, rows, s.timestamps, chunk_s)


def _fsr_blocks(layout: StreamLayout, rows: Any, ts: Any, chunk_s: float) -> list[Any]:
    """FSR blocks of at most ``chunk_s`` each, cut where the excitation or the timing breaks."""
    per = max(1, int(round(chunk_s * layout.sample_rate_hz))) if layout.sample_rate_hz > 0 else 1
    out: list[Any] = []
    for block in layout.fsr_blocks(rows, ts):
        for a in range(0, block.n_samples, per):
            out.append(dataclasses.replace(block, timestamp=block.timestamp + a / block.sample_rate_hz,
                                           voltage_v=block.voltage_v[a:a + per]))
    return out


def _emg_chunks(layout: StreamLayout, rows: Any, ts: Any, chunk_s: float) -> list[EMGChunk]:
    period = 1.0 / layout.sample_rate_hz
    per = max(1, int(round(chunk_s / period)))
    breaks = np.flatnonzero((np.diff(ts) > 1.5 * period) | (np.diff(ts) <= 0)) + 1
    out: list[EMGChunk] = []
    for seg_start, seg_end in zip(np.r_[0, breaks], np.r_[breaks, len(ts)]):
        for a in range(int(seg_start), int(seg_end), per):
            b = min(a + per, int(seg_end))
            out.append(layout.chunk(rows[a:b], float(ts[a])))
    return out
