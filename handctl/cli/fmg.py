"""``handctl fmg evaluate``: the SEM Glove paper's three experiments on simulated subjects.

1. Task identification (section 4.1): calibration, 5 s rest, open/close cycles and grasps of
   objects A, B, C; precision, recall, F1 and accuracy per class and per subject (Eq. 13-16).
2. Sensor placement (section 4.2): the bands rotated to placements A, B and C; open/close
   and grasps of object C, 10 each; accuracy per class and placement.
3. Grasp assistance (section 4.3): 1.2, 2.3 and 3.4 kg payloads grasped three times each
   with ``sim://hand/glove`` driven by the session; fingertip force with and without it.

Per-class figures are averaged over subjects (as the paper's Table 2 and Figure 12); an
``accuracy`` is the mean of the one-vs-rest class accuracies (Eq. 16 per class, then the
mean over the four classes, as the paper's Table 2 reports it), as fractions 0..1. It is
higher than the plain multi-class accuracy (the fraction of windows labelled right), which
is reported next to it as ``overall_accuracy``; the JSON says so in ``metric_definitions``.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from .common import add_common, emit, positive_int, progress

__all__ = ["register", "evaluate"]

METRICS = ("precision", "recall", "f1", "accuracy")
#: what the accuracy figures mean (printed in the JSON so nobody reads one for the other)
METRIC_DEFINITIONS = {
    "accuracy": "mean over the classes rest/open/close/grasp of the one-vs-rest accuracy (TP + TN) / all "
                "(Eq. 16), as the paper's Table 2 reports it; not the multi-class accuracy",
    "overall_accuracy": "plain multi-class accuracy: the fraction of windows whose label is right",
    "macro": "mean over the four classes of each per-class figure",
}
PAPER: dict[str, Any] = {
    "identification": {"precision": 0.97, "recall": 0.97, "f1": 0.97, "accuracy": 0.98,
                       "per_class": {"rest": {"precision": 0.96, "recall": 0.98}, "grasp": {"precision": 0.97, "recall": 0.94}}},
    "placement_per_class_accuracy": {"rest": 0.9815, "open": 0.9924, "close": 1.0, "grasp": 0.9816},
    "calibration_resolution": {"SBw": {"before": 27.88, "after": 60.13}, "SBe": {"before": 27.94, "after": 61.74}},
}


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    parser = sub.add_parser("fmg", help="FMG motion classifier and grasp assistance (SEM Glove paper)")
    inner = parser.add_subparsers(dest="fmg", metavar="ACTION", required=True)
    p = inner.add_parser("evaluate", help="the paper's three experiments on simulated subjects")
    add_common(p)
    p.add_argument("--subjects", type=positive_int, default=6, help="simulated subjects (default 6, as the paper)")
    p.add_argument("--repetitions", type=positive_int, default=6, help="open/close cycles and grasps per object (default 6)")
    p.add_argument("--placement-repetitions", type=positive_int, default=10, help="repetitions per placement (paper: 10)")
    p.add_argument("--rules", choices=("paper", "improved"), default="improved",
                   help="rule set (handctl.fmg.session.RULE_SETS): the paper's, or the improved one (default); "
                        "both are always scored side by side in identification")
    p.add_argument("--aggregation", choices=("all", "any", "majority", "mean"), default=None,
                   help="how per-sensor comparisons combine in the rules (default: the rule set's, mean)")
    p.add_argument("--undecided", choices=("hold", "rest"), default=None, help="output when no rule holds (default: the rule set's)")
    p.add_argument("--k", type=float, default=None, help="threshold gain k of Eq. 7-10 (default: the rule set's, 1.0)")
    p.add_argument("--gain", type=float, default=0.1, help="assistance gain K, level per V of net SBe RMS")
    p.add_argument("--electrical-noise-v", type=float, default=0.003,
                   help="amplifier/ADC noise of the simulated bands, V RMS (default 0.003)")
    p.add_argument("--skip", choices=("placement", "assistance"), action="append", default=[],
                   help="leave out an experiment (repeatable); identification always runs first and its figures "
                        "are the same either way (placement and assistance start fresh worlds of their own)")
    p.set_defaults(func=_main)


def _class_means(per_subject: list[dict[str, Any]], labels: tuple[str, ...]) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for c in labels:
        out[c] = {}
        for m in METRICS:
            vals = [s["per_class"][c][m] for s in per_subject]
            out[c][m] = float(np.nanmean(vals)) if np.isfinite(vals).any() else float("nan")
            out[c][m + "_std"] = float(np.nanstd(vals)) if np.isfinite(vals).any() else float("nan")
    return out


def _summary(per_subject: list[dict[str, Any]], labels: tuple[str, ...]) -> dict[str, Any]:
    per_class = _class_means(per_subject, labels)
    macro = {m: float(np.nanmean([s["macro"][m] for s in per_subject])) for m in METRICS}
    macro.update({m + "_std": float(np.nanstd([s["macro"][m] for s in per_subject])) for m in METRICS})
    return {"accuracy": macro["accuracy"], "macro": macro, "per_class": per_class,
            "overall_accuracy": float(np.mean([s["overall_accuracy"] for s in per_subject]))}


def _slim(s: dict[str, Any], labels: tuple[str, ...]) -> dict[str, Any]:
    return {"macro": s["macro"], "overall_accuracy": s["overall_accuracy"], "windows": s["windows"],
            "per_class": {c: {m: s["per_class"][c][m] for m in (*METRICS, "support")} for c in labels},
            "confusion": s["confusion"]}


#: each change of the improved rules measured alone: (name, rule set, overrides, truth at the window's end)
ABLATIONS: tuple[tuple[str, str, dict[str, Any], bool], ...] = (
    ("paper", "paper", {}, False),
    ("paper + rest recorded with the arm lifted", "paper", {"rest_posture": "lifted"}, False),
    ("paper + hysteresis (stay_fraction 0.6)", "paper", {"stay_fraction": 0.6}, False),
    ("paper + onset on either band (onset either, stay_fraction 0.6)", "paper", {"onset": "either", "stay_fraction": 0.6},
     False),
    ("paper + no new grasp before a motion (regrasp after_motion)", "paper", {"regrasp": "after_motion"}, False),
    ("paper + two-sided rest band", "paper", {"rest_band": "two_sided"}, False),
    ("improved", "improved", {}, False),
    ("improved - rest recorded on the table", "improved", {"rest_posture": "table"}, False),
    ("improved - hysteresis and onset on either band (stay_fraction 1)", "improved", {"stay_fraction": 1.0}, False),
    ("improved - onset on either band (onset both)", "improved", {"onset": "both"}, False),
    ("improved - regrasp rule (regrasp any)", "improved", {"regrasp": "any"}, False),
    ("improved + two-sided rest band", "improved", {"rest_band": "two_sided"}, False),
    ("improved + undecided rest", "improved", {"undecided": "rest"}, False),
    ("paper + one-window onset look-back (delays every decision 100 ms)", "paper", {"lookback_windows": 1}, False),
    ("improved + one-window onset look-back (delays every decision 100 ms)", "improved", {"lookback_windows": 1}, False),
    ("improved - grasp ends at its peak (grasp_exit 0)", "improved", {"grasp_exit": 0.0}, False),
    ("improved - elbow band keeps a movement (elbow_stay off)", "improved", {"elbow_stay": None}, False),
    ("improved - elbow band starts a movement (elbow_onset off)", "improved", {"elbow_onset": None}, False),
    ("improved - grasp when the closing wrist stops falling (grasp_turn off)", "improved", {"grasp_turn": False}, False),
    ("improved - all four (last session's improved rules)", "improved",
     {"grasp_exit": 0.0, "elbow_stay": None, "elbow_onset": None, "grasp_turn": False}, False),
    ("paper + grasp ends at its peak (grasp_exit 0.15)", "paper", {"grasp_exit": 0.15}, False),
    ("paper + elbow band keeps a movement (elbow_stay 0.8)", "paper", {"elbow_stay": 0.8}, False),
    ("paper + elbow band starts a movement (elbow_onset 2)", "paper", {"elbow_onset": 2.0}, False),
    ("paper + grasp when the closing wrist stops falling (grasp_turn)", "paper", {"grasp_turn": True}, False),
    ("improved + one-window look-back where the rule holds at 0.2 k (delays every decision 100 ms)", "improved",
     {"lookback_windows": 1, "lookback_gain": 0.2}, False),
    ("paper + one-window look-back where the rule holds at 0.2 k (delays every decision 100 ms)", "paper",
     {"lookback_windows": 1, "lookback_gain": 0.2}, False),
    ("paper, truth at the window's end instead of the slope's midpoint", "paper", {}, True),
    ("improved, truth at the window's end instead of the slope's midpoint", "improved", {}, True),
)
#: issue 17 part 3's goals, seeds 0-3
TARGETS = {"paper": {"accuracy": 0.98}, "improved": {"accuracy": 0.99, "overall_accuracy": 0.97}}
#: the previous session's figures (accuracy, overall_accuracy) per evaluation seed, on the same
#: simulator (after main's counter_rng fix), before grasp_exit and elbow_stay joined the improved
#: rules (kept for comparison only; the paper rules did not change)
LAST_SESSION = {
    "paper": {0: (0.9788, 0.9576), 1: (0.9717, 0.9434), 2: (0.9714, 0.9427), 3: (0.9734, 0.9468)},
    "improved": {0: (0.9863, 0.9726), 1: (0.9837, 0.9675), 2: (0.9864, 0.9729), 3: (0.9816, 0.9632)},
}


def evaluate(seed: int, subjects: int = 6, repetitions: int = 6, placement_repetitions: int = 10,
             aggregation: str | None = None, undecided: str | None = None, k: float | None = None, gain: float = 0.1,
             electrical_noise_v: float = 0.003, show_progress: bool = True, rules: str = "improved",
             skip: tuple[str, ...] = ()) -> dict[str, Any]:
    """Run the three experiments; returns the JSON-ready figures.

    Identification runs each subject twice, with the rest thresholds recorded on the table
    (the paper's protocol) and with the arm lifted, so both rule sets and every ablation
    are scored on the same cohort; placement and assistance use ``rules``.
    """
    from ..fmg.classifier import AGGREGATIONS, LABELS
    from ..fmg.session import RULE_SETS
    from .experiments.fmg_trials import PAYLOADS, rescore, run_trial

    params: dict[str, Any] = dict(RULE_SETS[rules])
    for key, v in (("aggregation", aggregation), ("undecided", undecided), ("k", k)):
        if v is not None:
            params[key] = v
    params["gain_per_v"] = gain
    fsr = {"electrical_noise_v": electrical_noise_v}
    # 1. task identification
    ident, compare, nu = [], {a: [] for a in AGGREGATIONS}, {"SBw": [], "SBe": []}  # type: ignore[var-annotated]
    by_posture: dict[str, list[Any]] = {"table": [], "lifted": []}
    for i in progress(range(subjects), subjects, "identification", enabled=show_progress):
        for posture in by_posture:
            by_posture[posture].append(run_trial(seed, i, "identification", repetitions=repetitions,
                                                 params={**params, "rest_posture": posture}, fsr_options=fsr))
        trial = by_posture[str(params["rest_posture"])][-1]
        ident.append(rescore(trial, params=params))
        for a in AGGREGATIONS:
            compare[a].append(rescore(trial, a, params=params))
        cal = trial.session.calibration
        assert cal is not None
        for band, res in cal.results.items():
            nu[band].append({"before": res.resolution_before, "after": res.resolution_after, "excitation_v": res.excitation_v,
                             "steps": res.steps, "reached": res.reached})
    identification = _summary(ident, LABELS)
    identification["per_subject"] = [{"subject": f"S{i + 1}", **_slim(s, LABELS)} for i, s in enumerate(ident)]
    identification["paper"] = PAPER["identification"]
    aggregation_table = {a: _summary(v, LABELS) for a, v in compare.items()}

    def scored(name: str, over: dict[str, Any], at_end: bool) -> dict[str, Any]:
        p = {**RULE_SETS[name], **over}
        runs = [rescore(tr, params=p, truth=tr.forearm.labels(np.asarray(tr.log.t)) if at_end else None)
                for tr in by_posture[str(p["rest_posture"])]]
        v = _summary(runs, LABELS)
        return {"accuracy": v["accuracy"], "overall_accuracy": v["overall_accuracy"], "macro_f1": v["macro"]["f1"],
                "recall": {c: v["per_class"][c]["recall"] for c in LABELS},
                "precision": {c: v["per_class"][c]["precision"] for c in LABELS}}

    def before(name: str) -> dict[str, float] | None:
        old = LAST_SESSION.get(name, {}).get(seed)
        return None if old is None else {"accuracy": old[0], "overall_accuracy": old[1]}

    rules_table = {name: {**scored(name, {}, False), "params": dict(RULE_SETS[name]), "target": TARGETS[name],
                          "paper_accuracy": PAPER["identification"]["accuracy"], "last_session": before(name)}
                   for name in RULE_SETS}
    ablation = [{"name": n, "rules": base, "overrides": over, "truth_at_window_end": end, **scored(base, over, end)}
                for n, base, over, end in ABLATIONS]
    best = max(AGGREGATIONS, key=lambda a: aggregation_table[a]["macro"]["f1"] if np.isfinite(aggregation_table[a]["macro"]["f1"]) else -1)
    # 2. placement
    placement: dict[str, Any] | None = None
    if "placement" not in skip:
        placement = {}
        for place in progress(("A", "B", "C"), 3, "placement", enabled=show_progress):
            runs = [rescore(run_trial(seed, i, "placement", placement=place, repetitions=placement_repetitions,
                                      params=params, fsr_options=fsr), aggregation, undecided) for i in range(subjects)]
            summary = _summary(runs, LABELS)
            placement[place] = {"accuracy": summary["accuracy"], "overall_accuracy": summary["overall_accuracy"],
                                "per_class": {c: {m: summary["per_class"][c][m] for m in METRICS} for c in LABELS}}
        placement["per_class_accuracy_over_placements"] = {
            c: float(np.mean([placement[p]["per_class"][c]["accuracy"] for p in "ABC"])) for c in LABELS}
        placement["paper_per_class_accuracy"] = PAPER["placement_per_class_accuracy"]
    # 3. assistance
    assistance = _assistance(seed, subjects, params, fsr, show_progress) if "assistance" not in skip else None
    return {
        "seed": seed, "subjects": subjects, "repetitions": repetitions,
        "rules": rules, "skipped": sorted(skip),
        "classifier": {key: v for key, v in params.items() if key != "gain_per_v"},
        "electrical_noise_v": electrical_noise_v,
        "identification": identification,
        "rules_comparison": rules_table,
        "ablation": ablation,
        "aggregation": {"chosen": params["aggregation"], "best_by_macro_f1": best,
                        "comparison": {a: {"accuracy": v["accuracy"], "overall_accuracy": v["overall_accuracy"],
                                           "macro": v["macro"],
                                           "recall": {c: v["per_class"][c]["recall"] for c in LABELS},
                                           "precision": {c: v["per_class"][c]["precision"] for c in LABELS}}
                                       for a, v in aggregation_table.items()}},
        "calibration": {band: {"resolution_before": float(np.mean([r["before"] for r in rows])),
                               "resolution_after": float(np.mean([r["after"] for r in rows])),
                               "excitation_v_mean": float(np.mean([r["excitation_v"] for r in rows])),
                               "all_reached": all(r["reached"] for r in rows),
                               "paper": PAPER["calibration_resolution"][band]} for band, rows in nu.items()},
        "placement": placement,
        "assistance": assistance,
        "payloads": list(PAYLOADS),
        "metric_definitions": METRIC_DEFINITIONS,
    }


def _holding(trial: Any, payload: str) -> np.ndarray:
    """Windows in which the subject steadily holds ``payload`` (grip up, label rest)."""
    from ..sim.forearm import OBJECTS, REST

    kin = trial.forearm.script.evaluate(np.asarray(trial.log.t))
    mass = OBJECTS[payload].mass_kg
    return np.asarray((kin["grip"] > 0.5 * trial.forearm.subject.grip_effort(mass)) & (kin["label"] == REST)
                      & (np.abs(kin["mass_kg"] - mass) < 1e-9))


def _assistance(seed: int, subjects: int, params: dict[str, Any], fsr: dict[str, Any], show_progress: bool) -> dict[str, Any]:
    from .experiments.fmg_trials import PAYLOADS, run_trial

    rows: dict[str, dict[str, list[float]]] = {p: {"assisted_n": [], "unassisted_n": [], "level": [], "sbe_rise_v": [],
                                                   "thumb_n": [], "index_n": [], "middle_n": []} for p in PAYLOADS}
    saturated = 0
    windows = 0
    grasps_detected, grasps = 0, 0
    for i in progress(range(subjects), subjects, "assistance", enabled=show_progress):
        assisted = run_trial(seed, i, "assistance", repetitions=3, params=params, glove="assist", fsr_options=fsr)
        passive = run_trial(seed, i, "assistance", repetitions=3, params=params, glove="passive", fsr_options=fsr)
        arr = assisted.log.arrays()
        t = arr["t"]
        kin = assisted.forearm.script.evaluate(t)
        saturated += sum(1 for s in assisted.log.assist if s.saturated)
        windows += len(assisted.log.assist)
        sbe = arr["rms"][:, list(assisted.session.classifier.elbow_channels)].sum(axis=1)
        open_hand = (kin["label"] == 0) & (kin["grip"] == 0) & (kin["flexion"] < 0.05)
        for p in PAYLOADS:
            holding = _holding(assisted, p)
            if not holding.any():
                continue
            force = arr["force_n"][holding]
            rows[p]["assisted_n"].append(float(force.sum(axis=1).mean()))
            for j, d in enumerate(("thumb", "index", "middle")):
                rows[p][f"{d}_n"].append(float(force[:, j].mean()))
            rows[p]["level"].append(float(arr["level"][holding].mean()))
            rows[p]["sbe_rise_v"].append(float(sbe[holding].mean() - np.median(sbe[open_hand])))
            if passive.glove_force_n is not None:
                rows[p]["unassisted_n"].append(float(passive.glove_force_n[_holding(passive, p)].sum(axis=1).mean()))
        # Was each grasp detected (assist mode entered during the isometric rise or hold)?
        grasp_starts = [s for s, lab in zip(assisted.forearm.script.starts, assisted.forearm.script.label) if lab == 3]
        modes = np.array([s.mode == "assist" for s in assisted.log.assist])
        for s0 in grasp_starts:
            grasps += 1
            sel = (t >= s0) & (t <= s0 + 2.0)
            grasps_detected += int(modes[sel].any())
    payloads = {p: {m: float(np.mean(v)) if v else float("nan") for m, v in r.items()} for p, r in rows.items()}
    force = [payloads[p]["assisted_n"] for p in PAYLOADS]
    level = [payloads[p]["level"] for p in PAYLOADS]
    return {
        "payloads": payloads,
        "force_rises_with_payload": bool(np.all(np.diff(force) > 0)),
        "level_rises_with_payload": bool(np.all(np.diff(level) > 0)),
        "assist_adds_force": bool(all(payloads[p]["assisted_n"] > payloads[p]["unassisted_n"] for p in PAYLOADS)),
        "grasps": grasps, "grasps_detected": grasps_detected,
        "saturated_windows": saturated, "assist_windows": windows, "gain_per_v": params["gain_per_v"],
    }


def _text(r: dict[str, Any]) -> str:
    idn = r["identification"]
    lines = [f"FMG evaluation, {r['subjects']} simulated subjects, seed {r['seed']}, rules {r['rules']} "
             f"({', '.join(f'{key} {v}' for key, v in r['classifier'].items())})",
             f"task identification: accuracy {idn['accuracy']:.3f} (mean one-vs-rest, as the paper's 0.98; "
             f"multi-class {idn['overall_accuracy']:.3f}), macro P/R/F1 "
             f"{idn['macro']['precision']:.3f}/{idn['macro']['recall']:.3f}/{idn['macro']['f1']:.3f} (paper 0.97/0.97/0.97)"]
    for c, v in idn["per_class"].items():
        lines.append(f"  {c:<6} P {v['precision']:.3f}  R {v['recall']:.3f}  F1 {v['f1']:.3f}  acc {v['accuracy']:.3f}")
    for s in idn["per_subject"]:
        m = s["macro"]
        lines.append(f"  {s['subject']}: P {m['precision']:.3f} R {m['recall']:.3f} F1 {m['f1']:.3f} acc {m['accuracy']:.3f}")
    lines.append("rule sets and ablation (accuracy mean one-vs-rest, multi-class; recall rest/open/close/grasp):")
    for name, v in r["rules_comparison"].items():
        lines.append(f"  {name:<8} {v['accuracy']:.4f}  {v['overall_accuracy']:.4f}  "
                     + "/".join(f"{x:.3f}" for x in v["recall"].values()) + f"  (goal {v['target']})")
    for v in r["ablation"]:
        lines.append(f"  {v['name']:<70} {v['accuracy']:.4f}  {v['overall_accuracy']:.4f}  "
                     + "/".join(f"{x:.3f}" for x in v["recall"].values()))
    lines.append("aggregation of per-sensor comparisons (accuracy mean one-vs-rest, multi-class, macro F1):")
    for a, v in r["aggregation"]["comparison"].items():
        lines.append(f"  {a:<8} {v['accuracy']:.3f}  {v['overall_accuracy']:.3f}  {v['macro']['f1']:.3f}")
    pl = r["placement"] or {}
    lines.append("placement: skipped" if not pl else "placement accuracy (mean one-vs-rest; multi-class): " + ", ".join(
        f"{p} {pl[p]['accuracy']:.3f}; {pl[p]['overall_accuracy']:.3f}" for p in "ABC"))
    if pl:
        lines.append("  per class over placements: " + ", ".join(
            f"{c} {v:.3f} (paper {pl['paper_per_class_accuracy'][c]:.3f})"
            for c, v in pl["per_class_accuracy_over_placements"].items()))
    for band, v in r["calibration"].items():
        lines.append(f"calibration {band}: resolution {v['resolution_before']:.1f} -> {v['resolution_after']:.1f} "
                     f"(paper {v['paper']['before']} -> {v['paper']['after']}), Vin {v['excitation_v_mean']:.3f} V")
    a = r["assistance"]
    if a is None:
        lines.append("assistance: skipped")
        return "\n".join(lines)
    lines.append(f"assistance: grasps detected {a['grasps_detected']}/{a['grasps']}, force rises with payload: "
                 f"{a['force_rises_with_payload']}")
    for p, v in a["payloads"].items():
        lines.append(f"  {p}: fingertip force {v['assisted_n']:.1f} N (unassisted {v['unassisted_n']:.1f} N), "
                     f"level {v['level']:.2f}, SBe rise {v['sbe_rise_v']:.2f} V")
    return "\n".join(lines)


def _main(args: argparse.Namespace) -> int:
    result = evaluate(args.seed, args.subjects, args.repetitions, args.placement_repetitions, args.aggregation,
                      args.undecided, args.k, args.gain, args.electrical_noise_v, show_progress=not args.json,
                      rules=args.rules, skip=tuple(args.skip))
    emit(args, result, _text)
    return 0
