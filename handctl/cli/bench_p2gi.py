"""``handctl bench p2gi``: how long one P2GI decision takes on this machine.

A decision is what :meth:`~handctl.p2gi.P2GIController.step` does between reading the
devices and commanding the hand: map update, features, both decoders, tracking and finger
planning (``decision_latency_ms_p50`` / ``_p99``, from closed-loop trials of the 16 tasks),
timed with ``time.process_time`` (this process's CPU time, so other processes on a loaded
machine count less; ``_wall`` variants: the same trials on ``time.perf_counter``).
Its parts are timed alone on the frames those trials recorded, best of five rounds of CPU
time alternating with the reference's: ``map_updates_per_s`` (:meth:`~handctl.p2gi.PointCloudMap.update`), ``decoders_us``
(both perceptrons on one input) and ``plan_us``.

Baselines measured in the same run: every figure also for the straightforward code these
replaced (``handctl.cli.experiments.p2gi_reference``: main's map, planner, tracker,
forward pass and step), the trials of the two interleaved task by task, with the ratio
(``*_reference``, ``*_speedup``) and ``identical_to_reference`` (every step's record of the
two equal bit for bit); the decoders also in scikit-learn's own ``predict_proba`` /
``predict`` on the same weights (when the ``learn`` extra is installed); and the paper's
budget of 25 ms per decision (seed 000, an i5-4690 PC). Wall-clock figures vary with the
machine's load.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from .common import add_common, emit, positive_int

__all__ = ["register", "run_bench"]


def register(benches: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = benches.add_parser("p2gi", help="P2GI decision latency (map, features, decoders, plan) and map updates/s")
    add_common(p)
    p.add_argument("--trials", type=positive_int, default=1, help="closed-loop trials per task (default 1)")
    p.set_defaults(func=_main)


def _best_us(fn: Any, n: int) -> float:
    return _paired_us(fn, None, n)[0]


def _paired_us(fn: Any, ref: Any, n: int, rounds: int = 5) -> tuple[float, float]:
    """Best CPU time per call, us, of ``fn`` and of ``ref`` (None: ``fn`` only), in
    alternating rounds of ``n`` calls, so that a change in the machine's load hits both."""
    import time

    best = [float("inf"), float("inf")]
    for f in (fn, ref):
        if f is not None:
            f()
    for _ in range(rounds):
        for i, f in enumerate((fn, ref)):
            if f is None:
                continue
            start = time.process_time()
            for _ in range(n):
                f()
            best[i] = min(best[i], time.process_time() - start)
    return best[0] / n * 1e6, best[1] / n * 1e6


def _same_records(a: list[Any], b: list[Any]) -> bool:
    if len(a) != len(b):
        return False
    for x, y in zip(a, b, strict=True):
        if (x.t, x.n_points, x.posture, x.size_m, x.phase, x.moving) != (y.t, y.n_points, y.posture, y.size_m,
                                                                          y.phase, y.moving):
            return False
        pairs = ((x.probabilities, y.probabilities), (x.centre_hand_m, y.centre_hand_m),
                 (x.shape_input, y.shape_input), (x.plan.q_open, y.plan.q_open),
                 (x.plan.q_target, y.plan.q_target), (x.plan.contacts_hand_m, y.plan.contacts_hand_m))
        if not all(np.array_equal(u, v, equal_nan=True) for u, v in pairs):
            return False
    return True


def _sklearn_baseline(dec: Any, xp: np.ndarray, xs: np.ndarray) -> float | None:
    try:
        import sklearn.neural_network as nn
    except ImportError:
        return None
    import warnings

    def clone(model: Any, kind: Any, y: Any) -> Any:
        est = kind(hidden_layer_sizes=model.meta.hidden_layers, max_iter=1)
        x = np.zeros((len(y), model.meta.features.size))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            est.fit(x, y)
        est.coefs_ = [w.copy() for w in model.weights]
        est.intercepts_ = [b.copy() for b in model.biases]
        return est

    clf = clone(dec.posture, nn.MLPClassifier, np.array(dec.posture.meta.classes))
    reg = clone(dec.shape, nn.MLPRegressor, np.zeros((3, len(dec.shape.meta.outputs))))
    xp_s = (xp - np.asarray(dec.posture.meta.x_mean)) / np.asarray(dec.posture.meta.x_scale)
    xs_s = (xs - np.asarray(dec.shape.meta.x_mean)) / np.asarray(dec.shape.meta.x_scale)
    return _best_us(lambda: (clf.predict_proba(xp_s[None, :]), reg.predict(xs_s[None, :])), 300)


def run_bench(seed: int, trials: int, quiet: bool) -> dict[str, Any]:
    from ..hands import allegro_p2gi
    from ..p2gi import FingerPlanner, PointCloudMap, load_baseline
    from ..sim.scene import P2GI_TASKS
    from ..types import Pose, ProximityFrame
    from .common import progress
    from .experiments.p2gi_reference import (
        ReferenceController,
        ReferencePlanner,
        ReferencePointCloudMap,
        reference_predict,
        reference_predict_proba,
    )
    from .experiments.p2gi_sim import run_trial

    dec = load_baseline()
    assert dec.posture is not None and dec.shape is not None
    lat: list[float] = []
    lat_ref: list[float] = []
    recs = []
    identical = True
    jobs = [(s, p, k) for s, p in P2GI_TASKS for k in range(trials)]
    for spec, p, k in progress(jobs, len(jobs), "p2gi trials (and the reference)", enabled=not quiet):
        r = run_trial(spec, p, dec, subject=1, trial=k, seed=seed, timer=time.process_time)
        ref = run_trial(spec, p, dec, subject=1, trial=k, seed=seed, timer=time.process_time,
                        controller=ReferenceController)
        lat += [rec.latency_s * 1e3 for rec in r.records]
        lat_ref += [rec.latency_s * 1e3 for rec in ref.records]
        identical = identical and _same_records(r.records, ref.records)
        recs += r.records
    # the same decisions timed on the wall clock (one more trial per task: waits for the CPU count here)
    wall: list[float] = []
    for spec, p, k in jobs:
        r = run_trial(spec, p, dec, subject=1, trial=k, seed=seed, timer=time.perf_counter)
        wall += [rec.latency_s * 1e3 for rec in r.records]
    mid = [r for r in recs if r.n_points >= 3]
    rec = mid[len(mid) // 2]
    posture, shape = dec.posture, dec.shape
    decoders_us, decoders_ref_us = _paired_us(
        lambda: (posture.predict_proba(rec.posture_input), shape.predict(rec.shape_input)),
        lambda: (reference_predict_proba(posture, rec.posture_input), reference_predict(shape, rec.shape_input)), 300)
    planner, planner_ref = FingerPlanner(allegro_p2gi()), ReferencePlanner(allegro_p2gi())
    plan_us, plan_ref_us = _paired_us(lambda: planner.plan(rec.posture, rec.centre_hand_m, rec.size_m),
                                      lambda: planner_ref.plan(rec.posture, rec.centre_hand_m, rec.size_m), 300)
    # map updates on a steady stream of fresh frames (each one a new timestamp)
    q = rec.plan.q_open
    pose = Pose(timestamp=0.0, position_m=np.zeros(3), orientation_xyzw=np.array([0.0, 0.0, 0.0, 1.0]))
    d = np.clip(rec.posture_input[15:31], 0.0, 99.0)

    def updates(cloud: Any) -> Any:
        counter = [0]

        def one_update() -> None:
            counter[0] += 1
            jitter = (counter[0] % 37) * 0.3
            cloud.update(ProximityFrame(timestamp=counter[0] * 0.01, distance_mm=d + jitter, valid=np.ones(16, bool),
                                        status=np.zeros(16, np.uint8)), pose, q)
        return one_update

    cloud, cloud_ref = PointCloudMap(allegro_p2gi()), ReferencePointCloudMap(allegro_p2gi())
    map_us, map_ref_us = _paired_us(updates(cloud), updates(cloud_ref), 500)
    identical = identical and np.array_equal(cloud.world_points_m, cloud_ref.world_points_m)
    sk = _sklearn_baseline(dec, rec.posture_input, rec.shape_input)
    p50, p99 = float(np.percentile(lat, 50)), float(np.percentile(lat, 99))
    r50, r99 = float(np.percentile(lat_ref, 50)), float(np.percentile(lat_ref, 99))
    out: dict[str, Any] = {
        "decision_latency_ms_p50": round(p50, 4), "decision_latency_ms_p99": round(p99, 4),
        "decision_latency_ms_p50_wall": round(float(np.percentile(wall, 50)), 4),
        "decision_latency_ms_p99_wall": round(float(np.percentile(wall, 99)), 4),
        "decision_latency_ms_p50_reference": round(r50, 4), "decision_latency_ms_p99_reference": round(r99, 4),
        "decision_speedup_p50": round(r50 / p50, 2), "decision_speedup_p99": round(r99 / p99, 2),
        "identical_to_reference": bool(identical),
        "decisions": len(lat), "paper_budget_ms": 25.0, "p99_over_paper_budget": round(p99 / 25.0, 4),
        "map_updates_per_s": round(1e6 / map_us, 1), "map_updates_per_s_reference": round(1e6 / map_ref_us, 1),
        "map_update_speedup": round(map_ref_us / map_us, 2), "map_points": cloud.n_points,
        "decoders_us": round(decoders_us, 2), "decoders_us_reference": round(decoders_ref_us, 2),
        "decoders_speedup": round(decoders_ref_us / decoders_us, 2),
        "plan_us": round(plan_us, 2), "plan_us_reference": round(plan_ref_us, 2),
        "plan_speedup": round(plan_ref_us / plan_us, 2),
        "decoders_us_sklearn_baseline": None if sk is None else round(sk, 2),
        "sklearn_over_numpy": None if sk is None else round(sk / decoders_us, 2),
        "seed": seed,
    }
    return out


def _main(args: argparse.Namespace) -> int:
    emit(args, run_bench(args.seed, args.trials, args.json))
    return 0
