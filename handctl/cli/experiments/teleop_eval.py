"""The paper's numerical evaluation (section III-B) on simulated subjects.

For every subject, modality (NTA, TA) and model: record a session (4 min at 100 Hz ->
6000 samples at 25 Hz, the paper's 5000-7000), run EMG and targets through the 25 Hz /
400 ms chain, subsample the training set sequentially to ``n_train`` samples (750 or
1000), fit the seven SVRs with 10-fold CV grid search, and score the samples *not* in
the training set (normalised with the training statistics) by NMSE per target, as the
paper did. Those test samples interleave with the training ones; the stricter figure
``nmse_holdout`` trains on the first 70 % of the session only and tests on the last 30 %.
``nmse_task`` scores every model of a subject, NTA and TA alike, on one shared
task-oriented test recording (the question Table I's TA/NTA comparison asks: which
training serves the task better), so both are divided by the same test variance.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ...teleop.metrics import nmse
from ...teleop.model import TARGETS, TeleopModel, sequential_subsample
from ...teleop.pipeline import process_recording
from .teleop_subject import ELECTRODES, OBJECTS_HUMAN_M, Session, record_session, record_task_test

#: "near an object": the zone the paper's Fig. 7 shows TA models predicting best, m
NEAR_OBJECT_M = 0.08

__all__ = ["prepare", "run_model", "evaluate", "ModelResult", "PAPER_TABLE_I", "PAPER_TA_RMSE_CM"]

#: the paper's Table I: NMSE mean and standard deviation per target, NTA and TA models
PAPER_TABLE_I: dict[str, dict[str, tuple[float, float]]] = {
    "NTA": {"x": (0.1101, 0.0615), "y": (0.0885, 0.0482), "z": (0.0741, 0.0573), "alpha": (0.1817, 0.1644),
            "beta": (0.1130, 0.0961), "gamma": (0.1362, 0.1292), "force": (0.0357, 0.0386)},
    "TA": {"x": (0.0647, 0.0364), "y": (0.0519, 0.0214), "z": (0.0485, 0.0178), "alpha": (0.1330, 0.1081),
           "beta": (0.0593, 0.0242), "gamma": (0.0934, 0.0921), "force": (0.0223, 0.0128)},
}


#: the paper's TA-phase position error, cm ("non-normalised squared MSE", i.e. RMSE), mean and std
PAPER_TA_RMSE_CM = {"x": (3.12, 0.54), "y": (3.14, 0.95), "z": (3.54, 0.72)}


@dataclass
class ModelResult:
    nmse: dict[str, float]
    nmse_holdout: dict[str, float]
    rmse: dict[str, float]  # per target in its unit (m, rad, N)
    rmse_near_objects_m: float  # wrist position RMSE on test samples within 8 cm of an object
    nmse_next_session: dict[str, float]  # the same model on another session: the electrodes were put on again
    nmse_task: dict[str, float]  # on the subject's shared task-oriented test recording (same electrodes)
    rmse_task: dict[str, float]  # the same, in each target's unit
    n_samples: int
    model: TeleopModel


def prepare(session: Session) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times (m,), features (m, 9), targets (m, 7)) at 25 Hz after the 400 ms average."""
    t, x = process_recording(session.t_s, session.emg_v)
    _, y = process_recording(session.t_s, session.targets)
    return t, x, y


def run_model(seed: int, subject: int, session: int, modality: str, n_train: int = 750,
              grid: dict[str, Any] | None = None, duration_s: float = 240.0, holdout: bool = True) -> ModelResult:
    """Record, train and score one model."""
    rec = record_session(seed, subject, session, modality, duration_s)
    _, x, y = prepare(rec)
    idx = sequential_subsample(len(x), n_train)
    test = np.setdiff1d(np.arange(len(x)), idx)
    model = TeleopModel(grid=grid).fit(x[idx], y[idx], features=ELECTRODES)
    pred = model.predict(x[test])
    scores = nmse(y[test], pred)
    rmse = np.sqrt(np.mean((y[test] - pred) ** 2, axis=0))
    d_obj = np.min([np.linalg.norm(y[test, :3] - o, axis=1) for o in OBJECTS_HUMAN_M.values()], axis=0)
    near = d_obj < NEAR_OBJECT_M
    err = np.sum((y[test, :3] - pred[:, :3]) ** 2, axis=1)
    rmse_near = float(np.sqrt(np.mean(err[near]))) if near.any() else float("nan")
    # a later session of the same subject and modality: new trajectories, bands put on again
    _, x2, y2 = prepare(record_session(seed, subject, session + 1000, modality, duration_s))
    nxt = {t: float(v) for t, v in zip(TARGETS, nmse(y2, model.predict(x2)))}
    # the subject's shared task-oriented test motion, with this session's electrodes still on
    _, x3, y3 = prepare(record_task_test(seed, subject, session))
    p3 = model.predict(x3)
    task = {t: float(v) for t, v in zip(TARGETS, nmse(y3, p3))}
    task_rmse = {t: float(v) for t, v in zip(TARGETS, np.sqrt(np.mean((y3 - p3) ** 2, axis=0)))}
    hold: dict[str, float] = {}
    if holdout:
        cut = int(0.7 * len(x))
        hidx = sequential_subsample(cut, min(n_train, cut))
        hmodel = model.refit(x[hidx], y[hidx])
        hs = nmse(y[cut:], hmodel.predict(x[cut:]))
        hold = {t: float(v) for t, v in zip(TARGETS, hs)}
    return ModelResult({t: float(v) for t, v in zip(TARGETS, scores)}, hold,
                       {t: float(v) for t, v in zip(TARGETS, rmse)}, rmse_near, nxt, task, task_rmse, len(x), model)


def evaluate(seed: int, subjects: int = 3, models: int = 2, n_train: int = 750, grid: str = "small",
             duration_s: float = 240.0, holdout: bool = True, show_progress: bool = True) -> dict[str, Any]:
    """Every subject x modality x model; the JSON-ready figures next to the paper's Table I."""
    from ...teleop.model import GRIDS
    from ..common import progress

    jobs = [(s, m, k) for s in range(subjects) for m in ("NTA", "TA") for k in range(models)]
    rows: list[dict[str, Any]] = []
    for s, m, k in progress(jobs, len(jobs), "teleop models", enabled=show_progress):
        # session numbers differ per modality so NTA and TA sessions wear the bands differently too
        r = run_model(seed, s, 2 * k + (m == "TA"), m, n_train, GRIDS[grid], duration_s, holdout)
        rows.append({"subject": s, "modality": m, "model": k, "samples": r.n_samples, "nmse": r.nmse,
                     "nmse_holdout": r.nmse_holdout, "nmse_next_session": r.nmse_next_session,
                     "nmse_task": r.nmse_task, "rmse_task": r.rmse_task, "rmse": r.rmse, "rmse_near_objects_m": r.rmse_near_objects_m,
                     "hyperparameters": {t: {"C": f.C, "gamma": f.gamma, "epsilon": f.epsilon}
                                         for t, f in zip(TARGETS, r.model.fits_)}})

    def stat(key: str, fn: Any) -> dict[str, dict[str, float]]:
        return {m: {t: float(fn([r[key][t] for r in rows if r["modality"] == m])) for t in TARGETS}
                for m in ("NTA", "TA") if key != "nmse_holdout" or holdout}

    mean, std = stat("nmse", np.mean), stat("nmse", np.std)
    ta_better = {t: bool(mean["TA"][t] < mean["NTA"][t]) for t in TARGETS}
    task_mean = stat("nmse_task", np.mean)
    ta_better_task = {t: bool(task_mean["TA"][t] < task_mean["NTA"][t]) for t in TARGETS}
    paper_better = {t: PAPER_TABLE_I["TA"][t][0] < PAPER_TABLE_I["NTA"][t][0] for t in TARGETS}
    rmse_cm = {m: {t: 100.0 * float(np.mean([r["rmse"][t] for r in rows if r["modality"] == m])) for t in ("x", "y", "z")}
               for m in ("NTA", "TA")}
    return {
        "seed": seed, "subjects": subjects, "models": models, "n_train": n_train, "grid": grid,
        "grid_values": {k: list(v) for k, v in GRIDS[grid].items()}, "session_s": duration_s,
        "samples_per_session": int(np.mean([r["samples"] for r in rows])),
        "nmse": mean, "nmse_std": std,
        "nmse_holdout": stat("nmse_holdout", np.mean) if holdout else None,
        "nmse_next_session": stat("nmse_next_session", np.mean),
        "nmse_task": task_mean, "nmse_task_std": stat("nmse_task", np.std),
        "ta_better_task": ta_better_task, "ta_better_task_targets": sum(ta_better_task.values()),
        "ta_lt_nta_reproduced_task": all(ta_better_task.values()),
        "position_rmse_task_cm": {m: {t: 100.0 * float(np.mean([r["rmse_task"][t] for r in rows if r["modality"] == m]))
                                      for t in ("x", "y", "z")} for m in ("NTA", "TA")},
        "paper_table_i": {m: {t: {"mean": v[0], "std": v[1]} for t, v in PAPER_TABLE_I[m].items()} for m in ("NTA", "TA")},
        "ta_better": ta_better, "ta_better_targets": sum(ta_better.values()),
        "ta_lt_nta_reproduced": all(ta_better.values()), "paper_ta_better_targets": sum(paper_better.values()),
        "position_rmse_cm": rmse_cm,
        "position_rmse_near_objects_cm": {m: 100.0 * float(np.nanmean([r["rmse_near_objects_m"] for r in rows
                                                                         if r["modality"] == m])) for m in ("NTA", "TA")}, "paper_ta_position_rmse_cm": {t: {"mean": v[0], "std": v[1]}
                                                                   for t, v in PAPER_TA_RMSE_CM.items()},
        "protocol": "test = every sample not in the sequential training subsample (the paper's); "
                    "holdout = train on the first 70 % of the session, test on the last 30 %; "
                    "next_session = the model on a later session of the same subject (electrodes put on again); "
                    "task = every model of a subject, NTA and TA, on the same 120 s task-oriented test recording "
                    "(shared trajectory and targets, the model's own electrodes), one test variance for both",
        "per_model": rows,
    }
