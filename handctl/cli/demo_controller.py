"""``handctl demo controller``: EMG on/off grasp control of a fake hand.

The fake subject contracts at seeded random times; the controller closes the hand when
the EMG envelope crosses its threshold and opens it when it falls. Prints the events and
their latencies, in simulated time, against the subject's true contraction onsets.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from .common import add_common, emit, positive_float

__all__ = ["register", "run_demo"]


def register(demos: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = demos.add_parser("controller", help="EMG envelope closes and opens a fake hand")
    add_common(p, seed=1)
    p.add_argument("--duration", type=positive_float, default=20.0, help="simulated seconds (default 20)")
    p.set_defaults(func=_main)


def run_demo(seed: int, duration_s: float = 20.0, *, reference: bool = False) -> dict[str, Any]:
    """Run the session on a fresh :class:`~handctl.sim.SimWorld`; returns the summary.

    ``reference=True`` runs it on the straightforward fake EMG, fake hand, envelope and
    trigger of :mod:`handctl.cli.experiments.core_reference` (``bench core``'s baseline);
    the summary is the same.
    """
    import handctl
    from handctl.control import EMGGraspController
    from handctl.sim import SimWorld

    world = SimWorld(seed=seed)
    if reference:
        from .experiments import core_reference as ref

        hand_cm: Any = ref.ReferenceSimHand(world=world)
        emg_cm: Any = ref.ReferenceSimEMG(world=world)
        controller_type: type[EMGGraspController] = ref.ReferenceEMGGraspController
    else:
        hand_cm = handctl.open_hand("sim://hand", world=world)
        emg_cm = handctl.open_emg("sim://emg", world=world)
        controller_type = EMGGraspController
    with hand_cm as hand, emg_cm as emg:
        hand.enable()
        controller = controller_type(hand, emg)
        rest_v = controller.calibrate(rest_s=0.8)
        controller.run(duration_s - world.now())
        final = hand.read()
        faults = [f.kind.value for f in final.faults]

    contractions = world.subject.contractions_until(duration_s - 0.5)
    events = controller.events
    rows, close_lat, open_lat, matched = [], [], [], set()
    for c in contractions:
        close = next((e for e in events if e.command == "close" and c.onset_s <= e.timestamp <= c.offset_s + 0.5), None)
        opened = next((e for e in events if e.command == "open" and c.offset_s <= e.timestamp <= c.offset_s + 1.0), None)
        if close is not None:
            close_lat.append(1e3 * (close.timestamp - c.onset_s))
            matched.add(id(close))
        if opened is not None:
            open_lat.append(1e3 * (opened.timestamp - c.offset_s))
            matched.add(id(opened))
        rows.append({"onset_s": round(c.onset_s, 6), "offset_s": round(c.offset_s, 6), "level": round(c.level, 4),
                     "detected": close is not None, "released": opened is not None})
    return {
        "demo": "controller",
        "seed": seed,
        "duration_s": duration_s,
        "rest_envelope_uv": rest_v * 1e6,
        "contractions": len(contractions),
        "detected": sum(r["detected"] for r in rows),
        "releases_due": sum(1 for c in contractions if c.offset_s < duration_s - 1.0),
        "released": sum(r["released"] for r in rows),
        "false_events": sum(1 for e in events if id(e) not in matched and e.timestamp < duration_s - 0.5),
        "close_latency_ms_p50": float(np.median(close_lat)) if close_lat else None,
        "close_latency_ms_max": float(np.max(close_lat)) if close_lat else None,
        "open_latency_ms_p50": float(np.median(open_lat)) if open_lat else None,
        "events": [{"t_s": round(e.timestamp, 6), "command": e.command, "envelope_uv": round(e.envelope_v * 1e6, 3)}
                   for e in events],
        "schedule": rows,
        "final_closure": [round(float(x), 4) for x in final.closure],
        "faults": faults,
    }


def _text(r: dict[str, Any]) -> str:
    lines = [f"EMG grasp controller on fakes, seed {r['seed']}, {r['duration_s']:g} s simulated",
             f"  resting envelope {r['rest_envelope_uv']:.2f} uV",
             f"  contractions {r['contractions']}, detected {r['detected']}, released {r['released']}, "
             f"false events {r['false_events']}"]
    if r["close_latency_ms_p50"] is not None:
        lines.append(f"  close latency p50 {r['close_latency_ms_p50']:.1f} ms (max {r['close_latency_ms_max']:.1f} ms)")
    if r["open_latency_ms_p50"] is not None:
        lines.append(f"  open latency p50 {r['open_latency_ms_p50']:.1f} ms")
    for e in r["events"]:
        lines.append(f"    {e['t_s']:8.3f} s  {e['command']:<5}  envelope {e['envelope_uv']:.1f} uV")
    return "\n".join(lines)


def _main(args: argparse.Namespace) -> int:
    emit(args, run_demo(args.seed, args.duration), _text)
    return 0
