"""Helpers shared by subcommands: the ``--seed``/``--json`` contract and progress."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

import numpy as np

from ..errors import BackendUnavailableError

__all__ = ["add_common", "emit", "to_jsonable", "progress", "progress_counter", "pyplot", "best_time", "positive_int", "positive_float", "non_negative_float"]

T = TypeVar("T")


def add_common(parser: argparse.ArgumentParser, *, seed: int = 0) -> None:
    """Add ``--seed`` and ``--json`` (required on every demo, evaluate and bench command)."""
    parser.add_argument("--seed", type=int, default=seed, help=f"random seed (default {seed})")
    parser.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")


def _number(kind: Callable[[str], Any], test: Callable[[Any], bool], what: str) -> Callable[[str], Any]:
    def parse(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not (math.isfinite(value) and test(value)):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return value

    parse.__name__ = what  # argparse names the type in its message
    return parse


#: argparse types for counts and durations: a zero or negative value is an error, not an empty run
positive_int = _number(int, lambda v: v >= 1, "an integer >= 1")
positive_float = _number(float, lambda v: v > 0, "a number > 0")
non_negative_float = _number(float, lambda v: v >= 0, "a number >= 0")


def to_jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays and tuples; non-finite floats become ``null``."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if math.isfinite(f) else None
    return value


def _rounded(value: Any) -> Any:
    """Floats to 6 significant digits for a person to read (``1.0150000000002066`` -> ``1.015``);
    ``--json`` keeps every digit."""
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_rounded(v) for v in value]
    if isinstance(value, float):
        return float(f"{value:.6g}")
    return value


def emit(args: argparse.Namespace, result: dict[str, Any], human: Callable[[dict[str, Any]], str] | None = None) -> None:
    """Print ``result``: one sorted JSON object with ``--json`` (byte-identical for the same
    inputs), otherwise ``human(result)`` or an indented listing."""
    data = to_jsonable(result)
    if getattr(args, "json", False):
        sys.stdout.write(json.dumps(data, sort_keys=True) + "\n")
    elif human is not None:
        sys.stdout.write(human(data).rstrip("\n") + "\n")
    else:
        sys.stdout.write(json.dumps(_rounded(data), sort_keys=True, indent=2) + "\n")
    sys.stdout.flush()


def progress(items: Iterable[T], total: int, label: str, *, enabled: bool = True) -> Iterator[T]:
    """Yield ``items`` with a tqdm progress bar and ETA on stderr.

    Drawn only when stderr is a terminal and ``enabled`` (pass ``not args.json``), so piped
    output, logs and ``--json`` runs stay clean. tqdm is imported here, on first use, not at
    ``import handctl``.
    """
    if not (enabled and sys.stderr.isatty()):
        yield from items
        return
    from tqdm import tqdm

    yield from tqdm(items, total=total, desc=label, file=sys.stderr, leave=False, dynamic_ncols=True)


@contextlib.contextmanager
def progress_counter(total: int, label: str, *, enabled: bool = True) -> Iterator[Callable[[int], None]]:
    """A progress bar for loops that report through a callback: yields ``tick(i)`` (``i``: items
    done so far, 0-based index of the one just finished). Drawn like :func:`progress`."""
    if not (enabled and sys.stderr.isatty()):
        yield lambda i: None
        return
    from tqdm import tqdm

    with tqdm(total=total, desc=label, file=sys.stderr, leave=False, dynamic_ncols=True) as bar:
        yield lambda i: bar.update(i + 1 - bar.n)


def pyplot() -> Any:
    """matplotlib's pyplot on the non-interactive Agg backend.

    :raises BackendUnavailableError: naming the ``plot`` extra when matplotlib is missing.
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise BackendUnavailableError("handctl plot needs matplotlib: pip install 'handctl[plot]'",
                                      extra="plot", name="matplotlib") from exc
    return plt


def best_time(fn: Callable[[], object], repeats: int, *, cpu: bool = False) -> float:
    """The shortest time of ``repeats`` calls of ``fn``, s: the benchmarks' figure (the least
    disturbed run on a shared machine). Wall clock (``time.perf_counter``) by default; with
    ``cpu=True`` this process's CPU time (``time.process_time``), which other jobs on the
    machine disturb less. Benchmarks only; never in library code."""
    import time

    timer = time.process_time if cpu else time.perf_counter
    best = float("inf")
    for _ in range(repeats):
        start = timer()
        fn()
        best = min(best, timer() - start)
    return best
