"""Real-time factor (CPU time) of the FMG simulation loops: ``fmg evaluate``'s trials and ``demo fmg``.

Runs the seven trials ``handctl fmg evaluate --subjects 1 --repetitions 2
--placement-repetitions 2`` runs (identification with the rest on the table and lifted,
placement A/B/C, assistance with the glove assisting and passive) and ``demo fmg``'s
session, each timed with ``time.process_time()``, and prints simulated seconds over CPU
seconds per loop, with the FMG classifier's share (its ``predict`` timed inside the run; the
classifier is another part of the work). It imports only what main has too, so the same
file measures both trees in the same conditions::

    PYTHONPATH=/path/to/main python benchmarks/fmg_loops.py --seed 5
    PYTHONPATH=. python benchmarks/fmg_loops.py --seed 5

``--json`` prints one JSON object. Tuned on nothing: the loops' arithmetic is not changed by
the speed work (their outputs are compared byte for byte by the tests).
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

TRIALS = (("identification", "A", 2, None, "table"), ("identification", "A", 2, None, "lifted"),
          ("placement", "A", 2, None, None), ("placement", "B", 2, None, None), ("placement", "C", 2, None, None),
          ("assistance", "A", 3, "assist", None), ("assistance", "A", 3, "passive", None))


class _Meter:
    """CPU seconds spent inside ``ThresholdClassifier.predict`` while installed."""

    def __init__(self) -> None:
        from handctl.fmg.classifier import ThresholdClassifier

        self.cls, self.original, self.seconds = ThresholdClassifier, ThresholdClassifier.predict, 0.0
        meter = self

        def timed(clf: Any, *args: Any, **kwargs: Any) -> Any:
            t = time.process_time()
            try:
                return meter.original(clf, *args, **kwargs)
            finally:
                meter.seconds += time.process_time() - t

        self.cls.predict = timed  # type: ignore[method-assign]

    def close(self) -> None:
        self.cls.predict = self.original  # type: ignore[method-assign]


def _trials(seed: int) -> list[dict[str, Any]]:
    from handctl.cli.experiments.fmg_trials import run_trial
    from handctl.fmg.session import RULE_SETS

    rows = []
    for experiment, placement, reps, glove, posture in TRIALS:
        params: dict[str, Any] = {**RULE_SETS["improved"], "gain_per_v": 0.1}
        if posture:
            params["rest_posture"] = posture
        meter = _Meter()
        t = time.process_time()
        trial = run_trial(seed, 0, experiment, placement=placement, repetitions=reps, params=params, glove=glove,
                          fsr_options={"electrical_noise_v": 0.003})
        cpu = time.process_time() - t
        meter.close()
        sim = trial.session.fsr.clock.now()
        rows.append({"loop": f"{experiment}/{placement}/{glove or posture or '-'}", "sim_s": sim, "cpu_s": cpu,
                     "realtime_factor_cpu": sim / cpu, "classifier_cpu_s": meter.seconds})
    return rows


def _demo(seed: int) -> dict[str, Any]:
    from handctl.cli.demo_fmg import run_demo
    from handctl.sim import SimWorld

    worlds: list[SimWorld] = []
    init = SimWorld.__init__

    def keep(self: SimWorld, *args: Any, **kwargs: Any) -> None:
        init(self, *args, **kwargs)
        worlds.append(self)

    SimWorld.__init__ = keep  # type: ignore[method-assign]
    meter = _Meter()
    try:
        t = time.process_time()
        run_demo(seed)
        cpu = time.process_time() - t
    finally:
        SimWorld.__init__ = init  # type: ignore[method-assign]
        meter.close()
    sim = sum(w.clock.now() for w in worlds)
    return {"loop": "demo fmg", "sim_s": sim, "cpu_s": cpu, "realtime_factor_cpu": sim / cpu,
            "classifier_cpu_s": meter.seconds}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    _demo(args.seed + 1000)  # warm-up: imports and caches outside the timing
    rows = _trials(args.seed)
    total = {"loop": "fmg evaluate trials (all 7)", **{k: sum(r[k] for r in rows) for k in ("sim_s", "cpu_s", "classifier_cpu_s")}}
    total["realtime_factor_cpu"] = total["sim_s"] / total["cpu_s"]
    rows += [total, _demo(args.seed)]
    for r in rows:
        r["classifier_share"] = r["classifier_cpu_s"] / r["cpu_s"]
        r["realtime_factor_cpu_without_classifier"] = r["sim_s"] / (r["cpu_s"] - r["classifier_cpu_s"])
    if args.json:
        print(json.dumps({"seed": args.seed, "timer": "process_time", "loops": rows}, sort_keys=True))
        return
    for r in rows:
        print(f"{r['loop']:34s} {r['sim_s']:7.1f} sim s {r['cpu_s']:7.3f} CPU s {r['realtime_factor_cpu']:6.1f}x  "
              f"classifier {100 * r['classifier_share']:4.1f} % (without it {r['realtime_factor_cpu_without_classifier']:6.1f}x)")


if __name__ == "__main__":
    main()
