"""The P2GI decision latency of two trees, in one process, trial by trial interleaved.

On a machine shared with other work, two runs of ``handctl bench p2gi`` minutes apart see
different loads (its p99 moved by 1.5x between back-to-back runs at load 4-5), so a
before/after comparison of separate runs says little. This script imports a second copy
of handctl under another package name (made by hand: ``git archive <commit>`` of the old
tree, its ``handctl`` directory renamed and every ``handctl`` in its ``.py`` files replaced
by the new name) next to the tree on ``sys.path``, and runs the 16 tasks' closed-loop
trials (``bench p2gi``'s: subject 1, trial 0) on both, alternating trial by trial, with
``time.process_time()`` around each decision. It prints for each tree the decision
latency p50 / p95 / p99 and mean of all decisions pooled, and the same of the per-step
minimum over the rounds (the least disturbed value of each step); and checks that the two
trees' records are equal step by step::

    git archive c819785 | tar -x -C /tmp/base
    cp -r /tmp/base/handctl /tmp/bb/handctl_base
    find /tmp/bb/handctl_base -name '*.py' -print0 | xargs -0 sed -i -E 's/\\bhandctl\\b/handctl_base/g'
    PYTHONPATH=/tmp/bb:. python benchmarks/p2gi_paired.py --other handctl_base --seed 7 --rounds 3

``--json`` prints one JSON object.
"""

from __future__ import annotations

import argparse
import importlib
import json
import time
from typing import Any

import numpy as np


def _stats(x: np.ndarray) -> dict[str, float]:
    p50, p95, p99 = np.percentile(x, [50, 95, 99])
    return {"p50": round(float(p50), 4), "p95": round(float(p95), 4), "p99": round(float(p99), 4),
            "mean": round(float(x.mean()), 4)}


def _same(a: Any, b: Any) -> bool:
    if len(a.records) != len(b.records):
        return False
    for x, y in zip(a.records, b.records, strict=True):
        if (x.t, x.n_points, x.posture.value, x.size_m, x.phase) != (y.t, y.n_points, y.posture.value, y.size_m,
                                                                     y.phase):
            return False
        for u, v in ((x.probabilities, y.probabilities), (x.shape_input, y.shape_input),
                     (x.plan.q_target, y.plan.q_target), (x.plan.contacts_hand_m, y.plan.contacts_hand_m)):
            if not np.array_equal(u, v, equal_nan=True):
                return False
    return True


def measure(other: str, seed: int, rounds: int) -> dict[str, Any]:
    trees = {}
    for name in ("handctl", other):
        sim = importlib.import_module(f"{name}.cli.experiments.p2gi_sim")
        tasks = importlib.import_module(f"{name}.sim.scene").P2GI_TASKS
        dec = importlib.import_module(f"{name}.p2gi").load_baseline()
        trees[name] = (sim, tasks, dec)
    lat: dict[str, list[list[float]]] = {n: [] for n in trees}
    identical = True
    for k in range(rounds):
        order = list(trees) if k % 2 == 0 else list(trees)[::-1]
        per: dict[str, list[float]] = {n: [] for n in trees}
        for i in range(len(trees["handctl"][1])):
            results = {}
            for name in order:
                sim, tasks, dec = trees[name]
                spec, posture = tasks[i]
                results[name] = sim.run_trial(spec, posture.value, dec, subject=1, trial=0, seed=seed,
                                              timer=time.process_time)
                per[name] += [1e3 * r.latency_s for r in results[name].records]
            if k == 0:
                identical = identical and _same(results["handctl"], results[other])
        for name in trees:
            lat[name].append(per[name])
    out: dict[str, Any] = {"seed": seed, "rounds": rounds, "identical": identical}
    for name in trees:
        arr = np.array(lat[name])
        out[name] = {"pooled_ms": _stats(arr.ravel()), "per_step_min_ms": _stats(arr.min(axis=0)),
                     "per_round_p99_ms": [round(float(np.percentile(r, 99)), 4) for r in arr]}
    a, b = out["handctl"], out[other]
    out["ratio_other_over_this"] = {k: {s: round(b[k][s] / a[k][s], 3) for s in ("p50", "p99", "mean")}
                                    for k in ("pooled_ms", "per_step_min_ms")}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--other", required=True, help="the second copy's package name (e.g. handctl_base)")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    r = measure(args.other, args.seed, args.rounds)
    if args.json:
        print(json.dumps(r, sort_keys=True))
        return 0
    print(f"seed {r['seed']}, {r['rounds']} rounds, records identical: {r['identical']}")
    for name in ("handctl", args.other):
        print(f"{name:14s} pooled {r[name]['pooled_ms']}  per-step min {r[name]['per_step_min_ms']}  "
              f"per-round p99 {r[name]['per_round_p99_ms']}")
    print(f"{args.other} / handctl: {r['ratio_other_over_this']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
