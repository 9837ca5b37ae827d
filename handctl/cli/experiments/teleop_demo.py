"""``handctl demo teleop``: train on a TA session, then pick and place a ball by EMG alone.

The simulated subject trains the decoder (a task-oriented session, 750 samples), then, with
the same electrodes on, performs the task: from rest, reach the ball on its pedestal,
grasp, carry it to the place spot on the table, release, return. Only the EMG goes to the
:class:`~handctl.teleop.TeleopController`, which drives ``sim://arm`` at 1 kHz and a
simulated hand (``sim://hand/glove``, assist-force; or ``sim://hand/allegro``,
joint-position) on one SimClock. Human wrist positions map 1:1 onto the arm; the table
and the arm's pedestal are virtual walls, plus the arm's workspace box.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...clock import SimClock
from ...sim.fakes.arm import SimArm
from ...teleop import (
    GRIDS,
    TARGETS,
    GraspController,
    PlanarWall,
    TeleopController,
    TeleopMapping,
    TeleopModel,
    VirtualWalls,
    box_walls,
    sequential_subsample,
)
from ...types import EMGChunk
from .teleop_eval import prepare
from .teleop_subject import ELECTRODES, EMG_RATE_HZ, HOME_HUMAN_M, OBJECTS_HUMAN_M, pick_and_place_script, record_session

__all__ = ["run_demo", "ROBOT_HOME_M", "TABLE_Z_M", "PEDESTAL_X_M"]

ROBOT_HOME_M = np.array([0.55, 0.0, 0.40])  # sim://arm's home, where the relaxed wrist maps
TABLE_Z_M = 0.37  # table top in the arm frame (3 cm under the home pose)
PEDESTAL_X_M = 0.30  # the arm's own pedestal: nothing behind this plane
SUCCESS_RADIUS_M = 0.06


def _walls(arm: SimArm) -> VirtualWalls:
    return VirtualWalls([PlanarWall("table", (0.0, 0.0, 1.0), TABLE_Z_M, 0.04),
                         PlanarWall("pedestal", (1.0, 0.0, 0.0), PEDESTAL_X_M, 0.04), *box_walls(dict(arm.info.limits))])


def _hand(kind: str, clock: SimClock, seed: int) -> Any:
    import handctl
    from handctl.sim import SimWorld

    url = {"glove": "sim://hand/glove", "allegro": "sim://hand/allegro"}[kind]
    return handctl.open(url, world=SimWorld(seed=seed, clock=clock))


def run_demo(seed: int, subject: int = 0, hand_kind: str = "glove", grid: str = "quick", n_train: int = 750,
             scale: float = 1.0, close_above_n: float = 5.0, open_below_n: float = 3.0) -> dict[str, Any]:
    """Train, teleoperate, and return the JSON-ready report (sim time only)."""
    training = record_session(seed, subject, 0, "TA")
    _, x, y = prepare(training)
    idx = sequential_subsample(len(x), n_train)
    model = TeleopModel(grid=GRIDS[grid]).fit(x[idx], y[idx], features=ELECTRODES)
    task = pick_and_place_script(seed, subject, 0)

    clock = SimClock()
    arm = SimArm(clock=clock, seed=seed)
    arm.open()
    hand = _hand(hand_kind, clock, seed)
    hand.enable()
    mapping = TeleopMapping(tuple(HOME_HUMAN_M), tuple(ROBOT_HOME_M), scale)
    walls = _walls(arm)
    grasp = GraspController(hand, close_above_n=close_above_n, open_below_n=open_below_n)
    ctl = TeleopController(model, arm, mapping=mapping, walls=walls, grasp=grasp, clock=clock)
    ctl.start()
    n_ticks = int(round(task.t_s[-1] * 1000.0))
    measured = np.empty((n_ticks, 3))
    measured_v = np.empty(n_ticks)
    measured_w = np.empty(n_ticks)
    k_emg = 0
    for tick in range(n_ticks):
        clock.advance(0.001)
        now = clock.now()
        # the electrodes' DAQ: every sample taken up to now arrives (100 Hz)
        k_end = int(np.searchsorted(task.t_s, now + 1e-9, side="right"))
        if k_end > k_emg:
            ctl.push_emg(EMGChunk(float(task.t_s[k_emg]), task.emg_v[k_emg:k_end], EMG_RATE_HZ))
            k_emg = k_end
        ctl.tick()
        measured[tick], speed, rate = arm.truth()
        measured_v[tick], measured_w[tick] = speed[0], rate[0]
    hand_state = hand.read()
    hand.close()
    arm.close()

    log = ctl.log
    assert log is not None
    a = log.arrays()
    set_m, set_q = a["set_m"], a["set_q"]
    step = np.linalg.norm(np.diff(set_m, axis=0), axis=1) * 1000.0
    from ...teleop.rotation import quat_angle

    rate = np.array([quat_angle(q0, q1) for q0, q1 in zip(set_q[:-1], set_q[1:])]) * 1000.0
    ball = mapping.position(OBJECTS_HUMAN_M["ball"])
    place = mapping.position(OBJECTS_HUMAN_M["place"])
    events = []
    for ev in grasp.events:
        i = min(int(round(ev.timestamp * 1000.0)) - 1, n_ticks - 1)
        spot = ball if ev.kind == "grasp" else place
        events.append({"event": ev.kind, "t_s": round(ev.timestamp, 3), "decoded_force_n": ev.force_n,
                       "arm_position_m": measured[i], "distance_to_" + ("ball" if ev.kind == "grasp" else "place") + "_m":
                       float(np.linalg.norm(measured[i] - spot))})
    true_force = np.interp(a["decode_t"], task.t_s, task.true_force_n)
    true_pos = np.array([mapping.position(p) for p in np.column_stack([np.interp(a["decode_t"], task.t_s, task.pose[:, j])
                                                                      for j in range(3)])])
    decoded_pos = np.array([mapping.position(p) for p in a["decoded"][:, :3]])
    grasps = [e for e in events if e["event"] == "grasp"]
    releases = [e for e in events if e["event"] == "release"]
    placed = bool(grasps and releases and grasps[0]["distance_to_ball_m"] <= SUCCESS_RADIUS_M
                  and releases[0]["t_s"] > grasps[0]["t_s"] and releases[0]["distance_to_place_m"] <= SUCCESS_RADIUS_M)
    pulled = np.linalg.norm(a["target_m"] - decoded_pos, axis=1) > 1e-9
    task_nmse = {t: float(v) for t, v in zip(TARGETS, _task_nmse(task, a))}
    return {
        "seed": seed, "subject": subject, "hand": hand.info.backend, "arm": arm.info.backend, "grid": grid,
        "n_train": n_train, "scale": scale, "duration_s": float(task.t_s[-1]),
        "wall_violations": walls.violations(set_m) + walls.violations(measured),
        "wall_violations_setpoints": walls.violations(set_m), "wall_violations_arm": walls.violations(measured),
        "decodes_moved_by_walls": int(pulled.sum()), "decodes": int(len(a["decode_t"])),
        "decoded_behind_a_wall": walls.violations(decoded_pos),
        "peak_speed_m_s": float(step.max()), "peak_rate_rad_s": float(rate.max()),
        "limits": {"speed_m_s": ctl.interpolator.max_speed_m_s, "rate_rad_s": ctl.interpolator.max_rate_rad_s},
        "within_limits": bool(step.max() <= ctl.interpolator.max_speed_m_s + 1e-9
                              and rate.max() <= ctl.interpolator.max_rate_rad_s + 1e-9),
        "arm_peak_speed_m_s": float(measured_v.max()), "arm_peak_rate_rad_s": float(measured_w.max()),
        "arm_saturated_steps": arm.saturated_steps,
        "events": events, "grasps": len(grasps), "releases": len(releases), "ball_placed": placed,
        "true_grasp_s": _crossings(a["decode_t"], true_force, close_above_n, open_below_n),
        "position_rmse_m": float(np.sqrt(np.mean(np.sum((decoded_pos - true_pos) ** 2, axis=1)))),
        "task_nmse": task_nmse,
        "final_hand_enabled": bool(hand_state.enabled),
        "trajectory": {"t_s": a["decode_t"], "decoded_m": decoded_pos, "true_m": true_pos, "target_m": a["target_m"],
                       "decoded_force_n": a["decoded"][:, 6], "true_force_n": true_force,
                       "set_t_s": a["set_t"][::10], "set_m": set_m[::10], "arm_m": measured[::10],
                       "ball_m": ball, "place_m": place, "table_z_m": TABLE_Z_M},
    }


def _task_nmse(task: Any, a: dict[str, np.ndarray]) -> np.ndarray:
    from ...teleop.metrics import nmse

    truth = np.column_stack([np.interp(a["decode_t"], task.t_s, task.targets[:, j]) for j in range(7)])
    varies = truth.var(axis=0) > 0
    out = np.full(7, np.nan)  # a target the task holds constant has no NMSE
    out[varies] = nmse(truth[:, varies], a["decoded"][:, varies])
    return out


def _crossings(t: np.ndarray, force: np.ndarray, on: float, off: float) -> list[list[float]]:
    """[grasp_s, release_s] intervals of the subject's true force with the same hysteresis."""
    out: list[list[float]] = []
    holding = False
    for ti, f in zip(t, force):
        if not holding and f > on:
            out.append([round(float(ti), 3), float("nan")])
            holding = True
        elif holding and f < off:
            out[-1][1] = round(float(ti), 3)
            holding = False
    return out
