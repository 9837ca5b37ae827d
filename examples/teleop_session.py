#!/usr/bin/env python3
"""EMG teleoperation of an arm and a hand, the way seed 004 does it, in your own script.

1. Train: a simulated subject's task-oriented session (nine EMG envelopes at 100 Hz, wrist
   pose, FSR-ball force) goes through the 25 Hz / 400 ms chain; seven RBF SVRs are fitted
   with 10-fold CV (needs ``handctl[learn]``) and saved pickle-free (``.npz`` + ``.json``).
2. Teleoperate: the saved model is loaded (plain numpy from here on) and a
   ``TeleopController`` drives an ``Arm`` and a ``Hand`` from EMG alone: 20 Hz decoding,
   virtual walls, the 0.25 m/s / 0.3 rad/s interpolator at 1 kHz, a grasp with hysteresis.

On fakes by default (``sim://arm``, ``sim://hand/glove`` on one SimClock). For a real arm
behind an external controller pass ``--arm lsl-arm://MyArm?source_id=...``::

    python examples/teleop_session.py --seconds 12
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

import handctl
from handctl.cli.experiments.teleop_eval import prepare
from handctl.cli.experiments.teleop_subject import (
    ELECTRODES,
    EMG_RATE_HZ,
    HOME_HUMAN_M,
    pick_and_place_script,
    record_session,
)
from handctl.clock import SimClock
from handctl.sim import SimWorld
from handctl.teleop import (
    GRIDS,
    GraspController,
    PlanarWall,
    TeleopController,
    TeleopMapping,
    TeleopModel,
    VirtualWalls,
    box_walls,
    sequential_subsample,
)
from handctl.types import EMGChunk


def train(seed: int, stem: Path) -> Path:
    session = record_session(seed, subject=0, session=0, modality="TA")
    _, x, y = prepare(session)  # 25 Hz, 400 ms moving average, inputs and targets alike
    idx = sequential_subsample(len(x), 750)
    model = TeleopModel(grid=GRIDS["quick"]).fit(x[idx], y[idx], features=ELECTRODES)
    _, meta = model.save(stem)
    return meta


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--seconds", type=float, default=12.0, help="how much of the pick-and-place to run")
    parser.add_argument("--arm", default="sim://arm", help="arm URL (default sim://arm)")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        meta = train(args.seed, Path(tmp) / "decoder")
        model = TeleopModel.load(meta)  # validated on load: schema, SHA-256 of the arrays, shapes

    clock = SimClock()
    task = pick_and_place_script(args.seed, subject=0, session=0)  # the same subject, electrodes still on
    with handctl.open(args.arm, clock=clock) as arm, \
            handctl.open("sim://hand/glove", world=SimWorld(seed=args.seed, clock=clock)) as hand:
        hand.enable()
        walls = VirtualWalls([PlanarWall("table", (0, 0, 1), 0.37, 0.04), PlanarWall("pedestal", (1, 0, 0), 0.30, 0.04),
                              *box_walls(dict(arm.info.limits))])
        grasp = GraspController(hand, close_above_n=5.0, open_below_n=3.0)
        ctl = TeleopController(model, arm, mapping=TeleopMapping(tuple(HOME_HUMAN_M), (0.55, 0.0, 0.40)),
                               walls=walls, grasp=grasp, clock=clock)
        ctl.start()
        k = 0
        for _ in range(int(args.seconds * 1000)):
            clock.advance(0.001)
            end = int(np.searchsorted(task.t_s, clock.now() + 1e-9, side="right"))
            if end > k:  # the EMG samples that arrived this millisecond
                ctl.push_emg(EMGChunk(float(task.t_s[k]), task.emg_v[k:end], EMG_RATE_HZ))
                k = end
            ctl.tick()
        final = arm.read()
    log = ctl.log.arrays() if ctl.log else {}
    speeds = np.linalg.norm(np.diff(log["set_m"], axis=0), axis=1) * 1000.0
    print(json.dumps({"events": [{"event": e.kind, "t_s": round(e.timestamp, 3)} for e in grasp.events],
                      "peak_speed_m_s": float(speeds.max()), "wall_violations": walls.violations(log["set_m"]),
                      "final_position_m": final.position_m.round(4).tolist()}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
