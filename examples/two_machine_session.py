"""A grasp session split across two machines over Lab Streaming Layer.

The *sensor* machine publishes its FSR bands, EMG and the session's cues; the *hand*
machine subscribes, runs the FMG motion classifier on the mirrored bands and drives the
SEM Glove it is wired to. Run both halves on one machine (two processes)::

    python examples/two_machine_session.py --seconds 20

or each on its own machine (same stream names; pin the source ids the publisher prints)::

    python examples/two_machine_session.py publish            # sensor machine
    python examples/two_machine_session.py control            # hand machine

Here the sensor machine simulates a subject wearing the bands (``sim://fsr`` and
``sim://emg`` on one world), calibrates the bands' excitation locally (Vin is set where
the bands are wired), then plays the cued trials in real time (``--speed`` faster). The
hand machine records the first seconds of rest to fit the classifier's thresholds
(Eq. 4-6 of the SEM Glove paper), classifies every 100 ms window, drives
``sim://hand/glove`` through the grasp assistant, and scores its decisions against the
cue markers the publisher sent.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from collections import Counter
from typing import Any

import numpy as np

import handctl
from handctl.errors import DeviceError, DeviceTimeoutError

FSR, EMG, CUES = "{prefix}-fsr", "{prefix}-emg", "{prefix}-cues"
REST_S = 4.0  # the live part starts with this much rest; the hand machine fits its thresholds on it


def publish(prefix: str, seed: int, speed: float, wait_s: float) -> dict[str, Any]:
    """The sensor machine: simulate, calibrate Vin, publish until the trials end."""
    import time

    tick = time.monotonic()
    from handctl.drivers.lsl import MarkerOutlet, Outlet
    from handctl.drivers.lsl.publish import publish_many
    from handctl.fmg import CueTiming, FMGSession, calibration_cues
    from handctl.fmg.classifier import LABELS
    from handctl.sim import SimWorld
    from handctl.sim.forearm import OBJECTS, Forearm, ForearmSubject, TaskScript, attach

    world = SimWorld(seed=seed)
    subject = ForearmSubject.draw(world.rng("subject"))
    script = TaskScript()
    timing = CueTiming()
    for _, posture, duration in calibration_cues(timing):
        script.cue(posture, duration, subject, tone=1.0 if posture == "rest" else 1.4)
    live_from = len(script.starts)
    script.cue("rest", REST_S, subject, tone=1.0)
    script.open_close_trials(1, subject, world.rng("script"))
    script.grasp_trials(OBJECTS["2.3kg"], 1, subject, world.rng("script"))
    attach(world, Forearm(subject, script, world.rng("donning")))
    with handctl.open_fsr("sim://fsr", world=world) as fsr:
        FMGSession(fsr, None, timing=timing).calibrate()  # Vin of each band, on the sensor machine
        emg = handctl.open_emg("sim://emg", world=world)  # opened now: it streams from the live part on
        print(f"calibrated in {time.monotonic() - tick:.1f} s", file=sys.stderr, flush=True)
        segments = [(script.starts[i], LABELS[script.label[i]]) for i in range(live_from, len(script.starts))]
        with Outlet(fsr, name=FSR.format(prefix=prefix)) as fsr_out, \
                Outlet(emg, name=EMG.format(prefix=prefix)) as emg_out, \
                MarkerOutlet(CUES.format(prefix=prefix), clock=world.clock) as cues:
            print(json.dumps({"fsr_source_id": fsr_out.source_id, "emg_source_id": emg_out.source_id}), file=sys.stderr,
                  flush=True)
            for out in (fsr_out, emg_out, cues):
                if not out.wait_for_consumers(wait_s):
                    raise DeviceError(f"no subscriber for {out.name!r} within {wait_s:g} s")
            pending = list(segments)

            def on_frame(_: int, frame: Any) -> None:
                while pending and pending[0][0] <= frame.timestamp:
                    t, label = pending.pop(0)
                    cues.mark("cue", label=label, at=t)

            start = world.now()
            cues.mark("session_start", session=prefix, at=start)
            results = publish_many([(fsr, fsr_out), (emg, emg_out)], seconds=script.end_s - start, speed=speed,
                                   on_frame=on_frame)
            cues.mark("session_end", session=prefix)
        emg.close()
    return {"fsr_samples": results[0].samples, "emg_samples": results[1].samples,
            "device_s": round(results[0].device_s, 3)}


def _cue_inlet(name: str) -> Any:
    import pylsl

    found = [i for i in pylsl.resolve_byprop("name", name, timeout=5.0) if i.type() == "Markers"]
    if len(found) != 1:
        raise DeviceError(f"expected one marker stream named {name!r}, found {len(found)}")
    inlet = pylsl.StreamInlet(found[0], max_buflen=360)
    inlet.open_stream(timeout=5.0)
    return inlet


def _wait_for(opener: Any, attempts: int = 60) -> Any:
    """Open an inlet, retrying while its publisher is not up yet (about a second per try)."""
    from handctl.errors import DeviceNotFoundError

    for attempt in range(attempts):
        try:
            return opener()
        except DeviceNotFoundError:
            if attempt == attempts - 1:
                raise
    raise AssertionError("unreachable")


def control(prefix: str, seed: int, seconds: float) -> dict[str, Any]:
    """The hand machine: subscribe, fit rest thresholds, classify, assist, score."""
    from handctl.drivers.lsl import parse_marker
    from handctl.fmg import FeatureStream, GraspAssistant, ThresholdClassifier, WindowSpec
    from handctl.fmg.classifier import LABELS, REST
    from handctl.sim import SimWorld

    fsr = _wait_for(lambda: handctl.open_fsr(f"lsl+fsr://{FSR.format(prefix=prefix)}?max_buffer_s=60"))
    emg = _wait_for(lambda: handctl.open_emg(f"lsl://{EMG.format(prefix=prefix)}?max_buffer_s=60"))
    cues = _cue_inlet(CUES.format(prefix=prefix))
    cue_tc = float(cues.time_correction(timeout=5.0))  # while the publisher is surely there
    marks: list[tuple[float, dict[str, Any]]] = []

    def pull_cues() -> None:
        texts, times = cues.pull_chunk(timeout=0.0, max_samples=10_000)
        marks.extend((float(t) + cue_tc, parse_marker(x[0])) for x, t in zip(texts, times))
    glove_world = SimWorld(seed=seed)
    glove = handctl.open_hand("sim://hand/glove", world=glove_world)
    info = fsr.info
    spec = WindowSpec(sample_rate_hz=float(info.sample_rate_hz or 1000.0))
    bands, band_of = list(info.extra["bands"]), [int(b) for b in info.extra["band_of_channel"]]
    classifier = ThresholdClassifier.for_bands(band_of, bands)
    elbow = [i for i, b in enumerate(band_of) if bands[b] == "SBe"]
    emg_samples = 0
    try:
        first = fsr.read(timeout=30.0)  # the publisher starts once every stream has a subscriber
        t0, newest, n_samples = first.timestamp, first.last_timestamp, first.n_samples
        rows = [first.voltage_v]  # FSR frames are blocks: every sample received since the last read
        while newest - t0 < REST_S - 0.5:  # rest: the thresholds' data
            f = fsr.read(timeout=2.0)
            rows.append(f.voltage_v)
            newest, n_samples = f.last_timestamp, n_samples + f.n_samples
        classifier.fit(FeatureStream(len(band_of), spec).push(np.vstack(rows)).slope)
        glove.enable()
        assistant = GraspAssistant(glove, elbow_channels=elbow)
        stream = FeatureStream(len(band_of), spec)
        decided: list[tuple[float, int]] = []
        previous, peak = REST, 0.0
        while newest - t0 < seconds:
            try:
                f = fsr.read(timeout=2.0)
            except (DeviceError, DeviceTimeoutError):
                break  # the publisher finished (or went away): every delivered frame was read
            newest, n_samples = f.last_timestamp, n_samples + f.n_samples
            base = stream.samples_seen
            feats = stream.push(f.voltage_v)
            block_t = f.sample_times()
            for j in range(len(feats)):
                t = float(block_t[int(feats.end_sample[j]) - 1 - base])
                label = int(classifier.predict(feats.slope[j], previous=previous)[0])
                previous = label
                decided.append((t, label))
                glove_world.clock.advance_to(max(glove_world.now(), t - t0))
                step = assistant.update(feats.rms[j], label, glove_world.now())
                peak = max(peak, step.commanded or 0.0)
            pull_cues()
            while True:  # keep the EMG inlet drained; its samples are counted
                try:
                    emg_samples += emg.read(timeout=0.0).n_samples
                except DeviceTimeoutError:
                    break
        glove.set_assist_level(0.0)
        while True:  # what the EMG inlet still holds
            try:
                emg_samples += emg.read(timeout=0.0).n_samples
            except (DeviceError, DeviceTimeoutError):
                break
    finally:
        glove.close()
        fsr.close()
        emg.close()
    pull_cues()
    cues.close_stream()
    truth = sorted((t, m["label"]) for t, m in marks if m["event"] == "cue")
    scored = [(label, _label_at(truth, t)) for t, label in decided]
    scored = [(LABELS[p], want) for p, want in scored if want is not None]
    correct = sum(p == want for p, want in scored)
    return {"fsr_samples": n_samples, "emg_samples": emg_samples, "windows": len(decided),
            "labels": dict(sorted(Counter(LABELS[x] for _, x in decided).items())),
            "cues": len(truth), "accuracy": round(correct / len(scored), 3) if scored else None,
            "peak_assist_level": round(peak, 3), "fsr_source_id": info.extra["source_id"]}


def _label_at(truth: list[tuple[float, str]], t: float) -> str | None:
    """The cue in force at ``t``. Marker times are mapped by ``time_correction()`` onto this
    machine's LSL clock, which is the wall clock the FSR mirror stamps frames with."""
    current = None
    for when, label in truth:
        if when > t:
            break
        current = label
    return current


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("role", nargs="?", choices=("both", "publish", "control"), default="both")
    parser.add_argument("--prefix", default="handctl-demo", help="stream name prefix (default handctl-demo)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--speed", type=float, default=1.0, help="play the simulated subject this much faster")
    parser.add_argument("--seconds", type=float, default=60.0, help="longest live time on the hand machine, s")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    if args.role == "publish":
        result = publish(args.prefix, args.seed, args.speed, wait_s=60.0)
    elif args.role == "control":
        result = control(args.prefix, args.seed, args.seconds)
    else:
        child = subprocess.Popen([sys.executable, __file__, "publish", "--prefix", args.prefix, "--seed",
                                  str(args.seed), "--speed", str(args.speed), "--json"],
                                 stdout=subprocess.PIPE, env=os.environ.copy(), text=True)
        try:
            result = {"control": control(args.prefix, args.seed, args.seconds)}
            out, _ = child.communicate(timeout=120)
            result["publish"] = json.loads(out) if out.strip() else None
        finally:
            if child.poll() is None:
                child.kill()
                child.wait()
        if child.returncode != 0:
            print(f"publisher exited with {child.returncode}", file=sys.stderr)
            return 1
    if args.json:
        print(json.dumps(result, sort_keys=True))
    else:
        for key, value in result.items():
            print(f"{key}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
