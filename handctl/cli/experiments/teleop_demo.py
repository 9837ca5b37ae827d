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

import dataclasses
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
from .teleop_closed_loop import BallWorld, ClosedLoopSubject, FeedbackParams
from .teleop_eval import prepare
from .teleop_subject import (
    ELECTRODES,
    EMG_RATE_HZ,
    HOME_HUMAN_M,
    OBJECTS_HUMAN_M,
    Session,
    pick_and_place_script,
    record_session,
)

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
             scale: float = 1.0, close_above_n: float = 5.0, open_below_n: float = 3.0, closed_loop: bool = True,
             feedback: FeedbackParams | None = None, max_task_s: float = 60.0) -> dict[str, Any]:
    """Train, teleoperate, and return the JSON-ready report (sim time only).

    ``closed_loop`` (default): the subject watches the arm and corrects
    (:class:`~.teleop_closed_loop.ClosedLoopSubject`), for at most ``max_task_s`` s;
    otherwise it replays the fixed pick-and-place script without looking.
    """
    training = record_session(seed, subject, 0, "TA")
    _, x, y = prepare(training)
    idx = sequential_subsample(len(x), n_train)
    model = TeleopModel(grid=GRIDS[grid]).fit(x[idx], y[idx], features=ELECTRODES)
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
    ball_m = mapping.position(OBJECTS_HUMAN_M["ball"])
    place_m = mapping.position(OBJECTS_HUMAN_M["place"])
    world = BallWorld(ball_m.copy(), place_m.copy(), capture_m=SUCCESS_RADIUS_M)
    measured_l: list[np.ndarray] = []
    speed_l: list[float] = []
    rate_l: list[float] = []
    subject_ = None
    if closed_loop:
        fb = feedback or FeedbackParams()
        subject_ = ClosedLoopSubject(seed, subject, 0, world, lambda r: (r - ROBOT_HOME_M) / scale + HOME_HUMAN_M, fb)
        n_ticks = int(round(max_task_s * 1000.0))
        emg_t: list[float] = []
        emg_rows: list[np.ndarray] = []
    else:
        script = pick_and_place_script(seed, subject, 0)
        n_ticks = int(round(script.t_s[-1] * 1000.0))
    k_emg = 0
    n_events = 0
    ball_at_event: list[np.ndarray] = []
    placed_t: float | None = None
    arm_now = np.asarray(arm.truth()[0])
    stop_at = n_ticks
    for tick in range(n_ticks):
        clock.advance(0.001)
        now = clock.now()
        if subject_ is not None:
            if tick % 10 == 9:  # the electrodes' DAQ: one 100 Hz sample every 10 ms, seen the arm as it is now
                row = subject_.step(arm_now, grasp.holding)
                t_k = round(now, 6)
                emg_t.append(t_k)
                emg_rows.append(row)
                ctl.push_emg(EMGChunk(t_k, row[None, :], EMG_RATE_HZ))
                if subject_.done_t is not None and stop_at == n_ticks:
                    stop_at = tick + 2000  # two more seconds after the subject is done
        else:
            k_end = int(np.searchsorted(script.t_s, now + 1e-9, side="right"))
            if k_end > k_emg:
                ctl.push_emg(EMGChunk(float(script.t_s[k_emg]), script.emg_v[k_emg:k_end], EMG_RATE_HZ))
                k_emg = k_end
        ctl.tick()
        arm_now, speed, rate_ = arm.truth()
        for ev in grasp.events[n_events:]:
            ball_at_event.append(world.position_m.copy())
            (world.on_grasp if ev.kind == "grasp" else world.on_release)(arm_now)
            if world.placed and placed_t is None:
                placed_t = ev.timestamp
        n_events = len(grasp.events)
        world.follow(arm_now)
        measured_l.append(arm_now)
        speed_l.append(float(speed[0]))
        rate_l.append(float(rate_[0]))
        if tick + 1 >= stop_at:
            break
    n_ticks = len(measured_l)
    measured = np.array(measured_l)
    measured_v, measured_w = np.array(speed_l), np.array(rate_l)
    if subject_ is not None:
        t_arr = np.array(emg_t)
        pose = np.array(subject_.log_pose)
        force = np.array(subject_.log_force)
        task = Session(t_arr, np.array(emg_rows), pose, force, force, "closed-loop")
    else:
        task = script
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
    for ev, ball_then in zip(grasp.events, ball_at_event):
        i = min(int(round(ev.timestamp * 1000.0)) - 1, n_ticks - 1)
        spot = ball_then if ev.kind == "grasp" else place
        events.append({"event": ev.kind, "t_s": round(ev.timestamp, 3), "decoded_force_n": ev.force_n,
                       "arm_position_m": measured[i], "distance_to_" + ("ball" if ev.kind == "grasp" else "place") + "_m":
                       float(np.linalg.norm(measured[i] - spot))})
    true_force = np.interp(a["decode_t"], task.t_s, task.true_force_n)
    true_pos = np.array([mapping.position(p) for p in np.column_stack([np.interp(a["decode_t"], task.t_s, task.pose[:, j])
                                                                      for j in range(3)])])
    decoded_pos = np.array([mapping.position(p) for p in a["decoded"][:, :3]])
    grasps = [e for e in events if e["event"] == "grasp"]
    releases = [e for e in events if e["event"] == "release"]
    placed = bool(world.placed)
    placement_error = float(np.linalg.norm(world.drops[-1][:2] - place[:2])) if world.drops else None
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
        "subject_mode": "closed_loop" if subject_ is not None else "script",
        "placement_error_m": placement_error, "time_to_place_s": placed_t,
        "subject_done_s": None if subject_ is None else subject_.done_t,
        "grasp_attempts": None if subject_ is None else subject_.attempts,
        "ball_drops_m": [d for d in world.drops],
        "feedback": None if subject_ is None else dataclasses.asdict(subject_.fb),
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
