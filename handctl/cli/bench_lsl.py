"""``handctl bench lsl``: end-to-end latency and throughput through real liblsl on this machine,
next to a plain pylsl push/pull loop measured in the same run (see
:mod:`handctl.cli.experiments.lsl_bench`). Needs ``handctl[lsl]``."""

from __future__ import annotations

import argparse

from .common import add_common, emit, positive_float

__all__ = ["register"]


def register(benches: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = benches.add_parser("lsl", help="LSL latency p50/p99 and throughput, handctl vs plain pylsl (real liblsl)")
    add_common(p)
    p.add_argument("--seconds", type=positive_float, default=2.0, help="stream time per measured path (default 2)")
    p.add_argument("--lan", action="store_true",
                   help="use liblsl's own configuration (default: confined to this machine, nothing sent to the LAN)")
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    if not args.lan:
        import os

        from ..drivers.lsl.config import confine_to_machine

        if "LSLAPICFG" not in os.environ:
            confine_to_machine(session=f"handctl-bench-{os.getpid()}")
    from .experiments.lsl_bench import run_lsl_bench

    result = run_lsl_bench(args.seed, args.seconds, show_progress=not args.json)

    def human(r: dict[str, object]) -> str:
        lines = []
        for kind in ("emg", "proximity"):
            k = r[kind]
            assert isinstance(k, dict)
            lines.append(f"{k['stream']}: latency p50 {k['handctl_latency_ms_p50']} ms (plain pylsl "
                         f"{k['plain_latency_ms_p50']} ms, x{k['latency_ratio_p50']}), p99 {k['handctl_latency_ms_p99']}"
                         f" ms (plain {k['plain_latency_ms_p99']} ms, x{k['latency_ratio_p99']}); throughput "
                         f"{k['handctl_samples_per_s']} samples/s (plain {k['plain_samples_per_s']}, "
                         f"x{k['throughput_ratio']})")
        return "\n".join(lines)

    emit(args, result, human)
    return 0
