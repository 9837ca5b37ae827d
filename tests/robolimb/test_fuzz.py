"""100,000 seeded random frames through the driver's receive path."""

from __future__ import annotations

import can
import numpy as np

from handctl.types import DigitMotion, FaultKind, HandFault

from .conftest import Rig

DIGITS = ("thumb", "index", "middle", "ring", "little", "rotator")


def snapshot(rig: Rig) -> list[tuple[object, ...]]:
    out = []
    for d in DIGITS:
        st = rig.hand._digits[d]
        out.append((id(st.feedback), st.feedback_t, st.lost, st.commanded, rig.hand.stalled().get(d), rig.hand.listener.closure(d)))
    return out


def test_random_frames_never_escape_and_touch_only_their_digit(rig: Rig) -> None:
    for d in DIGITS:
        rig.hand.move_digit(d, DigitMotion.CLOSE)  # so stall frames have something to act on
    rng = np.random.default_rng(20261213)
    n = 100_000
    # half aimed at the feedback ids (and their neighbours), half anywhere in the id space
    near = rng.integers(0x1FE, 0x20A, n)
    anywhere = rng.integers(0, 0x20000000, n)
    ids = np.where(rng.random(n) < 0.5, near, anywhere)
    extended = (ids > 0x7FF) | (rng.random(n) < 0.05)
    lengths = rng.integers(0, 9, n)
    lengths[rng.random(n) < 0.5] = 4  # plenty of right-length frames, so decoding gets exercised
    payloads = rng.integers(0, 256, (n, 8), dtype=np.uint8)
    payloads[:, 0] = np.where(rng.random(n) < 0.7, payloads[:, 0] % 2, payloads[:, 0])
    payloads[:, 1] = np.where(rng.random(n) < 0.7, payloads[:, 1] % 5, payloads[:, 1])
    payloads[:, 2] = np.where(rng.random(n) < 0.7, payloads[:, 2] % 16, payloads[:, 2])
    accepted = 0
    # HandState.faults keeps only the last 256 events: collect them as we go (each frame
    # adds at most one), or an early escaped exception would be pushed out unseen
    faults: list[HandFault] = []
    for i in range(n):
        if i % 200 == 0:
            faults += rig.hand.read().faults
        frame_id = int(ids[i]) if extended[i] else int(ids[i]) & 0x7FF
        msg = can.Message(arbitration_id=frame_id, is_extended_id=bool(extended[i]),
                          data=payloads[i, : lengths[i]].tobytes(), check=False)
        before = snapshot(rig)
        rig.hand.on_message(msg)
        after = snapshot(rig)
        own = frame_id - 0x201 if (not extended[i] and 0x201 <= frame_id <= 0x206) else None
        for k in range(6):
            if k != own:
                assert after[k] == before[k], f"frame {i} (0x{frame_id:X}) changed digit {DIGITS[k]}"
        if own is not None and after[own][0] != before[own][0]:
            accepted += 1
    faults += rig.hand.read().faults
    assert not [f for f in faults if "handling failed" in f.detail]  # type: ignore[attr-defined], "an exception escaped the decoder"
    assert accepted > 2_000  # a good share really went through the decoder and was applied
    assert any(f.kind == FaultKind.CORRUPT_FRAME for f in faults)
