#!/usr/bin/env python3
"""Grasp with one EMG site: the band-power cursor, four targets and the seven-stage pipeline.

The controller (:class:`CursorGraspController`) is ordinary user code written only
against the ``EMGChannel`` and ``Hand`` interfaces and :mod:`handctl.cursor`, so the same
class runs on the fakes (the default) or on real devices:

    python examples/cursor_grasp.py                                       # fakes, simulated person
    python examples/cursor_grasp.py --emg emg+serial:///dev/ttyACM0 --hand robolimb+can://pcan/PCAN_USBBUS1

Steps: calibrate the two band gains (hold a comfortable contraction for band 1, then band
2), then steer the cursor: each activated input drives the pipeline; once a grasp is
confirmed its grip runs on the hand. On the fakes a simulated person (from
``handctl.cli.experiments``, simulation only) follows the cues and sends the inputs for a
pre-planned grasp: 1 (recognise), 1 (accept), 2 (this object), 2 (this grasp),
1 (no refinement), 2 (execute).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from typing import Any

import numpy as np

import handctl
from handctl.cursor.calibration import calibrate_gains
from handctl.cursor.controller import CursorController
from handctl.cursor.grasps import SceneObject, TableScene
from handctl.cursor.pipeline import GraspPipeline, Stage
from handctl.cursor.selectors import FourTargetSelector
from handctl.grips import GripExecutor, load_library

SCENE = TableScene(objects=(SceneObject("bottle", 0.0, 0.08, 0.05, 0.22), SceneObject("mug", 0.2, 0.0, 0.045, 0.1)))


class CursorGraspController:
    """Calibrate, select with the cursor, and execute the confirmed grip.

    :param emg: any EMGChannel (one site on channel 0). :param hand: any velocity-mode Hand.
    :param clock: the devices' clock. :param cue: called with a cue text (prompt the user).
    """

    def __init__(self, emg: handctl.EMGChannel, hand: handctl.Hand, clock: Any, cue: Callable[[str], None]) -> None:
        self.emg, self.hand, self.clock, self.cue = emg, hand, clock, cue
        self.pipeline = GraspPipeline(SCENE)
        self.log: list[dict[str, Any]] = []

    def _hold(self, seconds: float) -> np.ndarray:
        chunks, end = [], self.clock.now() + seconds
        while self.clock.now() < end:
            chunks.append(self.emg.read(timeout=1.0).samples_v[:, 0])
        return np.concatenate(chunks)

    def calibrate(self, hold_s: float = 5.0) -> CursorController:
        self.cue("band 1: hold a comfortable contraction")
        b1 = self._hold(hold_s)
        self.cue("relax")
        self._hold(2.0)
        self.cue("band 2: hold a comfortable contraction")
        b2 = self._hold(hold_s)
        self.cue("relax")
        gains = calibrate_gains(b1, b2, settle_s=1.5)
        return CursorController(self.emg, gains, self.clock, selector=FourTargetSelector())

    def run(self, cursor: CursorController, seconds: float, on_step: Callable[[], None] | None = None) -> bool:
        """Until a grasp is confirmed (True) or ``seconds`` pass (False)."""
        end = self.clock.now() + seconds
        stage = self.pipeline.stage
        while self.clock.now() < end and self.pipeline.stage is not Stage.EXECUTE:
            for a in cursor.poll():
                tr = self.pipeline.handle(a)
                if tr is not None and a.first:
                    self.log.append({"t_s": round(a.t_s, 3), "input": a.input, "action": tr.action,
                                     "stage": tr.after.name.lower()})
            if self.pipeline.stage is not stage:
                stage = self.pipeline.stage
                self.cue(f"stage: {stage.name.lower()}")
            if on_step is not None:
                on_step()
        return self.pipeline.stage is Stage.EXECUTE

    def execute(self) -> str:
        grasp = self.pipeline.chosen
        assert grasp is not None
        grip = load_library()[grasp.grip]
        self.hand.enable()
        runner = GripExecutor(self.hand, self.clock)
        for step in (grip.preshape, grip.close):
            if step.commands:
                runner.run(step)
        return grasp.grip


def _simulated_person(world: Any, emg: Any, cursor: CursorController, seed: int) -> Callable[[], None]:
    """Simulation only: a seeded person who sends the script's inputs one after another."""
    from handctl.cli.experiments.cursor_user import SimulatedUser

    script = [1, 1, 2, 2, 1, 2]
    user = SimulatedUser(emg, cursor.selector, world.rng(f"example-person/{seed}"))
    seen = {"frames": 0, "activations": 0}

    def step() -> None:
        done = sum(1 for e in cursor.selector.events if e.kind == "activated")
        if done != seen["activations"]:
            seen["activations"] = done
        want = script[done] if done < len(script) else None
        user.aim(want, world.clock.now())
        for f in cursor.frames[seen["frames"]:]:
            user.observe(f)
        seen["frames"] = len(cursor.frames)
        user.act(world.clock.now())

    return step


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--emg", default=None, help="EMG URL (default: a simulated band-power site)")
    ap.add_argument("--hand", default=None, help="hand URL (default: sim://hand)")
    ap.add_argument("--seconds", type=float, default=240.0, help="time allowed for the selection, s")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    from handctl.sim import SimWorld  # the fakes' shared world (simulation only)

    world = SimWorld(seed=args.seed) if args.emg is None else None
    kw = {"world": world} if world is not None else {}
    emg_url = args.emg or "sim://emg?mode=bandpower&sample_rate_hz=2000&block_samples=128"
    with handctl.open_emg(emg_url, **kw) as emg, handctl.open_hand(args.hand or "sim://hand", **kw) as hand:
        clock = world.clock if world is not None else handctl.WallClock()
        cues: list[str] = []

        def cue(text: str) -> None:
            cues.append(text)
            print(f"cue: {text}", file=sys.stderr)
            if world is not None and text.startswith("band"):  # the simulated person obeys
                emg.command_powers(1.0, 0.05) if text.startswith("band 1") else emg.command_powers(0.05, 1.0)
            elif world is not None and text == "relax":
                emg.command_powers(0.05, 0.05)

        ctl = CursorGraspController(emg, hand, clock, cue)
        cursor = ctl.calibrate()
        person = _simulated_person(world, emg, cursor, args.seed) if world is not None else None
        confirmed = ctl.run(cursor, args.seconds, person)
        grip = ctl.execute() if confirmed else None
        state = hand.read()
        print(json.dumps({"confirmed": confirmed, "grip": grip, "inputs": ctl.log,
                          "final_closure": [round(float(c), 3) for c in state.closure],
                          "electrode_faults": len(cursor.faults)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
