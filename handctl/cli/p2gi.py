"""``handctl p2gi train`` and ``handctl p2gi evaluate``: seed 000's decoders and their
closed-loop evaluation on the simulated scene (see ``docs/p2gi.md``)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .common import add_common, emit, positive_int

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    parser = sub.add_parser("p2gi", help="P2GI proximity-perception grasping (seed 000): train, evaluate")
    inner = parser.add_subparsers(dest="p2gi", metavar="ACTION", required=True)
    t = inner.add_parser("train", help="the staged protocol: pre-assigned -> initial -> closed loop -> baseline")
    add_common(t)
    t.add_argument("--out", type=Path, default=None,
                   help="directory for posture.npz/json and shape.npz/json (default: the packaged baseline's)")
    t.add_argument("--quick", action="store_true",
                   help="reduced configuration for tests: 1 + 1 trials per task, 40 training epochs")
    t.set_defaults(func=_train)
    e = inner.add_parser("evaluate", help="closed-loop trials on the simulated scene, scored as seed 000")
    add_common(e)
    e.add_argument("--object", default="MC", help="object spec (catalogue form, e.g. 'cylinder:d=50,h=120,tilt=10')")
    e.add_argument("--posture", choices=("power", "precision", "lateral"), default="power")
    e.add_argument("--trials", type=positive_int, default=5, help="trials (per task with --protocol paper; paper: 5)")
    e.add_argument("--subject", type=int, default=1, help="simulated subject (0 is the experimenter)")
    e.add_argument("--protocol", choices=("paper",), default=None,
                   help="the 16 tasks and six unknown objects per subject, baseline then personalised")
    e.add_argument("--subjects", type=positive_int, default=3, help="subjects with --protocol paper (paper: 10)")
    e.add_argument("--ablations", action="store_true",
                   help="with --protocol paper: also score the Supplementary Note 6 ablations")
    e.add_argument("--models", type=Path, default=None, help="decoder directory (default: the packaged baseline)")
    e.set_defaults(func=_evaluate)


def _train(args: argparse.Namespace) -> int:
    from ..p2gi import baseline_dir
    from .experiments.p2gi_data import TrainConfig, save_decoders, train_staged

    cfg = TrainConfig.quick() if args.quick else TrainConfig()
    decoders, data = train_staged(args.seed, cfg, quiet=args.json)
    out = args.out if args.out is not None else baseline_dir()
    hashes = save_decoders(decoders, out)
    assert decoders.posture is not None and decoders.shape is not None
    result: dict[str, Any] = {
        "seed": args.seed, "quick": bool(args.quick), "out": str(out),
        "weights_sha256": hashes,
        "data_sha256": {"posture": decoders.posture.meta.data_sha256, "shape": decoders.shape.meta.data_sha256},
        "samples": {"posture": len(data.xp), "shape": len(data.xs)},
        "config": {"stage1_trials": cfg.stage1_trials, "stage2_trials": cfg.stage2_trials, "max_iter": cfg.max_iter,
                   "wrong_trials": cfg.wrong_trials},
    }
    emit(args, result)
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from ..p2gi import load_baseline
    from .experiments.p2gi_eval import evaluate_object, evaluate_paper

    decoders = load_baseline(args.models)
    if args.protocol == "paper":
        ablate = None
        if args.ablations:
            from .experiments.p2gi_ablation import ablations

            ablate = ablations
        result = evaluate_paper(subjects=args.subjects, trials=args.trials, seed=args.seed, decoders=decoders,
                                quiet=args.json, ablation=ablate)
    else:
        result = evaluate_object(args.object, args.posture, trials=args.trials, subject=args.subject, seed=args.seed,
                                 decoders=decoders, quiet=args.json)
    emit(args, result)
    return 0
