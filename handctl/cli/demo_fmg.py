"""``handctl demo fmg``: a whole FMG glove session (calibrate, rest, classify live, assist).

On fakes by default: a seeded simulated subject wears ``sim://fsr`` and ``sim://hand/glove``,
follows the session's cues, then opens and closes the hand and grasps the three payloads;
the summary compares the live decisions with the simulator's truth. With ``--fsr URL``
(and optionally ``--glove URL``) the same session runs on real devices: cues are printed
on stderr and there is no ground truth.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from .common import add_common, emit, positive_float, progress_counter

__all__ = ["register", "run_demo"]


def register(demos: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = demos.add_parser("fmg", help="FMG bands classify hand motion and drive a glove's grasp assistance")
    add_common(p)
    p.add_argument("--fsr", default=None, help="FSR band URL (default: sim://fsr on a simulated forearm)")
    p.add_argument("--glove", default=None, help="assist-force hand URL (default: sim://hand/glove; 'none' for no glove)")
    p.add_argument("--duration", type=positive_float, default=None, help="live seconds (default: the simulated task script)")
    p.add_argument("--gain", type=float, default=0.1, help="assistance gain K, level per V of net SBe RMS")
    p.add_argument("--rules", choices=("paper", "improved"), default="improved",
                   help="rule set (handctl.fmg.session.RULE_SETS; docs/fmg.md), default improved")
    p.set_defaults(func=_main)


def _summary(session: Any, log: Any, truth: np.ndarray | None) -> dict[str, Any]:
    from ..fmg.classifier import LABELS
    from ..fmg.metrics import scores

    cal = session.calibration
    arr = log.arrays()
    out: dict[str, Any] = {
        "calibration": {b: {"excitation_v": r.excitation_v, "reached": r.reached, "sensors_at_target": r.sensors_at_target,
                            "resolution_before": r.resolution_before, "resolution_after": r.resolution_after}
                        for b, r in cal.results.items()},
        "rest_windows": session.classifier.n_rest_windows_,
        "windows": int(arr["t"].size),
        "decisions": {name: int(np.sum(arr["label"] == i)) for i, name in enumerate(LABELS)},
    }
    if truth is not None:
        s = scores(truth, arr["label"], LABELS)
        from .fmg import METRIC_DEFINITIONS

        out["identification"] = {"accuracy": s["accuracy"], "overall_accuracy": s["overall_accuracy"],
                                 "metric_definitions": {k: METRIC_DEFINITIONS[k] for k in ("accuracy", "overall_accuracy")},
                                 "per_class": {c: {m: s["per_class"][c][m] for m in ("precision", "recall", "f1", "accuracy")}
                                               for c in LABELS}}
    if log.assist:
        modes = [a.mode for a in log.assist]
        out["assistance"] = {
            "episodes": int(sum(1 for a, b in zip(["classify", *modes], modes) if a == "classify" and b == "assist")),
            "assist_windows": int(sum(m == "assist" for m in modes)),
            "saturated_windows": int(sum(a.saturated for a in log.assist)),
            "peak_level": float(np.nanmax(arr["level"])) if "level" in arr else None,
            "peak_fingertip_force_n": [float(x) for x in np.nanmax(arr["force_n"], axis=0)] if "force_n" in arr else None,
        }
    return out


def _read_bigger_blocks(fsr: Any, block: int) -> None:
    """On ``sim://fsr``, read the live run in blocks of the feature block ``block`` (50) when its
    blocks divide it: every window still ends on a block's last sample, so each decision and
    glove command happens at the device time it did with the smaller blocks; only fewer reads."""
    from ..sim.fakes.fsr import SimFSRBand

    if isinstance(fsr, SimFSRBand) and block % fsr.block_samples == 0:
        fsr.set_block_samples(block)


def run_demo(seed: int, fsr_url: str | None = None, glove_url: str | None = None, duration_s: float | None = None,
             gain: float = 0.1, rules: str = "improved", show_progress: bool = False) -> dict[str, Any]:
    """Run the session; returns the JSON-ready summary (a progress bar over the live run on a terminal)."""
    import handctl

    from ..fmg.session import RULE_SETS, CueTiming, FMGSession, calibration_cues

    timing = CueTiming()
    params: dict[str, Any] = dict(RULE_SETS[rules])
    result: dict[str, Any] = {"demo": "fmg", "seed": seed, "rules": rules}
    if fsr_url is None or fsr_url.startswith("sim://"):
        from ..sim import SimWorld
        from ..sim.forearm import OBJECTS, Forearm, ForearmSubject, TaskScript, attach
        from .experiments.fmg_trials import follow_cues

        world = SimWorld(seed=seed)
        subject = ForearmSubject.draw(world.rng("demo/subject"), name="S1")
        rng = world.rng("demo/script")
        script = TaskScript()
        follow_cues(script, calibration_cues(timing, params["rest_posture"]), subject)
        script.cue("open", 1.5, subject)
        script.open_close_trials(3, subject, rng)
        for name in ("1.2kg", "2.3kg", "3.4kg"):
            script.grasp_trials(OBJECTS[name], 2, subject, rng)
        forearm = attach(world, Forearm(subject, script, world.rng("demo/donning")))
        fsr = handctl.open_fsr(fsr_url or "sim://fsr", world=world)
        glove = None if glove_url == "none" else handctl.open_hand(glove_url or "sim://hand/glove", world=world)
        live_s = script.end_s - world.now() - 0.2 if duration_s is None else duration_s
        result["subject"] = {"speed": subject.speed, "tightness": subject.tightness}
    else:
        forearm = None
        fsr = handctl.open_fsr(fsr_url)
        glove = None if glove_url in (None, "none") else handctl.open_hand(glove_url)
        live_s = 60.0 if duration_s is None else duration_s

    def cue(posture: str, d: float) -> None:
        if forearm is None:
            what = "lift the arm, hold the hand open and still" if posture == "rest_lifted" else f"{posture} hand"
            print(f"cue: {what} for {d:.1f} s", file=sys.stderr, flush=True)

    try:
        session = FMGSession(fsr, glove, timing=timing, cue=cue, gain_per_v=gain, **params)
        session.calibrate()
        if glove is not None:
            glove.enable()  # only now: nothing refreshes a glove's watchdog during calibration
        _read_bigger_blocks(fsr, session.spec.block)
        windows = max(1, int(live_s / session.spec.step_s))
        with progress_counter(windows, "classifying", enabled=show_progress) as tick:
            done = {"n": 0}

            def on_window(t: float, label: int) -> None:
                tick(min(done["n"], windows - 1))
                done["n"] += 1

            log = session.run(live_s, on_window=on_window)
        # the session's reads took the faults of the run; the last read has the rest
        faults = [f.kind.value for f in (*log.faults, *glove.read().faults)] if glove is not None else []
    finally:
        if glove is not None:
            glove.close()
        fsr.close()
    truth = None
    if forearm is not None:
        t = np.asarray(log.t)
        truth = forearm.labels(t - (session.spec.window_s + session.spec.step_s) / 2)
    result.update(_summary(session, log, truth))
    result["glove_faults"] = faults
    result["live_s"] = live_s
    return result


def _text(r: dict[str, Any]) -> str:
    lines = [f"FMG glove session, seed {r['seed']}: {r['windows']} windows classified after {r['rest_windows']} rest windows"]
    for b, c in r["calibration"].items():
        lines.append(f"  {b}: Vin {c['excitation_v']:.3f} V ({c['sensors_at_target']} sensors at target), "
                     f"resolution {c['resolution_before']:.1f} -> {c['resolution_after']:.1f}")
    lines.append("  decisions: " + ", ".join(f"{k} {v}" for k, v in r["decisions"].items()))
    if "identification" in r:
        i = r["identification"]
        lines.append(f"  against the simulator's truth: accuracy {i['accuracy']:.3f} (mean one-vs-rest), "
                     f"multi-class {i['overall_accuracy']:.3f}")
    if "assistance" in r:
        a = r["assistance"]
        lines.append(f"  assistance: {a['episodes']} episodes, peak level {a['peak_level']:.2f}, "
                     f"peak fingertip force {a['peak_fingertip_force_n']} N")
    return "\n".join(lines)


def _main(args: argparse.Namespace) -> int:
    emit(args, run_demo(args.seed, args.fsr, args.glove, args.duration, args.gain, args.rules,
                        show_progress=not args.json), _text)
    return 0
