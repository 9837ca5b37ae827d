"""On a real Robo-Limb: set HANDCTL_HARDWARE=1 (and HANDCTL_ROBOLIMB_URL if the adapter is
not PCAN_USBBUS1). The hand must be free to move; the thumb flexes for 0.1 s."""

from __future__ import annotations

import os
import time

import pytest

import handctl
from handctl.testing import check_backend
from handctl.types import DigitStatus

URL = os.environ.get("HANDCTL_ROBOLIMB_URL", "robolimb+can://pcan/PCAN_USBBUS1")
pytestmark = [pytest.mark.hardware,
              pytest.mark.skipif(not os.environ.get("HANDCTL_HARDWARE"), reason="needs a Robo-Limb (HANDCTL_HARDWARE=1)")]


def test_every_digit_reports_feedback() -> None:
    with handctl.open_hand(URL) as hand:
        deadline = time.monotonic() + 1.0
        state = hand.read(timeout=1.0)
        while time.monotonic() < deadline and DigitStatus.UNKNOWN in state.status:
            time.sleep(0.02)
            state = hand.read()
        assert DigitStatus.UNKNOWN not in state.status, f"no feedback from some digits: {state.status}"


def test_conformance_on_hardware() -> None:
    check_backend(lambda seed: handctl.open_hand(URL, do_not_open=True), deterministic=False)
