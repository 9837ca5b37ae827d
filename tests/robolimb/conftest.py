"""A real RoboLimbHand on the firmware emulator over a python-can virtual bus."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import pytest

from handctl.clock import SimClock
from handctl.drivers.robolimb.driver import RoboLimbConfig, RoboLimbHand
from handctl.sim.robolimb.bus import FaultInjectingBus, RoboLimbEmulator
from handctl.sim.robolimb.firmware import RoboLimbFirmware


@dataclass
class Rig:
    clock: SimClock
    emulator: RoboLimbEmulator
    bus: FaultInjectingBus
    hand: RoboLimbHand

    @property
    def firmware(self) -> RoboLimbFirmware:
        return self.emulator.firmware

    def stop(self) -> None:
        """Close the hand and release both bus ends."""
        self.hand.close()
        self.bus.shutdown()
        self.emulator.stop()

    def run(self, seconds: float, *, heartbeat: bool = True, step: float = 0.02) -> None:
        """Let simulated time pass like a control loop at 50 Hz (optionally refreshing the watchdog)."""
        end = self.clock.now() + seconds
        while self.clock.now() < end - 1e-12:
            self.clock.advance(min(step, end - self.clock.now()))
            if heartbeat:
                self.hand.heartbeat()


def make_rig(seed: int = 0, **options: object) -> Rig:
    clock = SimClock()
    emulator = RoboLimbEmulator(clock, seed=seed).start()
    bus = emulator.host_bus()
    config = RoboLimbConfig(interface="virtual", channel=emulator.channel, **options)  # type: ignore[arg-type]
    hand = RoboLimbHand(config, bus=bus, clock=clock)
    return Rig(clock, emulator, bus, hand)


@pytest.fixture
def rig() -> Iterator[Rig]:
    r = make_rig()
    r.hand.open()
    r.hand.enable()
    yield r
    r.stop()
