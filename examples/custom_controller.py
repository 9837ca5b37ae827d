#!/usr/bin/env python3
"""Write your own grasp controller against handctl's interfaces.

The controller below is ordinary user code: it only uses the ``Hand`` and ``EMGChannel``
interfaces, so the same file drives the fakes (the default) or real hardware:

    python examples/custom_controller.py                                 # fakes
    python examples/custom_controller.py --hand robolimb+can://pcan/PCAN_USBBUS1 --emg lsl://MyEMG

Its policy: a proportional "hold to close" grip. While the EMG envelope is above the
threshold, the hand keeps closing at a speed proportional to how far above it is; below
it, the digits hold where they are. A stalled digit (an object in the hand) is not driven
further: every Hand stops a digit that stalls and latches the stall (``state.latched``,
see ``Hand.clear_faults``), so the controller reads the latch, not the status byte, which
on a real hand says STALLED for one feedback frame and then STOPPED. At the end the hand is
opened again to release the object. It runs unchanged on ``sim://hand`` and ``sim://robolimb``
(the real Robo-Limb driver on its firmware emulator).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

import handctl
from handctl.errors import SafetyFaultError
from handctl.triggers import EnvelopeDetector
from handctl.types import DigitMotion


class ProportionalGrip:
    """Close at a speed proportional to the EMG envelope above ``threshold_v``."""

    def __init__(self, hand: handctl.Hand, emg: handctl.EMGChannel, threshold_v: float, full_scale_v: float) -> None:
        self.hand, self.emg = hand, emg
        self.threshold_v, self.full_scale_v = threshold_v, full_scale_v
        self.envelope = EnvelopeDetector(emg.info.sample_rate_hz or 1000.0, cutoff_hz=3.0)
        self.v_min, self.v_max = hand.info.limit("velocity")
        self.closing = False
        self.log: list[dict[str, float | str]] = []

    def step(self) -> float:
        """Process one EMG chunk; returns its duration, s."""
        chunk = self.emg.read(timeout=1.0)
        level = float(self.envelope.process(chunk)[-1, 0])
        state = self.hand.read()
        t = chunk.timestamp + chunk.duration_s
        if level > self.threshold_v:
            drive = min(1.0, (level - self.threshold_v) / (self.full_scale_v - self.threshold_v))
            velocity = self.v_min + drive * (self.v_max - self.v_min)
            for digit in state.digits:
                if digit == "rotator" or state.stalled(digit, DigitMotion.CLOSE):
                    continue  # never push a digit further into an object it already holds
                try:
                    self.hand.move_digit(digit, DigitMotion.CLOSE, velocity)
                except SafetyFaultError:
                    continue  # it stalled since the read (a real hand's feedback arrives meanwhile)
            if not self.closing:
                self.log.append({"t_s": round(t, 3), "event": "close", "envelope_uv": round(level * 1e6, 2)})
            self.closing = True
        else:
            if self.closing:
                self.hand.stop()
                self.log.append({"t_s": round(t, 3), "event": "hold", "envelope_uv": round(level * 1e6, 2)})
            self.closing = False
            self.hand.heartbeat()
        return chunk.duration_s


def release(hand: handctl.Hand, emg: handctl.EMGChannel, timeout_s: float = 3.0) -> handctl.HandState:
    """Open the hand and wait until the digits are open (leaving the ``with`` block right
    after ``open_all()`` would disable the hand, which stops the digits before they open).

    Waiting reads the EMG, so time passes on fakes exactly as it does on hardware.
    """
    hand.open_all()
    waited = 0.0
    state = hand.read()
    while waited < timeout_s:
        state = hand.read()
        # each digit stops at its open end stop and latches that stall: then it is open
        if all(state.stalled(d, DigitMotion.OPEN) for d in state.digits if d != "rotator"):
            break
        waited += emg.read(timeout=1.0).duration_s
        hand.heartbeat()  # still in control: keep the watchdog from stopping the release
    return state


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hand", default="sim://hand", help="Hand URL (default: the fake hand)")
    parser.add_argument("--emg", default="sim://emg", help="EMGChannel URL (default: the fake EMG)")
    parser.add_argument("--seconds", type=float, default=10.0, help="how long to run")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulated world (fakes only)")
    args = parser.parse_args(argv)

    kwargs = {}
    if args.hand.startswith("sim://") or args.emg.startswith("sim://"):
        from handctl.sim import SimWorld  # fakes share one world: what the hand does, they see

        kwargs["world"] = SimWorld(seed=args.seed)
    with handctl.open_hand(args.hand, **(kwargs if args.hand.startswith("sim://") else {})) as hand, \
            handctl.open_emg(args.emg, **(kwargs if args.emg.startswith("sim://") else {})) as emg:
        # Calibrate the threshold from one second of rest.
        rest = EnvelopeDetector(emg.info.sample_rate_hz or 1000.0, cutoff_hz=3.0)
        samples, collected = [], 0.0
        while collected < 0.9:
            chunk = emg.read(timeout=1.0)
            samples.append(rest.process(chunk)[:, 0])
            collected += chunk.duration_s
        rest_v = float(np.mean(np.concatenate(samples)[200:]))
        hand.enable()
        grip = ProportionalGrip(hand, emg, threshold_v=8 * rest_v, full_scale_v=80 * rest_v)
        processed = 0.0
        while processed < args.seconds:
            processed += grip.step()
        final = hand.read()
        released = release(hand, emg)
    json.dump({"events": grip.log, "final_closure": [round(float(c), 3) for c in final.closure],
               "released_closure": [round(float(c), 3) for c in released.closure]}, sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
