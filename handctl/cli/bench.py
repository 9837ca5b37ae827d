"""``handctl bench NAME``: benchmarks that print figures (and JSON with ``--json``)."""

from __future__ import annotations

import argparse
import importlib

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from . import BENCHES

    parser = sub.add_parser("bench", help="run a benchmark")
    benches = parser.add_subparsers(dest="bench", metavar="NAME", required=True)
    for name in BENCHES:
        importlib.import_module(name).register(benches)
