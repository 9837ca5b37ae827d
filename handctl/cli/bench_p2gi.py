"""``handctl bench p2gi``: how long one P2GI decision takes on this machine.

A decision is what :meth:`~handctl.p2gi.P2GIController.step` does between reading the
devices and commanding the hand: map update, features, both decoders, tracking and finger
planning (``decision_latency_ms_p50`` / ``_p99``, from closed-loop trials of the 16 tasks),
timed with ``time.process_time`` (this process's CPU time, so other processes on a loaded
machine do not count; ``_wall`` variants: the same trials on ``time.perf_counter``).
Its parts are timed alone on the frames those trials recorded: ``map_updates_per_s``
(:meth:`~handctl.p2gi.PointCloudMap.update`), ``decoders_us`` (both perceptrons on one
input) and ``plan_us``. The baseline measured in the same run is the decoders evaluated by
scikit-learn's own ``predict_proba`` / ``predict`` on the same weights (when the ``learn``
extra is installed), next to the paper's budget of 25 ms per decision (seed 000, an
i5-4690 PC). Wall-clock figures: they vary with the machine's load.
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
    fn()
    best = float("inf")
    for _ in range(3):  # best of three: the machine is shared
        start = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - start) / n)
    return best * 1e6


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
    from ..p2gi import load_baseline
    from ..sim.scene import P2GI_TASKS
    from .common import progress
    from .experiments.p2gi_sim import run_trial

    dec = load_baseline()
    assert dec.posture is not None and dec.shape is not None
    lat: list[float] = []
    recs = []
    jobs = [(s, p, k) for s, p in P2GI_TASKS for k in range(trials)]
    for spec, p, k in progress(jobs, len(jobs), "p2gi trials", enabled=not quiet):
        r = run_trial(spec, p, dec, subject=1, trial=k, seed=seed, timer=time.process_time)
        lat += [rec.latency_s * 1e3 for rec in r.records]
        recs += r.records
    # the same decisions timed on the wall clock (one more trial per task: waits for the CPU count here)
    wall: list[float] = []
    for spec, p, k in jobs:
        r = run_trial(spec, p, dec, subject=1, trial=k, seed=seed, timer=time.perf_counter)
        wall += [rec.latency_s * 1e3 for rec in r.records]
    mid = [r for r in recs if r.n_points >= 3]
    rec = mid[len(mid) // 2]
    decoders_us = _best_us(lambda: (dec.posture.predict_proba(rec.posture_input),  # type: ignore[union-attr]
                                    dec.shape.predict(rec.shape_input)), 300)  # type: ignore[union-attr]
    from ..hands import allegro_p2gi
    from ..p2gi import FingerPlanner, PointCloudMap
    from ..types import Pose, ProximityFrame

    planner = FingerPlanner(allegro_p2gi())
    plan_us = _best_us(lambda: planner.plan(rec.posture, rec.centre_hand_m, rec.size_m), 300)
    # map updates on a steady stream of fresh frames (each one a new timestamp)
    cloud = PointCloudMap(allegro_p2gi())
    q = rec.plan.q_open
    pose = Pose(timestamp=0.0, position_m=np.zeros(3), orientation_xyzw=np.array([0.0, 0.0, 0.0, 1.0]))
    d = np.clip(rec.posture_input[15:31], 0.0, 99.0)
    counter = [0]

    def one_update() -> None:
        counter[0] += 1
        jitter = (counter[0] % 37) * 0.3
        cloud.update(ProximityFrame(timestamp=counter[0] * 0.01, distance_mm=d + jitter, valid=np.ones(16, bool),
                                    status=np.zeros(16, np.uint8)), pose, q)

    map_us = _best_us(one_update, 500)
    sk = _sklearn_baseline(dec, rec.posture_input, rec.shape_input)
    p50, p99 = float(np.percentile(lat, 50)), float(np.percentile(lat, 99))
    out: dict[str, Any] = {
        "decision_latency_ms_p50": round(p50, 4), "decision_latency_ms_p99": round(p99, 4),
        "decision_latency_ms_p50_wall": round(float(np.percentile(wall, 50)), 4),
        "decision_latency_ms_p99_wall": round(float(np.percentile(wall, 99)), 4),
        "decisions": len(lat), "paper_budget_ms": 25.0, "p99_over_paper_budget": round(p99 / 25.0, 4),
        "map_updates_per_s": round(1e6 / map_us, 1), "map_points": cloud.n_points,
        "decoders_us": round(decoders_us, 2), "plan_us": round(plan_us, 2),
        "decoders_us_sklearn_baseline": None if sk is None else round(sk, 2),
        "sklearn_over_numpy": None if sk is None else round(sk / decoders_us, 2),
        "seed": seed,
    }
    return out


def _main(args: argparse.Namespace) -> int:
    emit(args, run_bench(args.seed, args.trials, args.json))
    return 0
