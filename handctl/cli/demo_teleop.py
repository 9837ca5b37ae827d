"""``handctl demo teleop``: train on a simulated subject, then pick and place a ball by EMG.

``sim://arm`` at 1 kHz and a simulated hand on one SimClock; the decoder at 20 Hz, the
interpolator at 0.25 m/s and 0.3 rad/s, the table and the pedestal as virtual walls.
By default the simulated subject watches the arm (0.2 s late) and corrects, retrying a
missed grasp (``--open-loop``: it replays a fixed script instead). Reports wall
violations (must be 0), peak speeds (within the limits), the grasp and release events
with the arm's distance to the ball and to the place spot, whether the ball was placed,
the placement error and the time. Training needs
``handctl[learn]``. All figures are simulated time, so ``--json`` is the same per seed.
"""

from __future__ import annotations

import argparse
from typing import Any

from .common import add_common, emit, positive_float

__all__ = ["register"]


def register(demos: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = demos.add_parser("teleop", help="EMG teleoperation of sim://arm and a hand: pick and place a ball")
    add_common(p)
    p.add_argument("--subject", type=int, default=0, help="simulated subject (default 0)")
    p.add_argument("--hand", choices=("glove", "allegro"), default="glove",
                   help="sim://hand/glove (assist force, default) or sim://hand/allegro (joint positions)")
    p.add_argument("--grid", choices=("full", "small", "quick"), default="quick", help="training grid (default quick)")
    p.add_argument("--n-train", type=int, choices=(750, 1000), default=750)
    p.add_argument("--scale", type=positive_float, default=1.0, help="human-to-arm motion scale (paper: 1)")
    p.add_argument("--open-loop", action="store_true",
                   help="the subject replays the fixed script without watching the arm (last session's demo)")
    p.add_argument("--max-task-s", type=positive_float, default=60.0,
                   help="closed loop: time the subject gets for the task, s (default 60)")
    p.set_defaults(func=_main)


def _text(r: dict[str, Any]) -> str:
    lines = [f"teleoperation demo, seed {r['seed']}, subject {r['subject']}, {r['arm']} + {r['hand']}, "
             f"{r['duration_s']:.1f} s simulated",
             f"wall violations: {r['wall_violations']} (set-points {r['wall_violations_setpoints']}, arm "
             f"{r['wall_violations_arm']}); {r['decodes_moved_by_walls']} of {r['decodes']} decoded targets pushed off a wall",
             f"peak set-point speed {r['peak_speed_m_s']:.4f} m/s (limit {r['limits']['speed_m_s']}), rate "
             f"{r['peak_rate_rad_s']:.4f} rad/s (limit {r['limits']['rate_rad_s']}); arm {r['arm_peak_speed_m_s']:.4f} m/s, "
             f"{r['arm_peak_rate_rad_s']:.4f} rad/s",
             f"decoded position RMSE {100 * r['position_rmse_m']:.1f} cm over the task"]
    for e in r["events"]:
        where = "ball" if e["event"] == "grasp" else "place"
        lines.append(f"  {e['t_s']:6.2f} s {e['event']:<8} decoded force {e['decoded_force_n']:5.1f} N, "
                     f"{100 * e[f'distance_to_{where}_m']:.1f} cm from the {where}")
    lines.append(f"subject ({r['subject_mode']}) grasps by its own force: {r['true_grasp_s']}")
    err, at = r["placement_error_m"], r["time_to_place_s"]
    err_s = "-" if err is None else f"{100 * err:.1f} cm"
    at_s = "-" if at is None else f"{at:.1f} s"
    lines.append(f"ball placed (within 6 cm of the spot): {r['ball_placed']}; placement error {err_s}; "
                 f"placed at {at_s}; grasp attempts {r['grasp_attempts']}")
    return "\n".join(lines)


def _main(args: argparse.Namespace) -> int:
    from .experiments.teleop_demo import run_demo

    result = run_demo(args.seed, args.subject, args.hand, args.grid, args.n_train, args.scale,
                      closed_loop=not args.open_loop, max_task_s=args.max_task_s)
    result.pop("trajectory")
    emit(args, result, _text)
    return 0
