"""``handctl vision evaluate``: QR decode rate and latency over distance, blur, damage and light.

Frames come from the simulated QR scene (:mod:`handctl.sim.qr_scene`) at 640 x 480, 60
degrees field of view, a 5 cm label; each condition is rendered ``--frames`` times with
seeded pose jitter and the payloads 1..9 of the Table 3.1 objects. Every installed decoder
reads the same frames; a decoder that is not installed is absent from the result. Decode
rates are deterministic for a seed; latencies are measured wall time of ``decode()`` on
this machine and vary from run to run.
"""

from __future__ import annotations

import argparse
import logging
from dataclasses import replace
from typing import Any

import numpy as np

from .common import add_common, emit, positive_int, progress

__all__ = ["register", "evaluate"]

log = logging.getLogger(__name__)

SWEEPS: dict[str, tuple[str, tuple[float, ...]]] = {
    "distance_m": ("distance_m", (0.15, 0.2, 0.3, 0.4, 0.5, 0.6)),
    "blur_px": ("blur_px", (0.0, 1.0, 2.0, 3.0, 4.0)),
    "damage": ("damage", (0.0, 0.05, 0.1, 0.2, 0.3)),
    "light": ("light", (1.0, 0.4, 0.15)),
}


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("vision", help="QR pre-grasp vision")
    cmds = p.add_subparsers(dest="vision_command", metavar="COMMAND", required=True)
    e = cmds.add_parser("evaluate", help="decode rate and latency per decoder over distance, blur, damage, light")
    add_common(e, seed=0)
    e.add_argument("--frames", type=positive_int, default=12, help="frames per condition (default 12)")
    e.add_argument("--decoder", action="append", choices=["pyzbar", "opencv"], help="only these decoders")
    e.set_defaults(func=_main)


def evaluate(seed: int, frames: int = 12, decoders: list[str] | None = None) -> dict[str, Any]:
    from handctl.clock import WallClock
    from handctl.sim.qr_scene import ViewConditions, render_label
    from handctl.vision import available_decoders, make_decoder

    names = [n for n in available_decoders() if decoders is None or n in decoders]
    decs = {n: make_decoder(n) for n in names}
    base = ViewConditions(distance_m=0.25, noise=3.0, blur_px=0.5, light=1.0, light_gradient=0.2)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 11]))
    clock = WallClock()
    hits: dict[str, dict[str, dict[str, list[bool]]]] = {n: {} for n in names}
    wrong = dict.fromkeys(names, 0)
    latency: dict[str, list[float]] = {n: [] for n in names}
    jobs = [(sweep, field, v) for sweep, (field, values) in SWEEPS.items() for v in values]
    total = len(jobs) * frames
    for sweep, field, value in progress(jobs, len(jobs), "vision evaluate"):
        for k in range(frames):
            payload = str(1 + (k % 9))
            cond = replace(base, **{field: value}, yaw_deg=float(rng.uniform(-25, 25)),
                           pitch_deg=float(rng.uniform(-15, 15)), roll_deg=float(rng.uniform(-180, 180)),
                           offset=(float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-0.3, 0.3))))
            if sweep == "light":
                cond = replace(cond, light_gradient=0.5)
            image = render_label(payload, cond, rng)
            for n, dec in decs.items():
                t0 = clock.now()
                found = dec.decode(image)
                latency[n].append(1e3 * (clock.now() - t0))
                ok = any(d.payload == payload for d in found)
                wrong[n] += sum(d.payload != payload for d in found)
                hits[n].setdefault(sweep, {}).setdefault(f"{value:g}", []).append(ok)
    out: dict[str, Any] = {}
    for n in names:
        allhits = [h for s in hits[n].values() for v in s.values() for h in v]
        lat = np.array(latency[n])
        out[n] = {
            "decode_rate": float(np.mean(allhits)),
            "latency_ms_p50": float(np.percentile(lat, 50)),
            "latency_ms_p95": float(np.percentile(lat, 95)),
            "misreads": wrong[n],
            "frames": len(allhits),
            **{f"by_{sweep}": {v: float(np.mean(h)) for v, h in vals.items()} for sweep, vals in hits[n].items()},
        }
    return {"decoders": out, "seed": seed, "frames_per_condition": frames, "frames": total,
            "image": [640, 480], "label_m": base.label_m, "hfov_deg": 60.0,
            "unavailable": [n for n in ("pyzbar", "opencv") if n not in names and (decoders is None or n in decoders)],
            "note": "latency_ms_* are wall-clock times of decode() on this machine; decode rates are deterministic"}


def _text(r: dict[str, Any]) -> str:
    lines = [f"QR decoding on the simulated scene, {r['frames']} frames, seed {r['seed']}"]
    for n, d in r["decoders"].items():
        lines.append(f"  {n}: decode rate {100 * d['decode_rate']:.1f} %, latency p50 {d['latency_ms_p50']:.1f} ms, "
                     f"misreads {d['misreads']}")
        for key in ("by_distance_m", "by_blur_px", "by_damage", "by_light"):
            lines.append(f"    {key[3:]:11s} " + "  ".join(f"{v}:{100 * x:.0f}%" for v, x in d[key].items()))
    if r["unavailable"]:
        lines.append(f"  not installed: {', '.join(r['unavailable'])}")
    return "\n".join(lines)


def _main(args: argparse.Namespace) -> int:
    emit(args, evaluate(args.seed, args.frames, args.decoder), _text)
    return 0
