"""``handctl devices`` and ``handctl info URL``."""

from __future__ import annotations

import argparse
from typing import Any

from ..registry import backends, open_device
from .common import emit

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("devices", help="list every backend, its URL form and whether its extra is installed")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_devices)
    p = sub.add_parser("info", help="open a device and print its capabilities")
    p.add_argument("url", help="backend URL, e.g. sim://hand")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_info)


def _devices(args: argparse.Namespace) -> int:
    rows = []
    for spec in backends():
        missing = spec.missing()
        rows.append({
            "url": spec.url_form,
            "key": spec.key,
            "interface": spec.interface,
            "available": not missing,
            "missing": missing,
            "extra": spec.extra,
            "install": spec.install_hint() if missing else None,
            "description": spec.description,
            "source": spec.source,
            "aliases": list(spec.aliases),
        })
    emit(args, {"backends": rows}, _devices_text)
    return 0


def _devices_text(data: dict[str, Any]) -> str:
    lines = [f"{'interface':<15} {'available':<10} url"]
    for r in data["backends"]:
        avail = "yes" if r["available"] else f"no: {r['install']}"
        lines.append(f"{r['interface']:<15} {avail:<10} {r['url']}")
        if r["description"]:
            lines.append(f"{'':<26} {r['description']}")
        if r["aliases"]:
            lines.append(f"{'':<26} also opened by the older name{'s' if len(r['aliases']) > 1 else ''} {', '.join(r['aliases'])}")
    return "\n".join(lines)


def _info(args: argparse.Namespace) -> int:
    device = open_device(args.url)
    try:
        info = device.info.to_dict()
    finally:
        device.close()
    emit(args, {"url": args.url, "info": info})
    return 0
