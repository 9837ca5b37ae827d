"""A P2GI reach and grasp on fakes: a simulated subject reaches for a cylinder; P2GI maps
the object with the 16 proximity sensors, decides the posture, estimates size and centre,
plans the fingers, and closes the Allegro hand when the subject's EMG rises.

Run: python examples/p2gi_session.py --object MC --posture power --seed 0
Prints one JSON object: the decisions while the fingers moved, the estimates, the contacts.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter

import handctl
from handctl.p2gi import EMGCloseOpen, P2GIController, load_baseline
from handctl.sim import SimWorld
from handctl.sim.scene import Scene, SubjectStyle, parse_object, plan_reach
from handctl.sim.world import Contraction, SimSubject


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--object", default="MC")
    ap.add_argument("--posture", default="power", choices=["power", "precision", "lateral"])
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    world = SimWorld(seed=args.seed)
    obj = parse_object(args.object)
    Scene([obj]).attach(world)  # the world the three fakes share
    # the subject's arm follows their intent; the fingers are left to P2GI
    reach = plan_reach(obj, args.posture, style=SubjectStyle.draw(subject=1, trial=0, seed=args.seed))
    world.wrist_path = reach.wrist_path
    world.subject = SimSubject(world.rng("subject"),
                               contractions=[Contraction(reach.close_start_s, reach.duration_s + 1.0, 0.6)])
    with handctl.open_hand("sim://hand/allegro", world=world) as hand, \
            handctl.open_proximity("sim://proximity", world=world) as prox, \
            handctl.open_pose("sim://pose", world=world) as pose, \
            handctl.open_emg("sim://emg", world=world) as emg:
        hand.enable()
        trigger = EMGCloseOpen(emg)
        trigger.calibrate(rest_s=0.3)  # the subject rests at the start of the reach
        ctl = P2GIController(hand, prox, pose, trigger, decoders=load_baseline(), clock=world.clock)
        while world.now() < reach.duration_s:
            world.advance(ctl.period_s)  # a real loop would sleep until the next 25 ms tick
            ctl.step()
        final = hand.read()
    moving = [r for r in ctl.records if r.moving]
    last = ctl.records[-1]
    print(json.dumps({
        "object": args.object, "intended": args.posture,
        "decisions_while_moving": dict(Counter(r.posture.value for r in moving)),
        "executed": last.posture.value, "phase": last.phase,
        "size_mm": round(1e3 * last.size_m, 1), "true_size_mm": round(1e3 * obj.size_m, 1),
        "object_points": last.n_points,
        "joint_angles_rad": [round(float(a), 3) for a in final.joint_angles_rad],
    }, sort_keys=True))


if __name__ == "__main__":
    main()
