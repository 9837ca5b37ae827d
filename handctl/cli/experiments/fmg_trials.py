"""The SEM Glove paper's three experiments on simulated subjects (used by ``handctl fmg evaluate``).

Each trial builds a fresh :class:`~handctl.sim.SimWorld`, straps a seeded subject's forearm
into ``sim://fsr`` (and, for assistance, puts on ``sim://hand/glove``), runs the real
:class:`~handctl.fmg.session.FMGSession` through the device interfaces (cued calibration,
5 s rest, live classification) and scores the decisions against the simulator's ground
truth. A window's truth is the task at the midpoint of the interval its slope spans
(``window_s + step_s) / 2`` = 125 ms before the window's end): the slope compares the RMS
of the two windows centred 75 ms and 175 ms before it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import ConfigError
from ...fmg.classifier import LABELS, ThresholdClassifier, onset_lookback
from ...fmg.metrics import scores
from ...fmg.session import CueTiming, FMGSession, SessionLog, calibration_cues
from ...sim import SimWorld
from ...sim.fakes.fsr import SimFSRBand
from ...sim.fakes.glove import SimSEMGlove
from ...sim.forearm import OBJECTS, Forearm, ForearmSubject, TaskScript, attach

__all__ = ["TrialResult", "subject_of", "follow_cues", "run_trial", "rescore", "PAYLOADS"]

PAYLOADS = ("1.2kg", "2.3kg", "3.4kg")
#: samples per ``sim://fsr`` block in a trial's live run: the feature block g = gcd(window,
#: step) (50 at the paper's 150/100 ms and 1 kHz), the most that still ends a block on every
#: window's last sample
LIVE_BLOCK_SAMPLES = 50


@dataclass
class TrialResult:
    """One session: its log, truth per window, forearm and calibration summary."""

    log: SessionLog
    truth: np.ndarray
    forearm: Forearm
    session: FMGSession
    glove_force_n: np.ndarray | None = None


def subject_of(seed: int, index: int) -> ForearmSubject:
    """Subject ``index`` of the cohort of ``seed`` (the same person in every experiment)."""
    return ForearmSubject.draw(SimWorld(seed=seed).rng(f"fmg/subject/{index}"), name=f"S{index + 1}")


def follow_cues(script: TaskScript, cues: list[tuple[str, str, float]], subject: ForearmSubject) -> TaskScript:
    """Append what a subject does for each calibration cue ``(step, posture, duration_s)``.

    The calibration postures are held with the arm lifted (tone 1.4) except the paper's
    rest, relaxed on the table (tone 1.0); ``"rest_lifted"`` is the open hand held still
    with the arm lifted, the posture the tasks start from.
    """
    for _, posture, duration in cues:
        if posture == "rest_lifted":
            script.cue("open", duration, subject, tone=1.4)
        else:
            script.cue(posture, duration, subject, tone=1.0 if posture == "rest" else 1.4)
    return script


def _script(subject: ForearmSubject, timing: CueTiming, rng: np.random.Generator, experiment: str,
            repetitions: int, rest_posture: str = "table") -> TaskScript:
    script = follow_cues(TaskScript(start_s=0.0), calibration_cues(timing, rest_posture), subject)  # type: ignore[arg-type]
    script.cue("open", 1.5, subject)  # lift the hand, open (section 4.1)
    if experiment == "identification":
        script.open_close_trials(repetitions, subject, rng)
        for name in ("A", "B", "C"):
            script.grasp_trials(OBJECTS[name], repetitions, subject, rng)
    elif experiment == "placement":
        script.open_close_trials(repetitions, subject, rng)
        script.grasp_trials(OBJECTS["C"], repetitions, subject, rng)
    elif experiment == "assistance":
        for name in PAYLOADS:  # three grasps per payload, ~20 s each (section 4.3)
            script.grasp_trials(OBJECTS[name], repetitions, subject, rng, hold_s=(3.0, 4.0))
    else:
        raise ConfigError(f"unknown experiment {experiment!r}")
    return script


def run_trial(seed: int, index: int, experiment: str, *, placement: str = "A", repetitions: int = 6,
              params: dict[str, Any] | None = None, glove: str | None = None,
              fsr_options: dict[str, Any] | None = None) -> TrialResult:
    """Run one simulated session.

    :param glove: ``"assist"`` drives ``sim://hand/glove`` from the session; ``"passive"`` wears
        it unassisted (the control condition); ``None`` no glove.
    :param fsr_options: extra ``sim://fsr`` options (e.g. ``electrical_noise_v``).
    """
    params = dict(params or {})
    timing = CueTiming()
    subject = subject_of(seed, index)
    world = SimWorld(seed=seed)
    tag = f"fmg/{index}/{experiment}/{placement}"
    script = _script(subject, timing, world.rng(tag + "/script"), experiment, repetitions,
                     str(params.get("rest_posture", "table")))
    forearm = attach(world, Forearm(subject, script, world.rng(tag + "/donning"), placement=placement))
    # Calibration reads one-sample blocks: it stops, records and steps Vin at single samples,
    # as it did before FSR frames were blocks, so its figures are unchanged. The live run then
    # reads LIVE_BLOCK_SAMPLES at a time: its windows end on block ends, so every decision (and
    # every glove command and read) happens at the device time it did sample by sample.
    # (fsr_options' block_samples, if given, is used throughout instead.)
    options = dict(fsr_options or {})
    live_block = options.get("block_samples", LIVE_BLOCK_SAMPLES)
    fsr = SimFSRBand(world=world, seed=index, **{"block_samples": 1, **options})
    hand = SimSEMGlove(world=world, seed=index) if glove else None
    forces: list[np.ndarray] = []
    with fsr:
        if hand is not None:
            hand.open()
        session = FMGSession(fsr, hand if glove == "assist" else None, timing=timing, **params)
        session.calibrate()
        if hand is not None:
            hand.enable()
        fsr.set_block_samples(int(live_block))
        on_window = None
        if glove == "passive" and hand is not None:
            glove_hand = hand

            def on_window(t: float, label: int) -> None:
                glove_hand.heartbeat()
                state = glove_hand.read()
                forces.append(np.asarray(state.force_n))
        log = session.run(script.end_s - world.now() - 0.2, on_window=on_window)
        if hand is not None:
            hand.close()
    t = np.asarray(log.t)
    spec = session.spec
    truth = forearm.labels(t - (spec.window_s + spec.step_s) / 2)
    return TrialResult(log, truth, forearm, session, np.asarray(forces) if forces else None)


def rescore(trial: TrialResult, aggregation: str | None = None, undecided: str | None = None, k: float | None = None,
            *, params: dict[str, Any] | None = None, truth: np.ndarray | None = None) -> dict[str, Any]:
    """Classify a trial's logged slopes again with other parameters (same thresholds' data).

    :param params: classifier parameters to override (e.g. ``stay_fraction``); the named
        arguments override them in turn. Protocol keys (``rest_posture``) are ignored: the
        thresholds are the trial's own. ``lookback_windows`` n applies
        :func:`~handctl.fmg.classifier.onset_lookback` to the decisions (an offline
        relabelling that would delay a live decision by n windows); with ``lookback_gain`` g a
        window is relabelled only where the motion's rule holds on it at gain ``g k``.
    :param truth: other truth labels per window (default the trial's).
    """
    live = trial.session.classifier
    over = {key: v for key, v in (params or {}).items() if key in live.get_params()}
    for key, v in (("aggregation", aggregation), ("undecided", undecided), ("k", k)):
        if v is not None:
            over[key] = v
    clf = ThresholdClassifier(**{**live.get_params(), **over})  # type: ignore[arg-type]
    clf.xi_max_, clf.xi_min_ = live.xi_max_, live.xi_min_
    slopes = np.asarray(trial.log.slope)
    predicted = clf.predict(slopes)
    lookback = int((params or {}).get("lookback_windows", 0))
    if lookback:
        gain = (params or {}).get("lookback_gain")
        confirm = None if gain is None else clf.rules(slopes, gain=float(gain) * float(clf.k))
        predicted = onset_lookback(predicted, lookback, confirm)
    return scores(trial.truth if truth is None else truth, predicted, LABELS)
