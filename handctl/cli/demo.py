"""``handctl demo NAME``: whole sessions on fakes (or on real devices given by URL)."""

from __future__ import annotations

import argparse
import importlib

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from . import DEMOS

    parser = sub.add_parser("demo", help="run a demo session on fakes")
    demos = parser.add_subparsers(dest="demo", metavar="NAME", required=True)
    for name in DEMOS:
        importlib.import_module(name).register(demos)
