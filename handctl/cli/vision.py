"""``handctl vision evaluate``: QR decode rate and latency over distance, blur, damage and light.

The sweep itself is :mod:`handctl.cli.experiments.vision_sweep`. Every installed decoder
reads the same frames; a decoder that is not installed is absent from the result. Decode
rates are deterministic for a seed; latencies are measured wall time of ``decode()`` on
this machine and vary from run to run.
"""

from __future__ import annotations

import argparse
import logging
from typing import Any

from .common import add_common, emit, positive_int, progress

__all__ = ["register", "evaluate"]

log = logging.getLogger(__name__)

def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("vision", help="QR pre-grasp vision")
    cmds = p.add_subparsers(dest="vision_command", metavar="COMMAND", required=True)
    e = cmds.add_parser("evaluate", help="decode rate and latency per decoder over distance, blur, damage, light")
    add_common(e, seed=0)
    e.add_argument("--frames", type=positive_int, default=12, help="frames per condition (default 12)")
    e.add_argument("--decoder", action="append", choices=["cascade", "zxing", "pyzbar", "opencv"],
                   help="only these decoders (repeatable; default: every installed one)")
    e.set_defaults(func=_main)


def evaluate(seed: int, frames: int = 12, decoders: list[str] | None = None, show_progress: bool = False) -> dict[str, Any]:
    """Run the sweep with every installed decoder (or only ``decoders``); the JSON-ready result."""
    from handctl.vision import DECODER_NAMES, available_decoders

    from .experiments.vision_sweep import run_sweep

    names = [n for n in available_decoders() if decoders is None or n in decoders]
    result = run_sweep(seed, frames, names, progress=lambda it, n, label: progress(it, n, label, enabled=show_progress))
    result["unavailable"] = [n for n in DECODER_NAMES if n not in names and (decoders is None or n in decoders)]
    return result


def _text(r: dict[str, Any]) -> str:
    lines = [f"QR decoding on the simulated scene, {r['frames']} frames, seed {r['seed']}; "
             f"decodable ceiling {100 * r['decodable_ceiling']:.1f} % (thesis, its own setting: "
             f"{100 * r['thesis']['decode_rate']:.2f} %)"]
    for n, d in r["decoders"].items():
        lines.append(f"  {n}: decode rate {100 * d['decode_rate']:.1f} % ({100 * d['decode_rate_of_decodable']:.1f} % of "
                     f"decodable), latency p50 {d['latency_ms_p50']:.1f} ms, misreads {d['misreads']}")
        for key in ("by_distance_m", "by_blur_px", "by_damage", "by_light"):
            ceiling = r["decodable_by_condition"][key]
            lines.append(f"    {key[3:]:11s} " + "  ".join(f"{v}:{100 * x:.0f}%/{100 * ceiling[v]:.0f}%"
                                                          for v, x in d[key].items()))
    lines.append("  (per condition: decode rate / decodable ceiling)")
    if r["unavailable"]:
        lines.append(f"  not installed: {', '.join(r['unavailable'])}")
    return "\n".join(lines)


def _main(args: argparse.Namespace) -> int:
    emit(args, evaluate(args.seed, args.frames, args.decoder, show_progress=not args.json), _text)
    return 0
