"""The measurements of ``handctl bench proximity``: the scene's ray casting and forward
kinematics next to their references (:mod:`.raycast_reference`) in the same run.

Rates are frames per CPU second (``time.process_time``), so a figure is the work of this
process. The machine is shared and its load varies from second to second, so a figure and
its reference are timed in turns (five rounds, each figure its best round), not one after
the other.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["raycast_figures", "cpu_rate", "interleaved_rates"]


def cpu_rate(fn: Callable[[int], object], n: int) -> float:
    """Calls of ``fn(i)`` per CPU second, best of three runs of ``n`` calls."""
    return interleaved_rates([(fn, n)], rounds=3)[0]


def interleaved_rates(jobs: list[tuple[Callable[[int], object], int]], rounds: int = 5) -> list[float]:
    """Calls per CPU second of each ``(fn, n)``, measured in turns: every round runs each
    ``fn`` for ``n // rounds`` calls (``i`` counting on across rounds), so a candidate and
    its reference see the same moments of a shared machine; each figure is its best round."""
    for fn, _ in jobs:
        fn(0)  # warm-up
    best = [0.0] * len(jobs)
    for r in range(rounds):
        for j, (fn, n) in enumerate(jobs):
            calls = max(1, n // rounds)
            start = time.process_time()
            for i in range(r * calls, (r + 1) * calls):
                fn(i)
            cpu = time.process_time() - start
            best[j] = max(best[j], calls / cpu if cpu > 0 else float("inf"))
    return best


def raycast_figures(seed: int, frames: int, *, progress: Callable[..., Any] | None = None) -> dict[str, Any]:
    """The scene's figures (see ``handctl bench proximity``) on a power reach of the medium
    cylinder, ``frames`` frames along it; ``progress(items, total, label)`` wraps the stages."""
    from ...sim import SimWorld
    from ...sim.scene import GraspPosture, Scene, SubjectStyle, parse_object, plan_reach
    from .raycast_reference import (
        ReferenceScene,
        reference_cast_sensors,
        reference_forward,
        reference_true_distances,
        reference_true_distances_by_sensor,
    )

    obj = parse_object("MC")
    scene = Scene([obj], table_z=0.0).attach(SimWorld(seed=seed))
    trial = plan_reach(obj, GraspPosture.POWER, style=SubjectStyle.draw(0, 0, seed=seed))
    trial.play(scene)
    ref = ReferenceScene(scene)
    times = [float(t) for t in np.linspace(trial.t0, trial.close_start_s + trial.close_s, frames)]
    n_ref = max(frames // 4, 50)
    kin = scene.kinematics
    qs = np.array([trial.joints(t) for t in times])
    batch = min(256, frames)
    poses = [scene.hand_pose(t) for t in times]
    rot = np.stack([p[0] for p in poses[:batch]])
    pos = np.stack([p[1] for p in poses[:batch]])
    n_batches = max(10, 2 * frames // batch)

    def with_hand(i: int) -> None:
        scene.self_occlusion = True
        try:
            scene.true_distances(times[i % frames])
        finally:
            scene.self_occlusion = False

    def with_hand_ref(i: int) -> None:
        reference_cast_sensors(ref, *poses[i % frames], qs[i % frames], self_occlusion=True)

    # groups measured in turns: (figure, what is timed, calls in all, frames per call)
    groups: list[list[tuple[str, Callable[[int], object], int, int]]] = [
        [("raycast", lambda i: scene.true_distances(times[i % frames]), frames, 1),
         ("reference", lambda i: reference_true_distances(ref, times[i % frames]), n_ref, 1),
         ("by_sensor", lambda i: reference_true_distances_by_sensor(ref, times[i % frames]), n_ref, 1)],
        [("self_occlusion", with_hand, n_ref, 1), ("self_occlusion_reference", with_hand_ref, n_ref, 1)],
        [("fk", lambda i: kin.forward(qs[i % frames]), frames, 1),
         ("fk_reference", lambda i: reference_forward(kin, qs[i % frames]), frames, 1)],
        [("batched", lambda _: scene.cast_sensors(scene.sensor_rays(rot, pos, qs[:batch])), n_batches, batch),
         ("batched_reference", lambda _: reference_cast_sensors(ref, rot, pos, qs[:batch]), n_batches, batch)],
        [("fk_batched", lambda _: kin.forward(qs[:batch]), n_batches, batch),
         ("fk_batched_reference", lambda _: reference_forward(kin, qs[:batch]), n_batches, batch)],
    ]
    rate: dict[str, float] = {}
    staged = groups if progress is None else progress(groups, len(groups), "bench proximity")
    for group in staged:
        rates = interleaved_rates([(fn, n) for _, fn, n, _ in group])
        rate.update({name: r * per_call for (name, _, _, per_call), r in zip(group, rates)})
    # the optimised path must give the reference's distances bit for bit on every frame timed
    identical = all(np.array_equal(scene.true_distances(t), reference_true_distances(ref, t)) for t in times)
    d_fast, t_fast = scene.cast_sensors(scene.sensor_rays(rot, pos, qs[:batch]))
    d_ref, t_ref = reference_cast_sensors(ref, rot, pos, qs[:batch])
    identical = identical and np.array_equal(d_fast, d_ref) and np.array_equal(t_fast, t_ref)
    result: dict[str, Any] = {
        "bench": "proximity",
        "seed": seed,
        "frames": frames,
        "sensors": len(scene.mounts),
        "rays_per_sensor": 1 + scene.cone_rays,
        "cone_angle_deg": scene.cone_angle_deg,
        "clock": "process_time",
        "raycast_frames_per_s": rate["raycast"],
        "raycast_us_per_frame": 1e6 / rate["raycast"],
        "reference_raycast_frames_per_s": rate["reference"],
        "raycast_speedup_vs_reference": rate["raycast"] / rate["reference"],
        # the straightforward per-primitive loop, sensor by sensor (bit-identical distances)
        "baseline_raycast_frames_per_s": rate["by_sensor"],
        "raycast_speedup_vs_baseline": rate["raycast"] / rate["by_sensor"],
        "raycast_frames_per_s_self_occlusion": rate["self_occlusion"],
        "reference_raycast_frames_per_s_self_occlusion": rate["self_occlusion_reference"],
        "fk_frames_per_s": rate["fk"],
        "reference_fk_frames_per_s": rate["fk_reference"],
        "fk_speedup_vs_reference": rate["fk"] / rate["fk_reference"],
        "raycast_frames_per_s_batched": rate["batched"],
        "reference_raycast_frames_per_s_batched": rate["batched_reference"],
        "raycast_speedup_vs_reference_batched": rate["batched"] / rate["batched_reference"],
        "fk_frames_per_s_batched": rate["fk_batched"],
        "reference_fk_frames_per_s_batched": rate["fk_batched_reference"],
        "batch": batch,
        "raycast_identical_to_reference": bool(identical),
        "target_raycast_frames_per_s": 5000.0,  # issue 16: one frame per call
        "target_raycast_frames_per_s_batched": 25000.0,
    }
    return result
