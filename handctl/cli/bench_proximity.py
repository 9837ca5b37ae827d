"""``handctl bench proximity``: speed of the simulated proximity scene.

``raycast_frames_per_s`` is the rate of complete 16-sensor frames (forward kinematics,
hand pose, every cone ray of every sensor cast against the table and the object, the
minimum per sensor) computed one frame per call along a reach, as the ``sim://proximity``
fake does; ``..._self_occlusion`` adds the hand's own 17 boxes and 4 fingertips. ``fk_frames_per_s`` is single-call forward kinematics of the 16 joints. The
``*_batched`` figures compute many frames per call, as offline data generation can.
The VL6180X wire figures are the driver's, measured on the simulated I2C bus by
:func:`handctl.cli.experiments.vl6180x_wire.wire_bench_figures` in the same run:
``wire_us_per_frame`` (polled, the default readout) and ``wire_us_per_frame_irq`` (GPIO1
interrupt readiness) next to their targets (5,400 / 3,700 us), the previous procedure
(``wire_us_per_frame_old``) and single shots one sensor after another through the
sensors' public calls (``wire_us_per_frame_single_shot``), with the ratios.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from .common import add_common, emit, positive_int

__all__ = ["register", "run_bench"]


def register(benches: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = benches.add_parser("proximity", help="ray-cast and forward-kinematics frames per second of the scene")
    add_common(p)
    p.add_argument("--frames", type=positive_int, default=3000, help="frames timed per figure (default 3000)")
    p.set_defaults(func=_main)


def _rate(fn: Any, n: int) -> float:
    fn(0)  # warm-up
    best = 0.0
    for _ in range(3):  # best of three: the machine is shared
        start = time.perf_counter()
        for i in range(n):
            fn(i)
        wall = time.perf_counter() - start
        best = max(best, n / wall if wall > 0 else float("inf"))
    return best


def run_bench(seed: int, frames: int) -> dict[str, Any]:
    from ..sim import SimWorld
    from ..sim.scene import GraspPosture, Scene, SubjectStyle, parse_object, plan_reach

    obj = parse_object("MC")
    scene = Scene([obj], table_z=0.0).attach(SimWorld(seed=seed))
    trial = plan_reach(obj, GraspPosture.POWER, style=SubjectStyle.draw(0, 0, seed=seed))
    trial.play(scene)
    times = np.linspace(trial.t0, trial.close_start_s + trial.close_s, frames)

    def one_frame(i: int) -> None:
        scene.true_distances(float(times[i % frames]))

    raycast = _rate(one_frame, frames)  # the default model: objects and table
    from .experiments.raycast_reference import ReferenceScene, reference_true_distances_by_sensor

    ref = ReferenceScene(scene)
    reference = _rate(lambda i: reference_true_distances_by_sensor(ref, float(times[i % frames])), max(frames // 4, 50))
    scene.self_occlusion = True
    with_hand = _rate(one_frame, frames)
    scene.self_occlusion = False
    kin = scene.kinematics
    qs = np.array([trial.joints(float(t)) for t in times])
    fk = _rate(lambda i: kin.forward(qs[i % frames]), frames)

    batch = 256
    poses = [scene.hand_pose(float(t)) for t in times[:batch]]
    rot = np.stack([p[0] for p in poses])
    pos = np.stack([p[1] for p in poses])

    def batched(_: int) -> None:
        scene.cast_sensors(scene.sensor_rays(rot, pos, qs[:batch]))

    n_batches = max(3, frames // batch)
    raycast_batched = _rate(batched, n_batches) * batch
    fk_batched = _rate(lambda _: kin.forward(qs[:batch]), n_batches) * batch
    result = {
        "bench": "proximity",
        "seed": seed,
        "frames": frames,
        "sensors": len(scene.mounts),
        "rays_per_sensor": 1 + scene.cone_rays,
        "cone_angle_deg": scene.cone_angle_deg,
        "raycast_frames_per_s": raycast,
        "raycast_us_per_frame": 1e6 / raycast,
        "raycast_frames_per_s_self_occlusion": with_hand,
        "fk_frames_per_s": fk,
        "raycast_frames_per_s_batched": raycast_batched,
        "fk_frames_per_s_batched": fk_batched,
        "batch": batch,
        # measured in this run: the same casting sensor by sensor (bit-identical distances)
        "baseline_raycast_frames_per_s": reference,
        "raycast_speedup_vs_baseline": raycast / reference,
        "target_raycast_frames_per_s": 5000.0,  # issue 16: one frame per call
        "target_raycast_frames_per_s_batched": 25000.0,
    }
    # the VL6180X driver's bus cost on the simulated I2C bus (its own module, shared with
    # the driver's docs): wire_us_per_frame, wire_us_per_frame_single_shot, transactions...
    from .experiments.vl6180x_wire import wire_bench_figures

    result.update(wire_bench_figures(seed))
    return result


def _text(r: dict[str, Any]) -> str:
    return "\n".join([
        f"scene ray casting: {r['sensors']} sensors x {r['rays_per_sensor']} rays ({r['cone_angle_deg']:g} deg cones)",
        f"  one frame per call : {r['raycast_frames_per_s']:10.0f} frames/s ({r['raycast_us_per_frame']:.0f} us/frame; "
        f"target {r['target_raycast_frames_per_s']:.0f})",
        f"  sensor by sensor   : {r['baseline_raycast_frames_per_s']:10.0f} frames/s (the reference, same distances; "
        f"{r['raycast_speedup_vs_baseline']:.2f}x)",
        f"  + hand occluding   : {r['raycast_frames_per_s_self_occlusion']:10.0f} frames/s (Scene(self_occlusion=True))",
        f"  batched ({r['batch']})    : {r['raycast_frames_per_s_batched']:10.0f} frames/s "
        f"(target {r['target_raycast_frames_per_s_batched']:.0f})",
        f"forward kinematics : {r['fk_frames_per_s']:10.0f} frames/s one per call, "
        f"{r['fk_frames_per_s_batched']:.0f} batched",
        f"VL6180X x16 on the simulated I2C bus at {r['wire_bus_hz'] / 1e3:.0f} kHz (us of wire per frame):",
        f"  continuous, polled : {r['wire_us_per_frame']:10.0f} us, {r['transactions_per_frame']:.0f} transactions "
        f"(target <= {r['wire_target_us_per_frame']:.0f})",
        f"  continuous, GPIO1  : {r['wire_us_per_frame_irq']:10.0f} us, {r['transactions_per_frame_irq']:.0f} transactions "
        f"(target <= {r['wire_target_us_per_frame_irq']:.0f})",
        f"  previous procedure : {r['wire_us_per_frame_old']:10.0f} us, {r['transactions_per_frame_old']:.0f} transactions "
        f"({r['wire_ratio_old_to_new']:.2f}x polled, {r['wire_ratio_old_to_irq']:.2f}x GPIO1)",
        f"  single shot, 1 by 1: {r['wire_us_per_frame_single_shot']:10.0f} us, "
        f"{r['transactions_per_frame_single_shot']:.0f} transactions ({r['wire_ratio_single_shot_to_new']:.2f}x polled; "
        f"a frame every {r['wire_frame_period_ms_single_shot']:.0f} ms instead of {r['wire_frame_period_ms']:.0f})",
        f"  behind 2 TCA9548As : {r['wire_us_per_frame_mux']:10.0f} us polled, {r['wire_us_per_frame_mux_irq']:.0f} GPIO1, "
        f"{r['wire_us_per_frame_mux_old']:.0f} previous",
    ])


def _main(args: argparse.Namespace) -> int:
    emit(args, run_bench(args.seed, args.frames), _text)
    return 0
