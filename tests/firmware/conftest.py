"""Build the reference firmware (firmware/) and run it for the drivers' end-to-end tests.

Each test that needs a build asks for it through a fixture, which runs ``make`` once per
session and skips with the reason when the toolchain (gcc/make; gcc-avr, avr-libc,
libsimavr-dev for the simavr run) is missing, so plain ``pytest`` works everywhere and CI
(.ci/firmware.sh installs the packages) runs them all.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"


def _make(*targets: str) -> None:
    missing = [tool for tool in ("make", "cc") if shutil.which(tool) is None]
    if missing:
        pytest.skip(f"the firmware build needs {', '.join(missing)} (apt-get install gcc make)")
    done = subprocess.run(["make", "-s", "-C", str(FIRMWARE), *targets], capture_output=True, text=True, timeout=300)
    if done.returncode != 0:
        pytest.fail(f"make {' '.join(targets)} failed:\n{done.stdout}\n{done.stderr}")


@pytest.fixture(scope="session")
def host_build() -> Path:
    _make("host")
    return FIRMWARE / "build" / "handctl-bridge"


@pytest.fixture(scope="session")
def c_decoder() -> Path:
    _make("host")
    return FIRMWARE / "build" / "decode_stdin"


@pytest.fixture(scope="session")
def avr_build() -> tuple[Path, Path]:
    need = {"avr-gcc": "gcc-avr avr-libc", "avr-objcopy": "binutils-avr"}
    missing = [pkg for tool, pkg in need.items() if shutil.which(tool) is None]
    if not Path("/usr/include/simavr/sim_avr.h").exists():
        missing.append("libsimavr-dev libelf-dev")
    if missing:
        pytest.skip(f"the simavr run needs {' '.join(missing)} (apt-get install; .ci/firmware.sh does)")
    _make("avr", "simavr")
    return FIRMWARE / "build" / "avr-harness", FIRMWARE / "build" / "avr"


class Bridge:
    """A running firmware process with its pty; ``reboot()`` as a brown-out would."""

    def __init__(self, argv: list[str]) -> None:
        self.argv = argv
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 10
        assert self.proc.stdout is not None
        while True:
            line = self.proc.stdout.readline()
            if line.startswith("PTY "):
                self.path = line.split()[1]
                return
            if not line or time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"{argv[0]} printed no PTY line: {line!r}")

    def signal(self, sig: int) -> None:
        self.proc.send_signal(sig)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


@pytest.fixture
def run_bridge() -> Iterator:
    started: list[Bridge] = []

    def start(*argv: str | os.PathLike[str]) -> Bridge:
        bridge = Bridge([str(a) for a in argv])
        started.append(bridge)
        return bridge

    yield start
    for bridge in started:
        bridge.stop()


def write_adc(path: Path, values: list[int]) -> None:
    """Replace the ADC file atomically (the firmware re-reads it when it changes)."""
    tmp = path.with_suffix(".tmp")
    tmp.write_text(" ".join(str(int(v)) for v in values) + "\n")
    os.replace(tmp, path)
