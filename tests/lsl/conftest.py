"""LSL tests: the fake pylsl (``net``) for simulated-time tests, the real liblsl for the rest.

Real liblsl is confined to this machine by ``tests/lsl/lsl_api.cfg`` (machine resolve scope,
loopback addresses only, no known peers). liblsl reads its configuration once, when it is
first used, from the file ``LSLAPICFG`` names, so the variable is set here, at import,
before any test can touch pylsl; child processes started by tests inherit it. Each run
gets its own ``SessionID``, so streams of a parallel test run on the same machine are
invisible to this one.
"""

from __future__ import annotations

import os
import sys
import tempfile
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from handctl.clock import SimClock

from .fake_pylsl import FakeNetwork, install

TEMPLATE = Path(__file__).with_name("lsl_api.cfg")
SESSION_ID = f"handctl-tests-{uuid.uuid4().hex[:12]}"


def _write_config() -> str:
    text = TEMPLATE.read_text().replace("SessionID = handctl-tests", f"SessionID = {SESSION_ID}")
    fd, path = tempfile.mkstemp(prefix="handctl-lsl-", suffix=".cfg")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    return path


#: pylsl already loaded by something else: liblsl may have read another configuration
CONFIGURED_TOO_LATE = "pylsl" in sys.modules
LSLAPICFG = _write_config()
os.environ["LSLAPICFG"] = LSLAPICFG


@pytest.fixture
def net(monkeypatch: pytest.MonkeyPatch) -> FakeNetwork:
    return install(monkeypatch, FakeNetwork(SimClock(start=100.0)))


@pytest.fixture
def pylsl() -> Any:
    """The real pylsl/liblsl, on this machine only."""
    if CONFIGURED_TOO_LATE:
        pytest.skip("pylsl was imported before tests/lsl/conftest.py set LSLAPICFG; not risking LAN traffic")
    return pytest.importorskip("pylsl", reason="pylsl is not installed (pip install 'handctl[lsl]')")


@pytest.fixture
def stream_name() -> Iterator[str]:
    """A stream name no other test uses."""
    yield f"handctl-test-{uuid.uuid4().hex[:8]}"
