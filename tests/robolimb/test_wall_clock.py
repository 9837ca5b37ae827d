"""The hardware path: a WallClock driver with its Notifier and timer threads on a virtual bus.

A test bus end plays the hand by hand-written frames. Nothing here asserts how long
anything took; waits are bounded generously and only order and content are checked.
"""

from __future__ import annotations

import itertools
import time

import can

import handctl
from handctl.drivers.robolimb import codec
from handctl.types import DigitMotion, DigitStatus, FaultKind

_n = itertools.count()


def _wait(cond: object, limit_s: float = 5.0) -> bool:
    end = time.monotonic() + limit_s
    while time.monotonic() < end:
        if cond():  # type: ignore[operator]
            return True
        time.sleep(0.005)
    return False


def test_notifier_receives_and_watchdog_thread_stops() -> None:
    channel = f"wall-{next(_n)}"
    peer = can.Bus(interface="virtual", channel=channel)
    hand = handctl.open_hand(f"robolimb+can://virtual/{channel}?watchdog_s=0.1&feedback_timeout_s=5&serial_timeout_s=0&open_timeout_s=0")
    try:
        assert hand._notifier is not None  # real clock: one Notifier thread receives
        frame_id, data = codec.encode_feedback(2, DigitStatus.CLOSING, 0x12C)
        peer.send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))
        assert _wait(lambda: hand.read().status[1] == DigitStatus.CLOSING)
        assert abs(hand.read().current_a[1] - 0x12C / 21825) < 1e-9
        hand.enable()
        hand.move_digit("index", DigitMotion.CLOSE)  # and then the loop never refreshes it
        seen: list[tuple[int, bytes]] = []

        def got_stop() -> bool:
            msg = peer.recv(timeout=0.01)
            if msg is not None:
                seen.append((msg.arbitration_id, bytes(msg.data)))
            return (0x102, bytes((0, 0, 0x01, 0x29))) in seen

        assert _wait(got_stop)
        assert seen[0] == (0x102, bytes.fromhex("00 01 01 29")) and not msg_is_extended(seen)
        assert FaultKind.WATCHDOG in {f.kind for f in hand.read().faults}
    finally:
        hand.close()
        peer.shutdown()
    assert not hand.is_open


def msg_is_extended(frames: list[tuple[int, bytes]]) -> bool:
    return any(i > 0x7FF for i, _ in frames)


class _FlakyBus(can.BusABC):
    """A virtual bus end whose first receive fails, as an adapter does on a transient error."""

    def __init__(self, channel: str) -> None:
        self._inner = can.Bus(interface="virtual", channel=channel)
        self.failures = 1
        super().__init__(channel=channel)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._inner.send(msg, timeout)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if self.failures > 0:
            self.failures -= 1
            raise can.CanOperationError("receive failed (injected)")
        return self._inner.recv(timeout), False

    def shutdown(self) -> None:
        super().shutdown()
        self._inner.shutdown()


def test_a_receive_error_does_not_end_the_notifier_thread() -> None:
    from handctl.drivers.robolimb.driver import RoboLimbHand

    channel = f"wall-{next(_n)}"
    peer = can.Bus(interface="virtual", channel=channel)
    flaky = _FlakyBus(channel)
    hand = RoboLimbHand(interface="virtual", channel=channel, feedback_timeout_s=5, serial_timeout_s=0, open_timeout_s=0, bus=flaky)
    hand.open()
    try:
        assert _wait(lambda: flaky.failures == 0)
        frame_id, data = codec.encode_feedback(3, DigitStatus.OPENING, 0x100)
        faults: list[FaultKind] = []

        def fed() -> bool:
            peer.send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))
            state = hand.read()
            faults.extend(f.kind for f in state.faults)
            return bool(state.status[2] == DigitStatus.OPENING)

        assert _wait(fed)  # frames after the error still arrive
        assert FaultKind.BUS_ERROR in faults
    finally:
        hand.close()
        flaky.shutdown()
        peer.shutdown()


def test_close_with_a_timed_stop_pending_stops_the_digit_and_leaves_no_thread() -> None:
    import threading

    channel = f"wall-{next(_n)}"
    peer = can.Bus(interface="virtual", channel=channel)
    before = set(threading.enumerate())
    hand = handctl.open_hand(f"robolimb+can://virtual/{channel}?feedback_timeout_s=5&serial_timeout_s=0&open_timeout_s=0")
    hand.enable()
    hand.move_digit("ring", DigitMotion.CLOSE, duration_s=5.0)  # its stop is minutes away in test terms
    hand.close()
    frames = []
    while (msg := peer.recv(timeout=0.05)) is not None:
        frames.append((msg.arbitration_id, bytes(msg.data)))
    peer.shutdown()
    assert frames[0] == (0x104, bytes.fromhex("00 01 01 29"))
    assert (0x104, bytes((0, 0, 0x01, 0x29))) in frames[1:]  # close() stopped it before the timer could
    assert all(data[1] == 0 for _, data in frames[1:])  # and nothing moved after
    left = [t for t in set(threading.enumerate()) - before if t.is_alive()]
    assert not left, left
