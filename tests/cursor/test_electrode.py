"""Electrode-off and saturation never become cursor motion (fake and wire-level backends)."""

from __future__ import annotations

import numpy as np
import pytest

import handctl
from handctl.cursor.calibration import calibrate_gains
from handctl.cursor.controller import CursorController
from handctl.cursor.electrode import ElectrodeGuard, ElectrodeState
from handctl.cursor.selectors import FourTargetSelector, Target, TargetLayout
from handctl.sim import SimWorld
from handctl.types import FaultKind


def test_guard_classifies_flat_saturated_and_real_emg() -> None:
    g = ElectrodeGuard(rail_v=8e-3)
    rng = np.random.default_rng(0)
    assert g.check(rng.normal(0, 20e-6, 64), 2000.0) is ElectrodeState.OK
    assert g.check(np.full(64, 0.4e-3), 2000.0) is ElectrodeState.FLAT
    g.reset()
    clipped = np.clip(rng.normal(7e-3, 2e-3, 64), -8e-3, 8e-3)
    assert g.check(clipped, 2000.0) is ElectrodeState.SATURATED
    # it stays faulted until the signal has looked fine for recover_s
    assert g.check(rng.normal(0, 20e-6, 64), 2000.0) is ElectrodeState.SATURATED
    for _ in range(20):
        state = g.check(rng.normal(0, 20e-6, 64), 2000.0)
    assert state is ElectrodeState.OK


def test_guard_without_a_known_rail_sees_clipping_as_a_pile_on_one_value() -> None:
    g = ElectrodeGuard()
    x = np.random.default_rng(1).normal(0, 20e-6, 64)
    x[::3] = x.max()
    assert g.check(x, 2000.0) is ElectrodeState.SATURATED


def _hold_continuous_then_fault(url: str, fault: str) -> None:
    world = SimWorld(seed=3)
    with handctl.open_emg(url, world=world) as emg:
        subject = getattr(emg, "subject", None) or world.extensions["emg_band_subject"]
        def hold(p1: float, p2: float) -> np.ndarray:
            subject.set_powers(0.0, p1, p2)
            chunks, end = [], world.clock.now() + 4.0
            while world.clock.now() < end:
                chunks.append(emg.read(timeout=1.0).samples_v[:, 0])
            return np.concatenate(chunks)

        gains = calibrate_gains(hold(1.0, 0.05), hold(0.05, 1.0))
        subject.set_powers(0.0, 0.05, 0.05)
        # one wide target for input 3 (both bands up), the others out of the way: the test
        # is about the fault, not about aiming
        lay = TargetLayout(rest_radius=0.35, targets=(Target(3, 1.0, 1.0, 0.8), Target(1, 9.0, 0.0, 0.1),
                                                       Target(2, 0.0, 9.0, 0.1), Target(4, 9.0, 9.0, 0.1)))
        sel = FourTargetSelector(lay)
        ctl = CursorController(emg, gains, world.clock, selector=sel)
        acts = []

        def run(seconds: float) -> list:
            out, end = [], world.clock.now() + seconds
            while world.clock.now() < end:
                out += ctl.poll()
            return out

        run(4.0)  # rest
        subject.set_powers(0.0, 1.0, 1.0)  # reach input 3's target
        end = world.clock.now() + 6.0
        while sel.selected != 3 and world.clock.now() < end:
            run(0.1)
        subject.set_powers(0.0, 0.05, 0.05)  # back to rest: input 3 starts acting continuously
        acts = run(4.0)
        assert any(a.input == 3 for a in acts), "the subject never activated input 3"
        assert sel.state == "continuous"
        before = ctl.position
        subject.set_fault(0.0, fault)
        during = run(3.0)
        faulted = [f for f in ctl.frames if f.electrode is not ElectrodeState.OK]
        assert faulted, "the guard never saw the fault"
        t_fault = faulted[0].t_s
        # nothing acts from the fault on, and the cursor does not move
        assert not [a for a in during if a.t_s > t_fault + 0.1]
        assert sel.state == "wait_rest"
        assert all(abs(f.x - faulted[0].x) < 1e-12 and abs(f.y - faulted[0].y) < 1e-12 for f in faulted)
        assert np.hypot(ctl.position[0] - before[0], ctl.position[1] - before[1]) < 0.2
        assert any(f.kind is FaultKind.SENSOR for f in ctl.faults)
        subject.set_fault(0.0, None)
        run(4.0)
        assert ctl.electrode is ElectrodeState.OK  # back to normal once the signal is


@pytest.mark.parametrize("fault", ["electrode_off", "saturation"])
def test_fault_on_the_fake_stops_a_continuous_input(fault: str) -> None:
    _hold_continuous_then_fault("sim://emg?mode=bandpower&sample_rate_hz=2000&block_samples=64", fault)


@pytest.mark.parametrize("fault", ["electrode_off", "saturation"])
def test_fault_through_the_serial_driver_stops_a_continuous_input(fault: str) -> None:
    _hold_continuous_then_fault("sim://emgbridge?samples_per_packet=32", fault)
