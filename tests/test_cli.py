"""The command-line contract: --json prints one object, the same seed the same bytes."""

import json
import subprocess
import sys

import pytest

from handctl.cli import main


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "handctl", *args], capture_output=True, text=True, timeout=120)


def test_devices_json_lists_a_fake_for_every_interface() -> None:
    out = run("devices", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    fakes = {b["interface"] for b in data["backends"] if b["url"].startswith("sim://") and b["available"]}
    assert fakes >= {"Hand", "ProximityArray", "PoseTracker", "EMGChannel", "FSRBand", "Camera"}
    assert all({"url", "interface", "available"} <= set(b) for b in data["backends"])


def test_demo_controller_is_byte_identical_for_a_seed_and_differs_across_seeds() -> None:
    a, b, c = run("demo", "controller", "--seed", "1", "--json"), run("demo", "controller", "--seed", "1", "--json"), \
        run("demo", "controller", "--seed", "2", "--json")
    assert a.returncode == b.returncode == c.returncode == 0, a.stderr + c.stderr
    assert a.stdout == b.stdout
    assert a.stdout.count("\n") == 1  # exactly one JSON object
    first, other = json.loads(a.stdout), json.loads(c.stdout)
    assert first["events"] != other["events"]
    # the controller found every contraction of the fake subject and released each
    assert first["detected"] == first["contractions"] > 0
    assert first["released"] >= first["releases_due"]
    assert first["false_events"] == 0
    assert 0 < first["close_latency_ms_p50"] < 200


def test_info_prints_capabilities(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", "sim://hand", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)["info"]
    assert info["interface"] == "Hand" and "digit_velocity" in info["command_modes"]
    assert info["limits"]["velocity"] == [10.0, 297.0]


def test_bad_url_exits_2_with_the_reason(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", "sim://emg?chanels=1"]) == 2
    err = capsys.readouterr().err
    assert "chanels" in err and "expected sim://emg?channels=" in err


def test_devices_text_mentions_the_extra_for_missing_backends(monkeypatch: pytest.MonkeyPatch,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "smbus2" else real(name, *a))
    assert main(["devices"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any("sim://hand" in line and " yes " in line for line in lines)
    vl = next(line for line in lines if "vl6180x+i2c://" in line)
    assert "no: pip install 'handctl[i2c]'" in vl


@pytest.mark.parametrize("argv", [
    ["demo", "controller", "--duration", "3"],
    ["robolimb", "evaluate-listener", "--trials", "3"],
    ["preshape", "evaluate-transitions", "--transitions", "3"],
    ["demo", "fmg", "--duration", "3"],
])
def test_json_is_one_object_and_the_same_bytes_for_a_seed(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    outputs = []
    for _ in range(2):
        assert main([*argv, "--seed", "3", "--json"]) == 0
        outputs.append(capsys.readouterr().out)
    assert outputs[0] == outputs[1]
    assert outputs[0].count("\n") == 1 and isinstance(json.loads(outputs[0]), dict)


def test_vision_without_segno_exits_2_naming_the_extra(monkeypatch: pytest.MonkeyPatch,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    from handctl.sim import qr_scene

    monkeypatch.setitem(sys.modules, "segno", None)  # import segno now raises ImportError
    qr_scene.qr_modules.cache_clear()
    try:
        assert main(["vision", "evaluate", "--frames", "1", "--json"]) == 2
    finally:
        qr_scene.qr_modules.cache_clear()
    out = capsys.readouterr()
    assert out.out == ""
    assert "handctl[vision]" in out.err and len(out.err.strip().splitlines()) == 1


@pytest.mark.parametrize("argv", [
    ["demo", "controller", "--duration", "-5"],
    ["demo", "controller", "--duration", "nan"],
    ["bench", "core", "--frames", "0"],
    ["fmg", "evaluate", "--subjects", "0"],
    ["vision", "evaluate", "--frames", "0"],
    ["record", "sim://emg", "--out", "x.hrec", "--seconds", "-1"],
    ["preshape", "evaluate-transitions", "--transitions", "0"],
    ["demo", "preshape", "--camera", "10"],
    ["record", "sim://emg", "--out", "/nonexistent-dir/x.hrec", "--seconds", "0.1"],
    ["plot", "scene", "--out", "scene.unknown"],
])
def test_bad_arguments_exit_2_with_one_error_line(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse refuses the value itself
        code = exc.code
    out = capsys.readouterr()
    assert code == 2 and out.out == ""
    errors = [line for line in out.err.splitlines() if "error" in line]
    assert len(errors) == 1 and "Traceback" not in out.err, out.err


def test_an_error_is_one_line_without_third_party_chatter() -> None:
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "handctl", "info", "sim://robolimb?calibration=/nonexistent.json"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("handctl: error:"), out.stderr


def test_quieting_is_undone_when_the_command_returns() -> None:
    import logging
    import warnings

    from handctl.cli import main

    can_logger = logging.getLogger("can")
    before_level, before_filters = can_logger.level, list(warnings.filters)
    assert main(["devices", "--json"]) == 0
    assert can_logger.level == before_level
    assert warnings.filters == before_filters


def _stderr_on_a_terminal(argv: list[str]) -> bytes:
    """Run ``handctl argv`` with stderr on a pseudo-terminal (100 columns); what it drew there."""
    import fcntl
    import os
    import pty
    import struct
    import subprocess
    import sys
    import termios

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 100, 0, 0))
    proc = subprocess.Popen([sys.executable, "-m", "handctl", *argv], stderr=slave, stdout=subprocess.DEVNULL)
    os.close(slave)
    drawn = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:  # the child closed its end
            break
        if not chunk:
            break
        drawn += chunk
    os.close(master)
    assert proc.wait(timeout=120) == 0
    return drawn


@pytest.mark.skipif(not hasattr(__import__("os"), "openpty"), reason="needs a POSIX pseudo-terminal")
def test_long_commands_draw_a_progress_bar_with_an_eta_on_a_terminal_only() -> None:
    argv = ["preshape", "evaluate-transitions", "--transitions", "40", "--strategy", "closed_loop"]
    drawn = _stderr_on_a_terminal(argv)
    assert b"transitions: closed_loop" in drawn and b"/40 [" in drawn  # tqdm's count and its [elapsed<eta] field
    assert b"transitions: closed_loop" not in _stderr_on_a_terminal([*argv, "--json"])


def test_text_output_rounds_floats_and_json_keeps_every_digit(capsys: pytest.CaptureFixture[str]) -> None:
    import argparse
    import json

    from handctl.cli.common import emit

    emit(argparse.Namespace(json=False), {"travel_s": 1.0150000000002066, "nested": [{"x": 0.1 + 0.2}]})
    text = capsys.readouterr().out
    assert "1.015" in text and "1.0150000000002066" not in text and "0.3" in text and "0.30000000000000004" not in text
    emit(argparse.Namespace(json=True), {"travel_s": 1.0150000000002066})
    assert json.loads(capsys.readouterr().out)["travel_s"] == 1.0150000000002066
