"""``handctl demo NAME`` and ``handctl bench NAME``: groups filled from the module tables."""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Iterable

__all__ = ["register"]


def _group(sub: argparse._SubParsersAction, name: str, help_text: str, modules: Iterable[str]) -> None:  # type: ignore[type-arg]
    parser = sub.add_parser(name, help=help_text)
    inner = parser.add_subparsers(dest=name, metavar="NAME", required=True)
    for module in modules:
        importlib.import_module(module).register(inner)


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from . import BENCHES, DEMOS

    _group(sub, "demo", "run a whole session on fakes (or on devices given by URL)", DEMOS)
    _group(sub, "bench", "run a benchmark (figures, and JSON with --json)", BENCHES)
