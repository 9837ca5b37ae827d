"""``handctl recording export --xdf IN.hrec --out OUT.xdf``: convert recordings."""

from __future__ import annotations

import argparse

from .common import emit

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("recording", help="work with recordings (.hrec, .xdf)")
    rsub = p.add_subparsers(dest="recording_command", metavar="ACTION", required=True)
    e = rsub.add_parser("export", help="convert an .hrec recording to another format")
    e.add_argument("input", help="the .hrec file")
    e.add_argument("--xdf", action="store_true", required=True, help="write XDF 1.0 (read by pyxdf, MNE, EEGLAB)")
    e.add_argument("--out", default=None, help="output file (default: the input with .xdf)")
    e.add_argument("--name", default=None, help="the XDF stream name (default: the input file's stem)")
    e.add_argument("--json", action="store_true", help="print one JSON summary object")
    e.set_defaults(func=_export)


def _export(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..recording.xdf_session import export_xdf

    out = args.out or str(Path(args.input).with_suffix(".xdf"))
    frames = export_xdf(args.input, out, name=args.name)
    emit(args, {"input": args.input, "out": out, "frames": frames},
         lambda r: f"exported {r['frames']} frames of {r['input']} to {r['out']}")
    return 0
