"""``handctl teleop evaluate`` and ``handctl teleop train``: seed 004's EMG decoder.

``evaluate`` reproduces the paper's numerical evaluation (section III-B, Table I) on
simulated subjects: per subject, modality (NTA, TA) and model, a 4-minute session, the
25 Hz / 400 ms chain, 750 (or 1000) sequentially subsampled training samples, seven RBF
SVRs with 10-fold CV grid search, NMSE on the samples left out. ``train`` fits one model
on a simulated session and writes it as ``STEM.npz`` + ``STEM.json`` (no pickle).
Both need ``handctl[learn]``.
"""

from __future__ import annotations

import argparse
from typing import Any

from .common import add_common, emit, positive_float, positive_int

__all__ = ["register"]

_TARGETS = ("x", "y", "z", "alpha", "beta", "gamma", "force")


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    parser = sub.add_parser("teleop", help="EMG teleoperation: pose and force regression (seed 004)")
    inner = parser.add_subparsers(dest="teleop", metavar="ACTION", required=True)
    p = inner.add_parser("evaluate", help="NMSE per target for NTA and TA training, next to the paper's Table I")
    add_common(p)
    p.add_argument("--subjects", type=positive_int, default=3, help="simulated subjects (default 3, as the paper)")
    p.add_argument("--models", type=positive_int, default=2, help="models (sessions) per subject and modality (default 2)")
    p.add_argument("--n-train", type=int, choices=(750, 1000), default=750, help="training subsample (paper: 750, later 1000)")
    p.add_argument("--grid", choices=("full", "small", "quick"), default="small",
                   help="hyper-parameter grid: full 27 points, small 4 (default), quick 1")
    p.add_argument("--session-s", type=positive_float, default=240.0, help="session length, s (default 240: 6000 samples)")
    p.add_argument("--no-holdout", action="store_true", help="skip the stricter first-70 %% / last-30 %% figure")
    p.set_defaults(func=_evaluate)
    t = inner.add_parser("train", help="fit a model on a simulated session and save it (STEM.npz + STEM.json)")
    t.add_argument("--out", required=True, help="file stem; writes STEM.npz and STEM.json")
    t.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    t.add_argument("--subject", type=int, default=0, help="simulated subject (default 0)")
    t.add_argument("--modality", choices=("NTA", "TA"), default="TA", help="training modality (default TA)")
    t.add_argument("--n-train", type=int, choices=(750, 1000), default=750)
    t.add_argument("--grid", choices=("full", "small", "quick"), default="small")
    t.add_argument("--json", action="store_true", help="print one JSON object")
    t.set_defaults(func=_train)


def _text(r: dict[str, Any]) -> str:
    lines = [f"EMG -> pose/force SVR, {r['subjects']} simulated subjects x {r['models']} models per modality, "
             f"{r['n_train']} training samples of ~{r['samples_per_session']}, grid {r['grid']}, seed {r['seed']}",
             "NMSE (test = samples not in the training subsample, as the paper)",
             f"{'':8}{'NTA ours':>16}{'NTA paper':>16}{'TA ours':>16}{'TA paper':>16}  TA<NTA"]
    for t in _TARGETS:
        row = f"{t:8}"
        for m in ("NTA", "TA"):
            p = r["paper_table_i"][m][t]
            row += f"{r['nmse'][m][t]:>9.4f} ±{r['nmse_std'][m][t]:.3f}{p['mean']:>9.4f} ±{p['std']:.3f}"
        lines.append(row + f"  {'yes' if r['ta_better'][t] else 'no'}")
    lines.append(f"TA < NTA for {r['ta_better_targets']}/7 targets (paper: {r['paper_ta_better_targets']}/7); "
                 f"reproduced for all: {r['ta_lt_nta_reproduced']}")
    if r.get("nmse_holdout"):
        lines.append("NMSE, stricter hold-out (train first 70 %, test last 30 %): " + "; ".join(
            f"{m} " + " ".join(f"{t} {r['nmse_holdout'][m][t]:.3f}" for t in _TARGETS) for m in ("NTA", "TA")))
    lines.append("NMSE on a later session (electrodes put on again): " + "; ".join(
        f"{m} " + " ".join(f"{t} {r['nmse_next_session'][m][t]:.3f}" for t in _TARGETS) for m in ("NTA", "TA")))
    lines.append("NMSE, both modalities on the same task-oriented test recording: " + "; ".join(
        f"{m} " + " ".join(f"{t} {r['nmse_task'][m][t]:.3f}" for t in _TARGETS) for m in ("NTA", "TA"))
        + f"; TA < NTA for {r['ta_better_task_targets']}/7")
    cm = r["position_rmse_cm"]["TA"]
    lines.append("TA position RMSE, cm: " + ", ".join(f"{t} {cm[t]:.2f} (paper {r['paper_ta_position_rmse_cm'][t]['mean']})"
                                                       for t in ("x", "y", "z")))
    near = r["position_rmse_near_objects_cm"]
    lines.append(f"wrist position RMSE within 8 cm of the objects: NTA {near['NTA']:.2f} cm, TA {near['TA']:.2f} cm")
    return "\n".join(lines)


def _evaluate(args: argparse.Namespace) -> int:
    from .experiments.teleop_eval import evaluate

    result = evaluate(args.seed, args.subjects, args.models, args.n_train, args.grid, args.session_s,
                      holdout=not args.no_holdout, show_progress=not args.json)
    emit(args, result, _text)
    return 0


def _train(args: argparse.Namespace) -> int:
    from ..teleop.model import GRIDS, TeleopModel, sequential_subsample
    from .experiments.teleop_eval import prepare
    from .experiments.teleop_subject import ELECTRODES, record_session

    _, x, y = prepare(record_session(args.seed, args.subject, 0, args.modality))
    idx = sequential_subsample(len(x), args.n_train)
    model = TeleopModel(grid=GRIDS[args.grid]).fit(x[idx], y[idx], features=ELECTRODES)
    npz, js = model.save(args.out)
    emit(args, {"npz": str(npz), "json": str(js), "features": model.features_, "targets": model.targets_,
                "hyperparameters": [f.model_dump(exclude={"schema_name", "schema_version"}) for f in model.fits_]})
    return 0
