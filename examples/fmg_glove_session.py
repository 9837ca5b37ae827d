"""An FMG glove session: calibrate the bands, record rest, classify live, assist the grasp.

Runs on fakes by default (a simulated subject follows the cues)::

    python examples/fmg_glove_session.py --seed 3

and on real devices given by URL (cues are printed; follow them)::

    python examples/fmg_glove_session.py --fsr "fsrband+serial:///dev/ttyACM0" \
        --glove "semglove+serial:///dev/ttyUSB0" --duration 120 --save-calibration cal.json
"""

from __future__ import annotations

import argparse
import sys

import handctl
from handctl.fmg import CueTiming, FMGSession, calibration_cues
from handctl.fmg.classifier import LABELS


def simulated_devices(seed: int, timing: CueTiming) -> tuple[handctl.FSRBand, handctl.Hand, float]:
    """sim://fsr and sim://hand/glove on a simulated subject who follows the session's cues."""
    from handctl.sim import SimWorld
    from handctl.sim.forearm import OBJECTS, Forearm, ForearmSubject, TaskScript, attach

    world = SimWorld(seed=seed)
    subject = ForearmSubject.draw(world.rng("subject"))
    script = TaskScript()
    for _, posture, duration in calibration_cues(timing):  # the subject obeys every cue
        script.cue(posture, duration, subject, tone=1.0 if posture == "rest" else 1.4)
    script.cue("open", 1.5, subject)
    script.open_close_trials(2, subject, world.rng("script"))
    script.grasp_trials(OBJECTS["2.3kg"], 2, subject, world.rng("script"))
    attach(world, Forearm(subject, script, world.rng("donning")))  # every fake and emulator reads it
    fsr = handctl.open_fsr("sim://fsr", world=world)
    glove = handctl.open_hand("sim://hand/glove", world=world)
    return fsr, glove, script.end_s - 0.2 - world.now()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fsr", help="FSR band URL (default: simulated)")
    parser.add_argument("--glove", help="assist-force hand URL (default: simulated when --fsr is not given)")
    parser.add_argument("--duration", type=float, help="live classification time, s")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--gain", type=float, default=0.1, help="assistance gain K, level per V of net SBe RMS")
    parser.add_argument("--save-calibration", help="write the calibration JSON here")
    args = parser.parse_args(argv)

    timing = CueTiming()
    if args.fsr is None:
        fsr, glove, live_s = simulated_devices(args.seed, timing)
        cue = None
    else:
        fsr = handctl.open_fsr(args.fsr)
        glove = handctl.open_hand(args.glove) if args.glove else None
        live_s = 60.0

        def cue(posture: str, duration: float) -> None:
            print(f">>> {posture.upper()} hand for {duration:.1f} s", flush=True)
    live_s = args.duration or live_s

    with fsr:
        try:
            session = FMGSession(fsr, glove, timing=timing, cue=cue, gain_per_v=args.gain)
            cal = session.calibrate()
            if glove is not None:
                glove.enable()  # only now: nothing refreshes the glove's watchdog during calibration
            for band, res in cal.results.items():
                print(f"{band}: Vin {res.excitation_v:.3f} V, resolution {res.resolution_before:.1f} -> "
                      f"{res.resolution_after:.1f}")
            if args.save_calibration:
                cal.save(args.save_calibration)

            def show(t: float, label: int) -> None:
                if label != 0:  # print motions only
                    print(f"{t:8.2f} s  {LABELS[label]}")

            log = session.run(live_s, on_window=show)
        finally:
            if glove is not None:
                glove.close()
    if log.assist:
        peak = max((a.commanded or 0.0) for a in log.assist)
        print(f"peak assistance level {peak:.2f}; {sum(a.saturated for a in log.assist)} saturated windows")
    return 0


if __name__ == "__main__":
    sys.exit(main())
