"""The ``handctl`` console script.

Subcommands live in small modules, each with ``register(subparsers)``; the three groups
``demo``, ``evaluate``-style domain commands and ``bench`` are extended by adding a module
name to the tables below. Every ``demo``, ``evaluate`` and ``bench`` command takes
``--seed N`` and ``--json``; with ``--json`` it prints exactly one JSON object on stdout
and logs go to stderr (see :func:`handctl.cli.common.emit`).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from ..errors import HandctlError

__all__ = ["main", "COMMANDS", "DEMOS", "BENCHES"]

#: top-level subcommands: module names, each with register(subparsers)
COMMANDS: tuple[str, ...] = (
    "handctl.cli.devices",
    "handctl.cli.groups",  # the demo and bench groups
    "handctl.cli.record",
    "handctl.cli.robolimb",
    "handctl.cli.fmg",
    "handctl.cli.plot",
    "handctl.cli.grips",
    "handctl.cli.preshape",
    "handctl.cli.vision",
    "handctl.cli.teleop",
)
#: ``handctl demo NAME``: module names, each with register(demo_subparsers)
DEMOS: tuple[str, ...] = (
    "handctl.cli.demo_controller",
    "handctl.cli.demo_fmg",
    "handctl.cli.demo_preshape",
    "handctl.cli.demo_teleop",
)
#: ``handctl bench NAME``: module names, each with register(bench_subparsers)
BENCHES: tuple[str, ...] = (
    "handctl.cli.bench_core",
    "handctl.cli.bench_robolimb",
    "handctl.cli.bench_serial",
    "handctl.cli.bench_fmg",
    "handctl.cli.bench_proximity",
    "handctl.cli.bench_teleop",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="handctl", description="Drive grasping hardware, or deterministic fakes of it.")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output on stderr")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(stream=sys.stderr, level=logging.WARNING - 10 * min(args.verbose, 2),
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args) or 0)
    except HandctlError as exc:
        print(f"handctl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # `handctl devices | head`: the reader went away; exit quietly like other Unix tools.
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
