"""Opening a hand for an experiment, and the simulator's ground truth for judging it.

Experiments judge a hand by what really happened (the simulated closure), not by what the
hand reports; only simulated hands have such a truth. These helpers know the two simulated
velocity-mode hands by type (``sim://hand`` and the Robo-Limb emulator), so no harness has
to probe a backend for attributes.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from ...clock import Clock, WallClock
from ...interfaces import Hand

__all__ = ["open_hand_for_experiment", "ground_truth", "set_obstacles"]


def open_hand_for_experiment(url: str, seed: int) -> tuple[Hand, Clock, Any]:
    """Open ``url`` (not enabled) with a fresh seeded world for ``sim://`` URLs.

    :returns: ``(hand, clock, world)``; ``world`` is ``None`` for real hardware, whose clock
        is the wall clock.
    """
    import handctl

    if url.startswith("sim://"):
        from ...sim import SimWorld

        world = SimWorld(seed=seed)
        return handctl.open_hand(url, world=world), world.clock, world
    return handctl.open_hand(url), WallClock(), None


def ground_truth(hand: Hand) -> Callable[[], dict[str, float]] | None:
    """The true closure per digit of a simulated hand (a callable), or ``None`` for any other."""
    from ...sim.fakes.hand import SimHand
    from ...sim.robolimb.hand import SimRoboLimb

    if isinstance(hand, (SimHand, SimRoboLimb)):
        return hand.closure
    return None


def set_obstacles(hand: Hand, world: Any, contacts: Mapping[str, float] | None) -> None:
    """Put an object in the way of the closing digits (closure per digit), or remove it (``None``).

    ``sim://hand`` reads ``world.obstacles`` as it moves; the Robo-Limb emulator's firmware
    holds its own copy, so it is told too.
    """
    from ...sim.robolimb.hand import SimRoboLimb

    if isinstance(hand, SimRoboLimb):
        firmware = hand.emulator.firmware
        for digit in hand.info.digits:
            firmware.set_obstacle(digit, None if contacts is None else contacts.get(digit))
    if contacts is None:
        world.obstacles.clear()
    else:
        world.obstacles.update(contacts)
