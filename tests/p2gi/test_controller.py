"""The controller in closed loop on both hand kinds, and determinism per seed."""

from __future__ import annotations

import numpy as np

import handctl
from handctl.cli.experiments.p2gi_sim import run_trial
from handctl.hands import GraspPosture
from handctl.p2gi import Decoders, EMGCloseOpen, P2GIController, load_baseline
from handctl.sim import SimWorld
from handctl.sim.scene import Scene, parse_object
from handctl.sim.world import Contraction, SimSubject


def test_joint_position_hand_grasps_a_cylinder_with_assigned_decisions() -> None:
    r = run_trial("MC", "power", Decoders(None, None), subject=1, trial=0, seed=0, assigned="power")
    assert r.success, r.success_detail
    moving = [rec for rec in r.records if rec.moving]
    assert moving and all(rec.posture is GraspPosture.POWER for rec in moving)
    assert r.records[-1].phase == 1.0
    # the phase rose only after the subject's contraction began (75 % of the reach)
    first = next(rec for rec in r.records if rec.moving)
    assert first.closing and first.t > 0.5


def test_trials_are_deterministic_per_seed() -> None:
    dec = load_baseline()
    a = run_trial("SS", "precision", dec, subject=2, trial=1, seed=5)
    b = run_trial("SS", "precision", dec, subject=2, trial=1, seed=5)
    assert len(a.records) == len(b.records)
    for ra, rb in zip(a.records, b.records, strict=True):
        np.testing.assert_array_equal(ra.shape_input, rb.shape_input)
        assert ra.posture == rb.posture and ra.phase == rb.phase
    c = run_trial("SS", "precision", dec, subject=2, trial=1, seed=6)
    assert any(not np.array_equal(x.shape_input, y.shape_input) for x, y in zip(a.records, c.records))


def test_digit_velocity_hand_follows_the_grip_preshape() -> None:
    world = SimWorld(seed=4)
    Scene([parse_object("MC")], table_z=0.0).attach(world)
    world.subject = SimSubject(world.rng("subject"), contractions=[Contraction(0.5, 9.0, 0.7)])
    with handctl.open_hand("sim://hand", world=world) as hand, \
            handctl.open_proximity("sim://proximity", world=world) as prox, \
            handctl.open_pose("sim://pose", world=world) as pose, \
            handctl.open_emg("sim://emg", world=world) as emg:
        hand.enable()
        ctl = P2GIController(hand, prox, pose, EMGCloseOpen(emg, on_v=3e-5, off_v=1.5e-5),
                             decoders=load_baseline(), clock=world.clock, assigned="lateral")
        for _ in range(160):  # 4 s at 40 Hz
            world.advance(ctl.period_s)
            ctl.step()
        state = hand.read()
    closure = dict(zip(state.digits, state.closure, strict=True))
    # lateral grip of the grips library: index pre-shaped at 0.55, middle..little closed, thumb closes
    assert closure["thumb"] > 0.9
    assert abs(closure["index"] - 0.55) < 0.08
    assert min(closure["middle"], closure["ring"], closure["little"]) > 0.9
    assert ctl.records[-1].phase == 1.0
