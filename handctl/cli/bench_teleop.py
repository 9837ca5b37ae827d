"""``handctl bench teleop``: decoder and interpolator speed against their deadlines.

* prediction time per 20 Hz step (one 9-channel feature vector through 7 SVRs): the
  numpy path (:meth:`TeleopModel.predict`) against scikit-learn's ``SVR.predict`` on the
  same fitted models in the same run (the baseline), and their ratio; the budget is the
  50 ms decode period;
* interpolator steps per second against the 1000 steps/s the arm needs (the ratio is the
  real-time factor).

Wall-clock figures vary run to run; everything else is fixed by ``--seed``.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from .common import add_common, best_time, emit, positive_int

__all__ = ["register", "run_bench"]


def register(benches: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = benches.add_parser("teleop", help="SVR prediction per 20 Hz step (numpy vs scikit-learn), interpolator steps/s")
    add_common(p)
    p.add_argument("--steps", type=positive_int, default=400, help="timed prediction steps (default 400)")
    p.add_argument("--repeats", type=positive_int, default=3, help="timed repeats; the best is reported (default 3)")
    p.set_defaults(func=_main)


def run_bench(seed: int, steps: int = 400, repeats: int = 3) -> dict[str, Any]:
    from ..teleop import GRIDS, CartesianInterpolator, TeleopModel, sequential_subsample
    from ..teleop.rotation import quat_from_euler
    from .experiments.teleop_eval import prepare
    from .experiments.teleop_subject import ELECTRODES, record_session

    _, x, y = prepare(record_session(seed, 0, 0, "TA", 120.0))
    idx = sequential_subsample(len(x), 750)
    model = TeleopModel(grid=GRIDS["quick"]).fit(x[idx], y[idx], features=ELECTRODES)
    rows = x[np.arange(steps) % len(x)]
    agree = float(np.max(np.abs(model.predict(rows) - model.predict_sklearn(rows))))

    def numpy_path() -> None:
        for r in rows:
            model.predict(r[None, :])

    def sklearn_path() -> None:
        for r in rows:
            model.predict_sklearn(r[None, :])

    t_np = best_time(numpy_path, repeats) / steps
    t_sk = best_time(sklearn_path, repeats) / steps
    rng = np.random.default_rng(seed)
    ip = CartesianInterpolator()
    ip.reset([0.55, 0.0, 0.40], [0.0, 0.0, 0.0, 1.0])
    targets = [(np.array([0.55, 0.0, 0.40]) + rng.uniform(-0.1, 0.1, 3), quat_from_euler(*rng.uniform(-0.3, 0.3, 3)))
               for _ in range(50)]
    n_steps = 20000

    def interpolate() -> None:
        for k in range(n_steps):
            if k % 50 == 0:
                ip.set_target(*targets[(k // 50) % len(targets)])
            ip.step()

    t_ip = best_time(interpolate, repeats)
    steps_s = n_steps / t_ip
    return {
        "seed": seed, "steps": steps, "support_vectors": [int(s.shape[0]) for s in model.support_vectors_],
        "predict_ms_per_step_numpy": 1e3 * t_np, "predict_ms_per_step_sklearn": 1e3 * t_sk,
        "sklearn_over_numpy": t_sk / t_np, "decode_budget_ms": 50.0, "budget_over_numpy": 50e-3 / t_np,
        "max_abs_difference": agree,
        "interpolator_steps_per_s": steps_s, "interpolator_required_steps_per_s": 1000.0,
        "interpolator_realtime_factor": steps_s / 1000.0,
    }


def _text(r: dict[str, Any]) -> str:
    return "\n".join([
        f"7 SVRs ({sum(r['support_vectors'])} support vectors), one 20 Hz step: numpy {r['predict_ms_per_step_numpy']:.3f} ms, "
        f"scikit-learn {r['predict_ms_per_step_sklearn']:.3f} ms (x{r['sklearn_over_numpy']:.2f}); "
        f"budget 50 ms is x{r['budget_over_numpy']:.0f} the numpy time; max |numpy - sklearn| {r['max_abs_difference']:.2e}",
        f"interpolator: {r['interpolator_steps_per_s']:.0f} steps/s against the 1000 the arm needs "
        f"(x{r['interpolator_realtime_factor']:.1f} real time)"])


def _main(args: argparse.Namespace) -> int:
    emit(args, run_bench(args.seed, args.steps, args.repeats), _text)
    return 0
