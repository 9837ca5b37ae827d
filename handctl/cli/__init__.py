"""The ``handctl`` console script.

Subcommands live in small modules, each with ``register(subparsers)``; the three groups
``demo``, ``evaluate``-style domain commands and ``bench`` are extended by adding a module
name to the tables below. Every ``demo``, ``evaluate`` and ``bench`` command takes
``--seed N`` and ``--json``; with ``--json`` it prints exactly one JSON object on stdout
and logs go to stderr (see :func:`handctl.cli.common.emit`).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import logging
import sys
from collections.abc import Iterator, Sequence

from ..errors import HandctlError

__all__ = ["main", "COMMANDS", "DEMOS", "BENCHES", "quiet_third_party"]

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
    "handctl.cli.cursor",
    "handctl.cli.stream",
    "handctl.cli.recording",
    "handctl.cli.p2gi",
    "handctl.cli.teleop",
)
#: ``handctl demo NAME``: module names, each with register(demo_subparsers)
DEMOS: tuple[str, ...] = (
    "handctl.cli.demo_controller",
    "handctl.cli.demo_fmg",
    "handctl.cli.demo_preshape",
    "handctl.cli.demo_cursor",
    "handctl.cli.demo_teleop",
)
#: ``handctl bench NAME``: module names, each with register(bench_subparsers)
BENCHES: tuple[str, ...] = (
    "handctl.cli.bench_core",
    "handctl.cli.bench_robolimb",
    "handctl.cli.bench_serial",
    "handctl.cli.bench_fmg",
    "handctl.cli.bench_proximity",
    "handctl.cli.bench_cursor",
    "handctl.cli.bench_lsl",
    "handctl.cli.bench_p2gi",
    "handctl.cli.bench_teleop",
    "handctl.cli.bench_session",
)


#: loggers of libraries handctl drives, whose warnings are noise to a CLI user unless -v
THIRD_PARTY_LOGGERS = ("can", "serial", "pylsl", "matplotlib", "PIL", "urllib3")


@contextlib.contextmanager
def quiet_third_party() -> Iterator[None]:
    """Keep third-party chatter (python-can shutdown warnings, OpenCV log lines, library
    warnings) off the terminal while a command runs; ``-v`` shows it. handctl's own warnings
    stay. Everything is restored afterwards, so calling :func:`main` in-process (tests,
    notebooks) leaves the caller's logging and warning filters as they were; an environment
    variable is only defaulted, so a user's explicit setting wins.
    """
    import os
    import warnings

    loggers = [logging.getLogger(name) for name in THIRD_PARTY_LOGGERS]
    levels = [lg.level for lg in loggers]
    os.environ.setdefault("OPENCV_LOG_LEVEL", "ERROR")  # read when cv2 loads (lazily, later)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore")
            warnings.filterwarnings("default", module=r"handctl(\..*)?$")
            for lg in loggers:
                lg.setLevel(logging.ERROR)
            yield
    finally:
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)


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
        with quiet_third_party() if not args.verbose else contextlib.nullcontext():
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
