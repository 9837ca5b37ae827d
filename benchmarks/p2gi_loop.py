"""Where a simulated second of ``handctl p2gi evaluate`` goes, in CPU time.

Runs the trials of ``handctl p2gi evaluate --seed S --trials N`` (default object ``MC``,
power grasp, subject 1) in this process after one warm-up trial of another seed, with the
reach cache cleared, and prints the real-time factor (simulated seconds over
``time.process_time()`` seconds) and the CPU milliseconds per simulated second of each
part of the loop, each part timed *exclusively* (a part called inside another counts
only for itself):

* ``reach_planning``: the simulated subject's reach (``plan_reach``, once per trial);
* ``decision``: what ``bench p2gi`` times per step (map update, features, both decoders,
  tracking, plan), summed from the trials' own ``latency_s``;
* ``proximity_fake`` (ray casting), ``pose_fake``, ``hand_read``, ``trigger`` (the EMG
  fake and the envelope / hysteresis trigger), ``hand_command`` (the plan's joints and the
  Allegro fake's command path);
* ``trial_labels`` (offset and centre labels, the scene's hand pose and joints per step),
  ``grasp_test`` (``grasp_success``), ``world_advance``;
* ``other``: the rest of the controller's step (records, decision gate, ramp) and the
  trial's set-up.

It imports only what main has too, so the same file measures both trees alike::

    PYTHONPATH=/path/to/main python benchmarks/p2gi_loop.py --seed 5
    PYTHONPATH=. python benchmarks/p2gi_loop.py --seed 5

``--json`` prints one JSON object. Nothing here changes what the loop computes.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from typing import Any

T = time.process_time


class _Meters:
    """Exclusive CPU time per part: a stack of running parts, the inner one charged."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self._stack: list[list[Any]] = []  # [name, start, child seconds]
        self._undo: list[Callable[[], None]] = []

    def wrap(self, owner: Any, attr: str, name: str) -> None:
        original = getattr(owner, attr)
        meters = self

        def timed(*args: Any, **kwargs: Any) -> Any:
            frame = [name, T(), 0.0]
            meters._stack.append(frame)
            try:
                return original(*args, **kwargs)
            finally:
                meters._stack.pop()
                spent = T() - frame[1]
                meters.seconds[name] = meters.seconds.get(name, 0.0) + spent - frame[2]
                if meters._stack:
                    meters._stack[-1][2] += spent

        setattr(owner, attr, timed)
        self._undo.append(lambda: setattr(owner, attr, original))

    def restore(self) -> None:
        for undo in reversed(self._undo):
            undo()
        self._undo = []


def measure(seed: int, trials: int, spec: str = "MC", posture: str = "power") -> dict[str, Any]:
    import handctl.cli.experiments.p2gi_sim as sim_mod
    from handctl.cli.experiments.p2gi_eval import evaluate_object
    from handctl.p2gi import load_baseline
    from handctl.p2gi.controller import EMGCloseOpen
    from handctl.p2gi.output import JointPositionOutput
    from handctl.sim.fakes.allegro import SimAllegroHand
    from handctl.sim.fakes.pose import SimPoseTracker
    from handctl.sim.fakes.proximity import SimProximityArray
    from handctl.sim.scene.scene import Scene
    from handctl.sim.world import SimWorld

    dec = load_baseline()
    evaluate_object(spec, posture, trials=1, subject=1, seed=seed + 1000, decoders=dec, quiet=True)  # warm-up
    sim_mod.reach_for.cache_clear()
    meters = _Meters()
    meters.wrap(sim_mod, "plan_reach", "reach_planning")
    meters.wrap(SimProximityArray, "_frame", "proximity_fake")
    meters.wrap(SimPoseTracker, "_frame", "pose_fake")
    meters.wrap(SimAllegroHand, "_read", "hand_read")
    meters.wrap(EMGCloseOpen, "closing", "trigger")
    meters.wrap(JointPositionOutput, "command", "hand_command")
    for attr in ("offset_label", "grasp_centre", "_sensor_mean_world"):
        meters.wrap(sim_mod, attr, "trial_labels")
    meters.wrap(Scene, "hand_pose", "trial_labels")
    meters.wrap(Scene, "joint_angles", "trial_labels")
    meters.wrap(sim_mod, "grasp_success", "grasp_test")
    meters.wrap(SimWorld, "advance", "world_advance")
    results: list[Any] = []
    run_trial = sim_mod.run_trial

    def keep(*args: Any, **kwargs: Any) -> Any:
        r = run_trial(*args, **kwargs)
        results.append(r)
        return r

    import handctl.cli.experiments.p2gi_eval as eval_mod

    eval_mod.run_trial = keep  # type: ignore[assignment]
    try:
        start = T()
        out = evaluate_object(spec, posture, trials=trials, subject=1, seed=seed, decoders=dec, quiet=True)
        cpu = T() - start
    finally:
        eval_mod.run_trial = run_trial  # type: ignore[assignment]
        meters.restore()
    steps = sum(len(r.records) for r in results)
    sim_s = sum(r.records[-1].t for r in results if r.records)  # each trial's clock starts at 0
    decision = sum(rec.latency_s for r in results for rec in r.records)
    parts = dict(meters.seconds)
    parts["decision"] = decision
    parts["other"] = cpu - sum(parts.values())
    order = ["reach_planning", "decision", "proximity_fake", "pose_fake", "hand_read", "trigger", "hand_command",
             "trial_labels", "grasp_test", "world_advance", "other"]
    ms_per_sim_s = {k: round(1e3 * parts.get(k, 0.0) / sim_s, 2) for k in order}
    return {
        "object": spec, "posture": posture, "seed": seed, "trials": trials, "steps": steps,
        "simulated_s": round(sim_s, 3), "cpu_s": round(cpu, 4), "realtime_factor_cpu": round(sim_s / cpu, 2),
        "cpu_ms_per_simulated_s": ms_per_sim_s,
        "decision_us_per_step": round(1e6 * decision / max(steps, 1), 1),
        "loop_us_per_step_without_reach_planning": round(1e6 * (cpu - parts.get("reach_planning", 0.0))
                                                         / max(steps, 1), 1),
        "success": out["overall"].get("task_success"),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--trials", type=int, default=2)
    ap.add_argument("--object", default="MC")
    ap.add_argument("--posture", default="power")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    r = measure(args.seed, args.trials, args.object, args.posture)
    if args.json:
        print(json.dumps(r, sort_keys=True))
        return 0
    print(f"{r['object']} {r['posture']}, seed {r['seed']}, {r['trials']} trials: {r['simulated_s']} simulated s "
          f"in {r['cpu_s']} CPU s = {r['realtime_factor_cpu']}x real time ({r['steps']} steps)")
    print("CPU ms per simulated second:")
    for k, v in r["cpu_ms_per_simulated_s"].items():
        print(f"  {k:16s} {v:8.2f}")
    print(f"decision {r['decision_us_per_step']} us/step; the loop without reach planning "
          f"{r['loop_us_per_step_without_reach_planning']} us/step")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
