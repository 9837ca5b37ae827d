"""``handctl p2gi evaluate``: closed-loop P2GI trials scored as seed 000 scores them.

Per trial (``metric_definitions`` in the JSON says the same):

* posture accuracy: the share of decisions equal to the intended posture **among the
  steps in which the fingers moved** (the grasp phase changed), pooled over trials;
* size: the mean of the tracked size over the moving steps, minus the true size; RMSE
  over trials, mm;
* offset: the mean estimated offset over the moving steps minus the mean label (object
  centre minus the centroid of the half surface facing the sensors, Supplementary Note 7);
  RMSE of its length over trials, mm. ``centre_rmse_mm``: the tracked centre at the end
  of closing against the true centre (what the planner actually used);
* task success: see :mod:`.p2gi_sim` (correct posture, closed, opposed contacts, aperture
  wide enough);
* decision latency: map update + features + both decoders + tracking + plan per step,
  measured with ``time.process_time`` (CPU time of this process; the only non-deterministic
  figures).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...hands import GraspPosture
from ...p2gi import Decoders, load_baseline
from ...p2gi.finetune import fine_tune
from ...sim.scene import P2GI_TASKS
from ..common import progress
from .p2gi_data import Dataset
from .p2gi_sim import TrialResult, run_trial

__all__ = ["evaluate_object", "evaluate_paper", "score", "METRIC_DEFINITIONS", "UNKNOWN_TASKS", "PAPER"]

F = NDArray[np.float64]

#: seed 000's six unknown ADL objects and the posture its subjects were asked to use
UNKNOWN_TASKS: tuple[tuple[str, GraspPosture], ...] = (
    ("can", GraspPosture.POWER), ("jar", GraspPosture.POWER), ("rubiks", GraspPosture.PRECISION),
    ("pencil", GraspPosture.PRECISION), ("card", GraspPosture.LATERAL), ("file", GraspPosture.LATERAL))

#: seed 000's figures (section III-C/D), and the issue's targets
PAPER = {
    "known": {"posture_accuracy": {"baseline": 0.936, "personalised": 0.981},
              "size_rmse_mm": {"baseline": 11.2, "personalised": 6.3},
              "offset_rmse_mm": {"baseline": 4.1, "personalised": 2.4},
              "task_success": {"baseline": 0.854, "personalised": 0.931}},
    "unknown": {"posture_accuracy": {"baseline": 0.921, "personalised": 0.978},
                "task_success": {"baseline": 0.897, "personalised": 0.957}},
    "decision_latency_ms": "< 25",
    "issue_targets": {"posture_accuracy_known": 0.99, "posture_accuracy_unknown": 0.95, "size_rmse_mm": 3.0,
                      "offset_rmse_mm": 1.5, "task_success": 0.99, "decision_latency_ms_p99": 1.0},
}

METRIC_DEFINITIONS = {
    "posture_accuracy": "share of posture decisions equal to the intended posture among controller steps in "
                        "which the fingers moved (grasp phase changed), pooled over trials (0..1)",
    "size_rmse_mm": "RMSE over trials of (mean tracked size over the moving steps - true diameter/thickness), mm",
    "offset_rmse_mm": "RMSE over trials of |mean estimated offset - mean label offset| over the moving steps; "
                      "label = object centre - centroid of the half surface facing the sensors (hand frame), mm",
    "offset_cloud_rmse_mm": "RMSE over trials of |mean estimated offset - mean (true centre - cloud centre)| over "
                            "the moving steps: the offset the tracker needs (the regressor's target, p2gi_data), mm",
    "centre_rmse_mm": "RMSE over trials of |tracked object centre - true centre| at the last moving step, mm",
    "task_success": "share of trials where the executed posture at the end is the intended one, the grasp phase "
                    "reached 1 and closing the fingers along the final plan at the final palm pose (fingers stop "
                    "at first contact) gives thumb + finger contact with two opposing contacts (palm counts "
                    "within 20 mm; normals >= 180 - 2 atan(0.8) deg apart) and no finger > 5 mm inside the "
                    "object at the planned aperture (0..1)",
    "decision_latency_ms": "per controller step: map update, features, both decoders, tracking and planning "
                           "(this process's CPU time, time.process_time: other load on the machine does not count)",
}


def _trial_figures(r: TrialResult) -> dict[str, Any]:
    idx = r.moving or [len(r.records) - 1]
    recs = [r.records[i] for i in idx]
    correct = sum(rec.posture == r.posture for rec in recs)
    size_err = float(np.mean([rec.size_m for rec in recs])) * 1e3 - r.size_true_mm
    off_est = np.mean([rec.offset_hand_m * 1e3 for rec in recs], axis=0)
    off_true = np.mean([r.offset_true_hand_mm[i] for i in idx], axis=0)
    off_cloud = np.mean([r.centre_true_hand_mm[i] - r.records[i].cloud_centre_hand_m * 1e3 for i in idx], axis=0)
    centre_err = float(np.linalg.norm(recs[-1].centre_hand_m * 1e3 - r.centre_true_hand_mm[idx[-1]]))
    return {"decisions": len(recs), "correct": int(correct), "size_err_mm": size_err,
            "offset_err_mm": float(np.linalg.norm(off_est - off_true)),
            "offset_cloud_err_mm": float(np.linalg.norm(off_est - off_cloud)), "centre_err_mm": centre_err,
            "success": bool(r.success), "latency_s": [rec.latency_s for rec in r.records]}


def score(trials: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Pooled figures of a list of per-trial figures."""
    if not trials:
        return {}
    dec = sum(t["decisions"] for t in trials)
    return {
        "posture_accuracy": round(sum(t["correct"] for t in trials) / max(dec, 1), 4),
        "size_rmse_mm": round(float(np.sqrt(np.mean([t["size_err_mm"] ** 2 for t in trials]))), 2),
        "offset_rmse_mm": round(float(np.sqrt(np.mean([t["offset_err_mm"] ** 2 for t in trials]))), 2),
        "offset_cloud_rmse_mm": round(float(np.sqrt(np.mean([t["offset_cloud_err_mm"] ** 2 for t in trials]))), 2),
        "centre_rmse_mm": round(float(np.sqrt(np.mean([t["centre_err_mm"] ** 2 for t in trials]))), 2),
        "task_success": round(float(np.mean([t["success"] for t in trials])), 4),
        "trials": len(trials),
    }


def _latency(trials: Sequence[dict[str, Any]]) -> dict[str, float]:
    lat = np.array([x for t in trials for x in t["latency_s"] if np.isfinite(x)]) * 1e3
    if lat.size == 0:
        return {}
    return {"decision_latency_ms_p50": round(float(np.percentile(lat, 50)), 4),
            "decision_latency_ms_p99": round(float(np.percentile(lat, 99)), 4)}


def evaluate_object(spec: str, posture: GraspPosture | str, *, trials: int, subject: int, seed: int,
                    decoders: Decoders | None = None, quiet: bool = False) -> dict[str, Any]:
    """``handctl p2gi evaluate --object SPEC --posture P``: closed-loop trials of one task."""
    dec = decoders if decoders is not None else load_baseline()
    p = GraspPosture(posture)
    figs = []
    for k in progress(range(trials), trials, f"{spec} {p.value}", enabled=not quiet):
        r = run_trial(spec, p, dec, subject=subject, trial=k, seed=seed, timer=time.process_time)
        f = _trial_figures(r)
        f["detail"] = r.success_detail
        figs.append(f)
    out: dict[str, Any] = {"object": spec, "posture": p.value, "subject": subject, "seed": seed,
                           "overall": score(figs)}
    out["tasks"] = {f"{spec}/{p.value}": score(figs)}
    out["failures"] = [f["detail"] for f in figs if not f["success"]]
    out.update(_latency(figs))
    out["metric_definitions"] = METRIC_DEFINITIONS
    return out


def _session(tasks: Sequence[tuple[str, GraspPosture]], dec: Decoders, subject: int, trials: Sequence[int], seed: int,
             data: Dataset | None, quiet: bool, label: str) -> dict[str, list[dict[str, Any]]]:
    per_task: dict[str, list[dict[str, Any]]] = {}
    jobs = [(s, p, k) for s, p in tasks for k in trials]
    for spec, p, k in progress(jobs, len(jobs), label, enabled=not quiet):
        r = run_trial(spec, p, dec, subject=subject, trial=k, seed=seed, timer=time.process_time)
        if data is not None and (spec, p) in P2GI_TASKS:
            # personalisation data come from the seven training objects only (seed 000:
            # "using seven basic objects"); the unknown objects stay unknown
            data.add_trial(r)
        per_task.setdefault(f"{spec}/{p.value}", []).append(_trial_figures(r))
    return per_task


def _summarise(per_task: dict[str, list[dict[str, Any]]], unknown: set[str]) -> dict[str, Any]:
    known_t = [t for k, v in per_task.items() if k not in unknown for t in v]
    unknown_t = [t for k, v in per_task.items() if k in unknown for t in v]
    return {"known": score(known_t), "unknown": score(unknown_t),
            "tasks": {k: score(v) for k, v in per_task.items()}}


def evaluate_paper(*, subjects: int, trials: int, seed: int, decoders: Decoders | None = None,
                   fine_tune_epochs: int = 20, quiet: bool = False,
                   ablation: Callable[..., dict[str, Any]] | None = None) -> dict[str, Any]:
    """``--protocol paper``: per subject a baseline session (16 tasks + six unknown objects)
    then a personalised session on new trials with decoders fine-tuned on the first
    session's training-task trials (never on the unknown objects)."""
    base = decoders if decoders is not None else load_baseline()
    assert base.posture is not None and base.shape is not None
    tasks = list(P2GI_TASKS) + list(UNKNOWN_TASKS)
    unknown = {f"{s}/{p.value}" for s, p in UNKNOWN_TASKS}
    sessions: dict[str, dict[str, list[dict[str, Any]]]] = {"baseline": {}, "personalised": {}}
    per_subject: dict[str, Any] = {}
    everything: list[dict[str, Any]] = []
    recorded: list[Dataset] = []
    for subj in range(1, subjects + 1):
        data = Dataset()
        s1 = _session(tasks, base, subj, range(trials), seed, data, quiet, f"subject {subj} baseline")
        recorded.append(data)
        xp, yp, xs, ys = data.arrays()
        personal = Decoders(fine_tune(base.posture, xp, yp, seed=seed + subj, epochs=fine_tune_epochs),
                            fine_tune(base.shape, xs, ys, seed=seed + subj, epochs=fine_tune_epochs))
        s2 = _session(tasks, personal, subj, range(trials, 2 * trials), seed, None, quiet,
                      f"subject {subj} personalised")
        for name, sess in (("baseline", s1), ("personalised", s2)):
            for k, v in sess.items():
                sessions[name].setdefault(k, []).extend(v)
                everything.extend(v)
        per_subject[str(subj)] = {"baseline": _summarise(s1, unknown)["known"],
                                  "personalised": _summarise(s2, unknown)["known"]}
    summary = {name: _summarise(sess, unknown) for name, sess in sessions.items()}
    out: dict[str, Any] = {
        "protocol": "paper", "subjects": subjects, "trials_per_task": trials, "seed": seed,
        "overall": summary["personalised"]["known"],
        "overall_unknown": summary["personalised"]["unknown"],
        "sessions": summary, "per_subject": per_subject, "paper": PAPER,
    }
    out.update(_latency(everything))
    if ablation is not None and len(recorded) >= 2:
        train = Dataset()
        for d in recorded[:-1]:
            train = train + d
        out["ablations"] = ablation(train, recorded[-1], seed=seed)
    out["metric_definitions"] = METRIC_DEFINITIONS
    return out
