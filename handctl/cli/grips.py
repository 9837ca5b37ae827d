"""``handctl grips list | show NAME | validate FILE``: the grip library and grip files."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .common import emit

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("grips", help="list, show and validate grip pre-shape files")
    cmds = p.add_subparsers(dest="grips_command", metavar="COMMAND", required=True)
    ls = cmds.add_parser("list", help="the shipped grip library")
    ls.add_argument("--json", action="store_true", help="print one JSON object")
    ls.set_defaults(func=_list)
    show = cmds.add_parser("show", help="one grip: its steps as XML and the closures they describe")
    show.add_argument("name")
    show.add_argument("--json", action="store_true", help="print one JSON object")
    show.set_defaults(func=_show)
    val = cmds.add_parser("validate", help="check a step file or a grip directory (exit 0 when valid)")
    val.add_argument("path", help="a step .xml file, a grip.xml manifest or a grip directory")
    val.set_defaults(func=_validate)


def _row(g: Any) -> dict[str, Any]:
    return {"name": g.name, "title": g.title, "category": g.category.value, "taxonomy": g.taxonomy,
            "object": g.object, "qr": g.qr_payload, "active_digits": list(g.active_digits()),
            "preshape": {k: round(v, 4) for k, v in g.preshape_closures().items()}}


def _list(args: argparse.Namespace) -> int:
    from handctl.grips import load_library

    rows = [_row(g) for g in load_library().values()]

    def text(r: dict[str, Any]) -> str:
        out = [f"{'name':24s} {'category':12s} {'object':9s} {'qr':3s} title"]
        out += [f"{g['name']:24s} {g['category']:12s} {g['object'] or '-':9s} {g['qr']:3s} {g['title']}" for g in r["grips"]]
        return "\n".join(out)

    emit(args, {"grips": rows}, text)
    return 0


def _show(args: argparse.Namespace) -> int:
    from handctl.errors import ConfigError
    from handctl.grips import load_library
    from handctl.grips.xmlio import grip_files

    library = load_library()
    if args.name not in library:
        raise ConfigError(f"no grip {args.name!r}; the library has {', '.join(library)}")
    grip = library[args.name]
    result = _row(grip)
    result["described_closures"] = {s: {d: round(v, 4) for d, v in c.items()} for s, c in grip.described_closures().items()}
    result["files"] = grip_files(grip)

    def text(r: dict[str, Any]) -> str:
        out = [f"{r['name']}: {r['title']} ({r['category']}, object {r['object'] or '-'}, QR {r['qr'] or '-'})"]
        for step, closures in r["described_closures"].items():
            out.append(f"  after {step:8s} " + " ".join(f"{d}={v:.2f}" for d, v in closures.items()))
        for fname, xml in r["files"].items():
            out.append(f"--- {fname}\n{xml.rstrip()}")
        return "\n".join(out)

    emit(args, result, text)
    return 0


def _validate(args: argparse.Namespace) -> int:
    from handctl.grips import load_grip, load_step

    path = Path(args.path)
    if path.is_dir() or path.name == "grip.xml":
        grip = load_grip(path if path.is_dir() else path.parent)
        print(f"{path}: valid {grip.category.value} grip {grip.name!r} ({len(grip.steps())} steps)")
    else:
        step = load_step(path)
        print(f"{path}: valid step file, {len(step.commands)} commands, {step.duration_ms} ms")
    return 0
