"""Hand-built Robo-Limb feedback traces for the listener tests: one digit's motion as the
20 ms feedback samples a real hand sends (running current, then blocked current, then rest)."""

from __future__ import annotations

from handctl.listener import CurrentListener

P = 0.02  # the Robo-Limb's feedback period, s (thesis section 3.3)


def feed_motion(listener: CurrentListener, t: float, digit: str, moving: int, stall: int, status: int,
                stall_status: int) -> float:
    """Feed ``moving`` samples at running current (0.03 A) with ``status``, ``stall`` at blocked
    current (0.15 A) with ``stall_status``, then 5 at rest; returns the time after the last."""
    for k in range(moving):
        listener.update(digit, t + k * P, status, 0.03)
    t += moving * P
    for k in range(stall):
        listener.update(digit, t + k * P, stall_status, 0.15)
    t += stall * P
    for k in range(5):
        listener.update(digit, t + k * P, 0, 0.0)
    return t + 5 * P
