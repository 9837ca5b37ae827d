"""A protocol change cannot land on one side only: every constant of the C firmware's
protocol header must equal the Python side's (issue 18)."""

from __future__ import annotations

import re
from pathlib import Path

from handctl.drivers.bridge import framing
from handctl.drivers.bridge.codec import AckStatus, BridgeProtocol
from handctl.drivers.fsrband.codec import FSRBandProtocol
from handctl.drivers.semglove import codec as glove_codec
from handctl.drivers.semglove.codec import SEMGloveProtocol

HEADER = Path(__file__).resolve().parents[2] / "firmware" / "core" / "protocol.h"


def _c_constants() -> dict[str, int]:
    """The ``#define HB_NAME value`` lines of protocol.h, expressions evaluated in order."""
    out: dict[str, int] = {}
    for name, expr in re.findall(r"^#define HB_(\w+)\s+(.+?)\s*(?:/\*.*)?$", HEADER.read_text(), re.M):
        if name.endswith("_H"):
            continue
        terms = expr.strip("()").split("+")  # a number, or a sum of numbers and earlier names
        assert all(re.fullmatch(r"\s*(HB_\w+|0x[0-9A-Fa-f]+|\d+)\s*", t) for t in terms), f"HB_{name}: {expr}"
        out[name] = sum(out[t.strip()[3:]] if t.strip().startswith("HB_") else int(t.strip(), 0) for t in terms)
    return out


def _python_constants() -> dict[str, int]:
    b, fsr, glove = BridgeProtocol(), FSRBandProtocol(), SEMGloveProtocol()
    expected = {
        "PROTOCOL_VERSION": framing.PROTOCOL_VERSION, "HEADER_SIZE": framing.HEADER_SIZE,
        "TRAILER_SIZE": framing.TRAILER_SIZE, "MAX_PAYLOAD": framing.MAX_PAYLOAD,
        "MAX_STUFFED_SIZE": framing.MAX_STUFFED_SIZE, "MAX_WIRE_SIZE": framing.MAX_WIRE_SIZE,
        "DUPLICATE_WINDOW": framing.DUPLICATE_WINDOW,
        "IDENTIFY": b.IDENTIFY, "HELLO": b.HELLO, "ACK": b.ACK, "START_STREAM": b.START_STREAM,
        "STOP_STREAM": b.STOP_STREAM, "HEARTBEAT": b.HEARTBEAT,
        "KIND_FSRBAND": fsr.DEVICE_KIND, "KIND_SEMGLOVE": glove.DEVICE_KIND,
        "FSR_SAMPLES": fsr.SAMPLES, "FSR_SET_EXCITATION": fsr.SET_EXCITATION,
        "GLOVE_STATE": glove.STATE, "GLOVE_ENABLE": glove.ENABLE, "GLOVE_DISABLE": glove.DISABLE,
        "GLOVE_SET_ASSIST": glove.SET_ASSIST, "GLOVE_FLAG_ENABLED": glove_codec.FLAG_ENABLED,
        "GLOVE_FLAG_WATCHDOG": glove_codec.FLAG_WATCHDOG, "GLOVE_FLAG_SENSOR_FAULT": glove_codec.FLAG_SENSOR_FAULT,
    }
    expected.update({f"ACK_{status.name}": int(status) for status in AckStatus})
    try:  # the serial EMG message set (the cursor work), once it is in the tree
        from handctl.drivers.emg import codec as emg
    except ImportError:
        return expected
    expected.update({
        "KIND_EMG": emg.EMGProtocol.DEVICE_KIND, "EMG_SAMPLES": emg.EMGProtocol.EMG_SAMPLES,
        "EMG_CONFIGURE": emg.EMGProtocol.CONFIGURE, "EMG_STATUS_CLIPPED": int(emg.EMGStatus.CLIPPED),
        "EMG_STATUS_LEAD_OFF": int(emg.EMGStatus.LEAD_OFF), "EMG_MESSAGE_SET_VERSION": emg.MESSAGE_SET_VERSION,
        "EMG_MIN_SAMPLE_PERIOD_US": emg.SAMPLE_PERIOD_US_RANGE[0], "EMG_MAX_SAMPLE_PERIOD_US": emg.SAMPLE_PERIOD_US_RANGE[1],
        "EMG_MAX_SAMPLE_VALUES": emg.MAX_SAMPLE_VALUES,
    })
    return expected


def test_every_protocol_constant_of_the_c_firmware_matches_python() -> None:
    c = _c_constants()
    py = _python_constants()
    firmware_only = {"FIRMWARE_MAJOR", "FIRMWARE_MINOR"}
    if "KIND_EMG" not in py:  # the EMG codec is not in this tree yet: compare the rest
        firmware_only |= {name for name in c if name == "KIND_EMG" or name.startswith("EMG_")}
    assert set(c) - firmware_only == set(py), "a constant exists on one side only"
    mismatched = {name: (c[name], py[name]) for name in py if c[name] != py[name]}
    assert not mismatched, f"C vs Python: {mismatched}"


def test_the_c_firmware_reports_a_major_version_that_speaks_this_protocol() -> None:
    assert _c_constants()["FIRMWARE_MAJOR"] == framing.PROTOCOL_VERSION
