"""``handctl demo preshape``: Experiment II (QR pick-and-place) on fakes.

The nine Table 3.1 objects are prompted in a seeded random order. A scripted subject
reacts to the prompt, brings the wrist camera towards the object's QR label (the label
grows in ``sim://camera``'s frames as the distance shrinks, at a seeded angle), waits for
the pre-shape, presses ``s`` to close on the object (the object blocks the closing digits
in the world: ``world.obstacles``), "clicks" once for a triple-step grip, moves it, presses
``a`` to release, and returns the hand. Reported: recognition accuracy, prompt-to-
recognition and prompt-to-pre-shape times, and task success (right grip, pre-shape within
tolerance, object held by at least two blocked digits, then released).
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..sim.objects import CONTACT
from .common import add_common, emit, positive_int, progress
from .experiments.simulated_hands import ground_truth, set_obstacles

__all__ = ["register", "run_demo"]

def register(demos: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = demos.add_parser("preshape", help="Experiment II: QR pick-and-place with automatic pre-shaping")
    add_common(p, seed=0)
    p.add_argument("--strategy", default="closed_loop", choices=["open_first", "preprocessed", "closed_loop"])
    p.add_argument("--decoder", default="auto", choices=["auto", "pyzbar", "opencv"])
    p.add_argument("--rounds", type=positive_int, default=1, help="times through the nine objects (default 1)")
    p.add_argument("--tolerance", type=float, default=0.05)
    p.add_argument("--camera", default="640x480", help="simulated camera WIDTHxHEIGHT (default 640x480)")
    p.add_argument("--hand", default="sim://hand", help="fake hand URL (default sim://hand; or sim://robolimb)")
    p.set_defaults(func=_main)


def _min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def run_demo(seed: int, strategy: str = "closed_loop", decoder: str = "auto", rounds: int = 1,
             tolerance: float = 0.05, camera: str = "640x480", hand_url: str = "sim://hand",
             show_progress: bool = False) -> dict[str, Any]:
    import handctl
    from handctl.cli.experiments.transitions import open_hand_fully
    from handctl.grips import load_library
    from handctl.grips.session import PreshapeSession, SessionState
    from handctl.grips.transitions import targets_of
    from handctl.sim import SimWorld
    from handctl.sim.qr_scene import QRScene, ViewConditions
    from handctl.triggers import KeyboardEMGSimulator
    from handctl.vision import GripMapping, PregraspSelector, make_decoder

    try:
        width, height = (int(v) for v in camera.lower().split("x"))
    except ValueError:
        raise ConfigError(f"--camera must be WIDTHxHEIGHT, got {camera!r}") from None
    world = SimWorld(seed=seed)
    clock = world.clock
    lib = load_library()
    objects = lib.with_objects()
    rng = world.rng("demo/preshape/subject")
    scene = QRScene().attach(world)
    mapping = GripMapping.from_library(lib)
    dec = make_decoder(decoder)
    trials: list[dict[str, Any]] = []
    if not hand_url.startswith("sim://"):
        raise ConfigError("demo preshape runs on fakes: --hand must be a sim:// URL (sim://hand, sim://robolimb)")
    with handctl.open_hand(hand_url, world=world) as hand, \
            handctl.open_camera(f"sim://camera?width={width}&height={height}&fps=15", world=world) as cam:
        hand.enable()
        truth = ground_truth(hand)  # the fake's ground truth, for judging only
        if truth is None:
            raise ConfigError(f"{hand_url} does not expose its true closures; use sim://hand or sim://robolimb")
        open_hand_fully(hand, clock)
        keys = KeyboardEMGSimulator(clock)
        session = PreshapeSession(hand, PregraspSelector(cam, dec, mapping), keys, lib, clock, strategy=strategy)
        order = [objects[i] for r in range(rounds) for i in rng.permutation(len(objects))]
        for target in progress(order, len(order), "pick-and-place trials", enabled=show_progress):
            prompt = clock.now()
            reaction = float(rng.uniform(0.4, 0.8))
            reach = float(rng.uniform(1.2, 1.8))
            start_d, end_d = float(rng.uniform(0.7, 0.9)), float(rng.uniform(0.18, 0.24))
            yaw, pitch, roll = (float(v) for v in rng.uniform([-25, -15, -30], [25, 15, 30]))
            light = float(rng.uniform(0.5, 1.0))

            def view(t: float, prompt: float = prompt, reaction: float = reaction, reach: float = reach,
                     start_d: float = start_d, end_d: float = end_d, yaw: float = yaw, pitch: float = pitch,
                     roll: float = roll, light: float = light, payload: str = target.qr_payload) -> Any:
                s = (t - prompt - reaction) / reach
                if s < 0:
                    return None, ViewConditions()
                d = start_d + (end_d - start_d) * _min_jerk(s)
                blur = 1.5 * abs(math.sin(math.pi * min(s, 1.0)))  # motion blur while moving fast
                return payload, ViewConditions(distance_m=d, yaw_deg=yaw, pitch_deg=pitch, roll_deg=roll, blur_px=blur,
                                               light=light, light_gradient=0.3, noise=3.0)

            scene.view = view
            n_events = len(session.events)
            arrive = prompt + reaction + reach
            trial: dict[str, Any] = {"object": target.object, "target_grip": target.name}
            # wait for the pre-shape (or give up after 8 s)
            while clock.now() < prompt + 8.0 and not any(e.kind == "preshaped" for e in session.events[n_events:]):
                session.run_for(0.02)
            new = session.events[n_events:]
            rec = next((e for e in new if e.kind == "recognised"), None)
            pre = next((e for e in new if e.kind == "preshaped"), None)
            trial["recognised_grip"] = rec.grip if rec else None
            trial["prompt_to_recognition_s"] = rec.timestamp - prompt if rec else None
            trial["prompt_to_preshape_s"] = pre.timestamp - prompt if pre else None
            true_now = truth()
            goal = targets_of(target)
            trial["preshape_error"] = max(abs(true_now[d] - goal[d]) for d in goal)
            ok = pre is not None and rec is not None and rec.grip == target.name and trial["preshape_error"] <= tolerance
            held = released = True
            if ok and target.category.value != "passive":
                # close once the hand is at the object and the pre-shape alarm has sounded
                set_obstacles(hand, world, dict(CONTACT.get(target.object, {})))
                keys.press("s", max(clock.now(), arrive) + float(rng.uniform(0.3, 0.6)))
                session.run_for(0.1)
                while session.state != SessionState.HOLDING and clock.now() < prompt + 15.0:
                    session.run_for(0.05)
                # held: the closing digits rest on the object (blocked at its surface, not closed through)
                contact, c = CONTACT.get(target.object, {}), truth()
                closing = target.close.digits()
                blocked = [d for d in closing if d in contact and abs(c[d] - contact[d]) < 0.02]
                held = session.state == SessionState.HOLDING and len(blocked) >= min(2, len(closing))
                if target.click is not None:
                    keys.press("s", clock.now() + 0.8)
                    session.run_for(1.0)
                    while session.state != SessionState.HOLDING and clock.now() < prompt + 20.0:
                        session.run_for(0.05)
                keys.press("a", clock.now() + float(rng.uniform(1.5, 2.5)))  # move the object, then release
                session.run_for(0.1)
                while session.state != SessionState.READY and clock.now() < prompt + 25.0:
                    session.run_for(0.05)
                set_obstacles(hand, world, None)
                c = truth()
                released = session.state == SessionState.READY and all(
                    c[d] < CONTACT[target.object][d] - 0.02 for d in target.close.digits() if d in CONTACT.get(target.object, {}))
            trial["held"], trial["released"] = held, released
            trial["success"] = bool(ok and held and released)
            trials.append(trial)
            # return the hand to the start; the camera sees the table
            scene.view = lambda t: (None, ViewConditions())
            session.run_for(1.0)
        final_faults = [f.kind.value for f in hand.read().faults]
    n = len(trials)
    rec_t = [t["prompt_to_recognition_s"] for t in trials if t["prompt_to_recognition_s"] is not None]
    pre_t = [t["prompt_to_preshape_s"] for t in trials if t["prompt_to_preshape_s"] is not None]
    return {
        "demo": "preshape", "experiment": "II: QR pick-and-place", "seed": seed, "strategy": strategy,
        "decoder": dec.name, "trials": n, "camera": [width, height], "hand": hand_url,
        "recognition_accuracy": sum(t["recognised_grip"] == t["target_grip"] for t in trials) / n,
        "task_success": sum(t["success"] for t in trials) / n,
        "prompt_to_recognition_s_mean": float(np.mean(rec_t)) if rec_t else None,
        "prompt_to_preshape_s_mean": float(np.mean(pre_t)) if pre_t else None,
        "thesis": {"recognition_accuracy": 0.9998, "prompt_to_recognition_s_range": [1.65, 2.16]},
        "per_trial": [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in t.items()} for t in trials],
        "faults": final_faults,
    }


def _text(r: dict[str, Any]) -> str:
    lines = [f"Experiment II on fakes, {r['trials']} objects, seed {r['seed']}, {r['strategy']}, decoder {r['decoder']}",
             f"  recognition accuracy {100 * r['recognition_accuracy']:.1f} % (thesis 99.98 %)",
             f"  prompt -> recognition {r['prompt_to_recognition_s_mean']:.2f} s mean (thesis 1.65..2.16 s per subject)",
             f"  prompt -> pre-shape   {r['prompt_to_preshape_s_mean']:.2f} s mean",
             f"  task success {100 * r['task_success']:.1f} %"]
    for t in r["per_trial"]:
        lines.append(f"    {t['object']:9s} {t['target_grip']:22s} recognised {t['recognised_grip']!s:22s} "
                     f"pre-shape {t['prompt_to_preshape_s']}s held {t['held']} released {t['released']}")
    return "\n".join(lines)


def _main(args: argparse.Namespace) -> int:
    emit(args, run_demo(args.seed, args.strategy, args.decoder, args.rounds, args.tolerance, args.camera, args.hand,
                        show_progress=not args.json), _text)
    return 0
