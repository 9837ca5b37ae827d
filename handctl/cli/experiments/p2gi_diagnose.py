"""A diagnostic of the P2GI object estimate (not part of the package, not an evaluation).

:func:`diagnose_trial` runs one closed-loop trial and, at every step in which the fingers
moved, looks at the map's object cloud with the simulator's knowledge: which primitive each
point lies nearest (the grasped part, a support such as a post or a holder, or the table).
That knowledge is used **here only**, to count how much of the cloud belongs to something
other than the grasped part; the algorithm never sees it. It also reports the tracked
centre and size errors and the posture accuracy of the trial, the figures the support rule
(:mod:`handctl.p2gi.segment`) is meant to improve.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...errors import ConfigError
from ...hands import GraspPosture
from ...hands.frames import matrix_from_quat
from ...p2gi import Decoders, P2GIController
from ...p2gi.segment import object_mask
from .p2gi_sim import TOUCH_M, reach_for, run_trial

__all__ = ["diagnose_trial", "point_owners", "centre_steps", "centre_table", "failure_causes"]


def point_owners(spec: str, posture: str, subject: int, trial: int, seed: int, world_m: np.ndarray) -> np.ndarray:
    """Per point: 0 the grasped part, 1 another part (a support), 2 the table (ground truth
    from the scene's signed distances; diagnostic use only)."""
    obj, _ = reach_for(spec, posture, subject, trial, seed)
    p = np.asarray(world_m, dtype=np.float64).reshape(-1, 3)
    if len(p) == 0:
        return np.zeros(0, dtype=int)
    d = np.stack([np.abs(part.sdf(p)) for part in obj.parts] + [np.abs(p[:, 2])], axis=1)
    owner = np.argmin(d, axis=1)
    out = np.where(owner == obj.grasp_part, 0, 1)
    return np.where(owner == len(obj.parts), 2, out)


def diagnose_trial(spec: str, posture: GraspPosture | str, decoders: Decoders, *, subject: int, trial: int,
                   seed: int) -> dict[str, Any]:
    """Figures of one trial (see the module docstring); ``clouds`` holds, per moving step,
    the map's object cloud before the support rule (world, m), the hand pose and the floor
    height, for offline study of a support rule; ``*_kept_last`` count the points of each
    owner the controller's support rule keeps at the last moving step."""
    p = GraspPosture(posture)
    snaps: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    ctl_rule: list = [None]

    def grab(ctl: P2GIController) -> None:
        rec = ctl.records[-1]
        if not rec.moving or ctl.last_pose is None:
            return
        ctl_rule[0] = ctl.support_rule
        view = ctl.map.view(ctl.last_pose)
        rot = matrix_from_quat(ctl.last_pose.orientation_xyzw)
        pos = np.asarray(ctl.last_pose.position_m, dtype=np.float64)
        snaps.append((view.object_hand_m @ rot.T + pos, rot, pos, np.array([view.floor_height_m])))

    r = run_trial(spec, p, decoders, subject=subject, trial=trial, seed=seed, on_step=grab)
    idx = r.moving or [len(r.records) - 1]
    recs = [r.records[i] for i in idx]
    centre_err = [float(np.linalg.norm(rec.centre_hand_m * 1e3 - r.centre_true_hand_mm[i])) for rec, i in
                  zip(recs, idx, strict=True)]
    cloud_err = [float(np.linalg.norm(rec.cloud_centre_hand_m * 1e3 + r.offset_true_hand_mm[i]
                                      - r.centre_true_hand_mm[i])) for rec, i in zip(recs, idx, strict=True)]
    owners = [point_owners(spec, p.value, subject, trial, seed, s[0]) for s in snaps]
    last = owners[-1] if owners else np.zeros(0, dtype=int)
    # the support rule on the map's cloud (world frame: up is +z), as the controller applies it
    cut = object_mask(snaps[-1][0], np.array([0.0, 0.0, 1.0]), ctl_rule[0]) if snaps else np.zeros(0, dtype=bool)
    return {
        "task": f"{spec}/{p.value}", "subject": subject, "trial": trial,
        "posture_accuracy": float(np.mean([rec.posture == p for rec in recs])),
        "centre_err_mm_last": centre_err[-1], "centre_err_mm_mean": float(np.mean(centre_err)),
        # the cloud centre plus the *true* offset against the true centre: what a perfect
        # offset regressor could reach from this cloud
        "cloud_plus_true_offset_err_mm": float(np.mean(cloud_err)),
        "size_err_mm": float(np.mean([rec.size_m for rec in recs])) * 1e3 - r.size_true_mm,
        "points_last": int(len(last)), "support_points_last": int(np.count_nonzero(last == 1)),
        "table_points_last": int(np.count_nonzero(last == 2)),
        "object_points_kept_last": int(np.count_nonzero(cut & (last == 0))),
        "support_points_kept_last": int(np.count_nonzero(cut & (last == 1))),
        "table_points_kept_last": int(np.count_nonzero(cut & (last == 2))),
        "success": bool(r.success),
        "clouds": snaps, "owners": owners, "result": r,
    }


def fitted_diameter_mm(points_m: np.ndarray, shape: str) -> float:
    """A closed-form size from the cloud (the alternative to the regressor that the
    diagnostic measures): the diameter of the least-squares (Kasa) sphere through the points
    (``shape="sphere"``), or of the circle through their horizontal coordinates
    (``"upright"``: a standing cylinder or box), mm; ``nan`` with fewer than 4 points.
    The shape is the task's (an oracle choice: a real rig would have to decide it)."""
    p = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
    if len(p) < 4:
        return float("nan")
    q = p if shape == "sphere" else p[:, :2]
    a = np.column_stack([2.0 * q, np.ones(len(q))])
    c, *_ = np.linalg.lstsq(a, (q ** 2).sum(axis=1), rcond=None)
    r2 = float(c[-1] + np.sum(c[:-1] ** 2))
    return 2e3 * float(np.sqrt(max(r2, 0.0)))


#: bins of the posture diagnostic: object points in the map, grasp phase, distance (mm)
#: from the palm frame's origin to the true grasp centre
POINT_BINS = (0, 1, 3, 8, 16, 10**9)
PHASE_BINS = (0.0, 0.25, 0.5, 0.75, 1.01)
DISTANCE_BINS_MM = (0.0, 60.0, 80.0, 100.0, 130.0, 1e9)


def _bin(v: float, edges: tuple[float, ...]) -> str:
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        if lo <= v < hi:
            return f"[{lo:g},{hi:g})" if hi < 1e8 else f">={lo:g}"
    return "?"


def posture_steps(tasks: Any, decoders: Decoders, *, subjects: Any, trials: Any, seed: int) -> list[dict[str, Any]]:
    """One row per step in which the fingers moved (the decisions that count, seed 000
    section III-B): task, intended and decided posture, object points in the map, grasp
    phase, distance from the palm to the true grasp centre (simulator knowledge: this
    diagnostic only), and whether the object had been seen at all yet."""
    rows: list[dict[str, Any]] = []
    for subject in subjects:
        for spec, p in tasks:
            for k in trials:
                r = run_trial(spec, p, decoders, subject=subject, trial=k, seed=seed)
                for i in r.moving:
                    rec = r.records[i]
                    rows.append({"task": f"{spec}/{GraspPosture(p).value}", "true": GraspPosture(p).value,
                                 "decided": rec.posture.value, "n_points": rec.n_points, "phase": rec.phase,
                                 "distance_mm": float(np.linalg.norm(r.centre_true_hand_mm[i])),
                                 "subject": subject, "trial": k})
    return rows


def _group_key(row: dict[str, Any], by: str) -> str:
    """The group of a per-step row: its task, or the bin of its points, phase or distance."""
    if by == "task":
        return str(row["task"])
    if by == "points":
        return _bin(row["n_points"], POINT_BINS)
    if by == "phase":
        return _bin(row["phase"], PHASE_BINS)
    if by == "distance":
        return _bin(row["distance_mm"], DISTANCE_BINS_MM)
    raise ConfigError(f"group by {by!r}: expected task, points, phase or distance")


def posture_confusion(rows: list[dict[str, Any]], by: str) -> dict[str, dict[str, Any]]:
    """Accuracy and decided-posture counts of :func:`posture_steps` rows grouped by
    ``"task"``, ``"points"``, ``"phase"`` or ``"distance"``."""
    out: dict[str, dict[str, Any]] = {}
    for row in rows:
        key = _group_key(row, by)
        g = out.setdefault(key, {"steps": 0, "correct": 0, "power": 0, "precision": 0, "lateral": 0})
        g["steps"] += 1
        g["correct"] += int(row["decided"] == row["true"])
        g[row["decided"]] += 1
    for g in out.values():
        g["accuracy"] = round(g["correct"] / max(g["steps"], 1), 3)
    return out


def open_loop_accuracy(spec: str, posture: GraspPosture | str, decoders: Decoders, *, subject: int, trial: int,
                       seed: int) -> dict[str, float]:
    """The decoder's accuracy on the same reach in closed loop (its decisions move the
    fingers, as in use) and with the hand held to the intended posture (``assigned``; the
    decoder only watches): the gap is what the decoder's own decisions do to what the
    finger-mounted sensors see."""
    p = GraspPosture(posture)
    assert decoders.posture is not None
    out = {}
    for name, assigned in (("closed_loop", None), ("intended_preshape", p)):
        r = run_trial(spec, p, decoders, subject=subject, trial=trial, seed=seed, assigned=assigned)
        idx = r.moving or [len(r.records) - 1]
        x = np.array([r.records[i].posture_input for i in idx])
        pred = decoders.posture.predict_proba(x).argmax(axis=1)
        classes = [GraspPosture(c) for c in decoders.posture.meta.classes]
        out[name] = float(np.mean([classes[k] is p for k in pred]))
    return out


def _surface_feet(obj: Any, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each world point moved onto the nearest surface (a part of ``obj`` or the table at
    z = 0), and which it was (``len(obj.parts)``: the table); central differences of the
    nearest part's signed distance give the normal."""
    sd = np.stack([part.sdf(w) for part in obj.parts] + [w[:, 2]], axis=1)
    near = np.argmin(np.abs(sd), axis=1)
    feet = w.copy()
    h = 1e-5
    for j, part in enumerate(obj.parts):
        m = near == j
        if not m.any():
            continue
        q = w[m]
        g = np.stack([(part.sdf(q + h * e) - part.sdf(q - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
        g /= np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-12)
        feet[m] = q - sd[m, j][:, None] * g
    feet[near == len(obj.parts), 2] = 0.0
    return feet, near


def centre_steps(tasks: Any, decoders: Decoders, *, subjects: Any, trials: Any, seed: int) -> list[dict[str, Any]]:
    """The tracked centre's error taken apart, one row per moving step with at least 3
    object points (mm, hand frame). With the simulator's geometry (this diagnostic only):

    * ``cloud_vs_surface``: the cloud centre against the centroid of the same points each
      moved onto the nearest surface of the scene (the cone blur: a VL6180X point lies up
      to ~20 mm off the surface it measured); ``foreign``: the share of the points nearest
      something other than the grasped part (a support, the table);
    * ``label``: the regressor's own target (true centre - cloud centre), and
      ``label_step``: how far it moved since the previous row of the trial (the moving
      target);
    * ``regressor``: cloud centre + estimated offset - true centre (= estimate - label),
      the error of the measurement the tracker is given;
    * ``tracked``: tracked centre - true centre, and ``filter``: tracked centre - that
      measurement (what the Kalman filter adds: lag, early measurements held);
    * the grasp phase, the object points and the distance from the palm to the true centre.
    """
    rows: list[dict[str, Any]] = []
    for subject in subjects:
        for spec, posture in tasks:
            p = GraspPosture(posture)
            for k in trials:
                obj, _ = reach_for(spec, p.value, subject, k, seed)
                clouds: list[tuple[np.ndarray, np.ndarray]] = []

                def grab(ctl: P2GIController, clouds: list[tuple[np.ndarray, np.ndarray]] = clouds) -> None:
                    pose = ctl.last_pose
                    assert pose is not None
                    rot = matrix_from_quat(pose.orientation_xyzw)
                    cloud = ctl.map.object_points(pose)
                    pts = cloud[object_mask(cloud, rot[2], ctl.support_rule)]
                    clouds.append((pts @ rot.T + np.asarray(pose.position_m, dtype=np.float64), rot))

                r = run_trial(spec, p, decoders, subject=subject, trial=k, seed=seed, on_step=grab)
                prev = None
                for i in r.moving:
                    rec, (w, rot) = r.records[i], clouds[i]
                    if rec.n_points < 3:
                        continue
                    true_c = r.centre_true_hand_mm[i]
                    cloud_c = rec.cloud_centre_hand_m * 1e3
                    label = true_c - cloud_c
                    meas = cloud_c + rec.offset_hand_m * 1e3
                    feet, near = _surface_feet(obj, w)
                    surf_c = cloud_c + 1e3 * (rot.T @ (feet.mean(axis=0) - w.mean(axis=0)))
                    rows.append({
                        "task": f"{spec}/{p.value}", "subject": subject, "trial": k, "phase": rec.phase,
                        "n_points": rec.n_points, "distance_mm": float(np.linalg.norm(true_c)),
                        "cloud_vs_surface": float(np.linalg.norm(cloud_c - surf_c)),
                        "foreign": float(np.mean(near != obj.grasp_part)),
                        "label": float(np.linalg.norm(label)),
                        "label_step": float(np.linalg.norm(label - prev)) if prev is not None else float("nan"),
                        "regressor": float(np.linalg.norm(meas - true_c)),
                        "tracked": float(np.linalg.norm(rec.centre_hand_m * 1e3 - true_c)),
                        "filter": float(np.linalg.norm(rec.centre_hand_m * 1e3 - meas)),
                        "success": bool(r.success)})
                    prev = label
    return rows


def centre_table(rows: list[dict[str, Any]], by: str) -> dict[str, dict[str, float]]:
    """RMS of each :func:`centre_steps` error grouped by ``"task"``, ``"points"``,
    ``"phase"`` or ``"distance"`` (``foreign``: mean share; ``steps``: rows)."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        key = _group_key(row, by)
        groups.setdefault(key, []).append(row)
    out: dict[str, dict[str, float]] = {}
    for key, g in groups.items():
        t: dict[str, float] = {"steps": float(len(g)), "foreign": round(float(np.mean([x["foreign"] for x in g])), 3)}
        for name in ("cloud_vs_surface", "label", "label_step", "regressor", "filter", "tracked"):
            v = np.array([x[name] for x in g], dtype=np.float64)
            v = v[np.isfinite(v)]
            t[name] = round(float(np.sqrt(np.mean(v ** 2))), 1) if v.size else float("nan")
        out[key] = t
    return out


def failure_causes(tasks: Any, decoders: Decoders, *, subjects: Any, trials: Any, seed: int) -> list[dict[str, Any]]:
    """Every failed trial with which parts of the task-success criterion
    (:func:`~handctl.cli.experiments.p2gi_sim.grasp_success`) it missed: ``posture``,
    ``closed`` (phase short of 1 at the end of the hold), ``thumb`` / ``finger`` (no
    contact), ``opposed`` (no antipodal pair), ``aperture`` (a finger > 5 mm inside the
    object at the planned aperture); with the tracked centre's error at the end (mm, hand
    frame) and the tracked and true sizes."""
    out: list[dict[str, Any]] = []
    for subject in subjects:
        for spec, posture in tasks:
            for k in trials:
                r = run_trial(spec, posture, decoders, subject=subject, trial=k, seed=seed)
                if r.success:
                    continue
                d, last = r.success_detail, r.records[-1]
                touching = list(d["touching"])  # type: ignore[call-overload]
                missed = [name for name, bad in (
                    ("posture", not d["posture_ok"]), ("closed", not d["closed"]),
                    ("thumb", "thumb" not in touching), ("finger", not [f for f in touching if f != "thumb"]),
                    ("opposed", not d["opposed"]),
                    ("aperture", float(d["aperture_penetration_mm"]) > 1e3 * TOUCH_M))  # type: ignore[arg-type]
                    if bad]
                out.append({"task": f"{spec}/{GraspPosture(posture).value}", "subject": subject, "trial": k,
                            "missed": missed, "centre_err_mm": (last.centre_hand_m * 1e3
                                                                - r.centre_true_hand_mm[-1]).round(1).tolist(),
                            "size_mm": round(last.size_m * 1e3, 1), "size_true_mm": r.size_true_mm})
    return out
