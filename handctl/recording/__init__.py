"""Crash-safe recordings of sensor streams, and their replay as a device backend.

    from handctl.recording import Recorder, read_recording
    with Recorder("emg.hrec", emg.info, clock=emg_clock) as rec:
        for _ in range(100):
            rec.write(emg.read())
    frames = read_recording("emg.hrec").frames

``handctl.open("replay:///path/emg.hrec")`` plays a recording back through the interface it
was recorded from, so a session recorded on hardware re-runs offline.

XDF 1.0 files (LabRecorder's format): :mod:`~handctl.recording.xdf` writes and reads them,
:class:`~handctl.recording.xdf_session.XDFSession` records devices' frames and markers,
``replay:///path/session.xdf?stream=NAME`` plays one stream. The channel layout of every
frame type (shared with the LSL outlets) is :mod:`~handctl.recording.layout`.
"""

from .format import RECORDING_SUFFIX, RecordingHeader, decode_frame, encode_frame
from .reader import Recording, read_recording
from .writer import Recorder

__all__ = ["Recorder", "Recording", "RecordingHeader", "read_recording", "encode_frame", "decode_frame",
           "RECORDING_SUFFIX"]
