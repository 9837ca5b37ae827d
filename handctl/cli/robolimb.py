"""``handctl robolimb ...``: the current-listener evaluation and calibration."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterable
from typing import Any

from ..errors import ConfigError
from .common import add_common, emit, positive_int, progress

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    parser = sub.add_parser("robolimb", help="Robo-Limb current listener: evaluate (thesis Experiment I) and calibrate")
    cmds = parser.add_subparsers(dest="robolimb_command", metavar="COMMAND", required=True)

    p = cmds.add_parser("evaluate-listener", help="estimated vs true digit angles over random pre-shapes, in emulation")
    add_common(p)
    p.add_argument("--trials", type=positive_int, default=450, help="number of pre-shapes (thesis: 450)")
    p.add_argument("--profile", choices=["thesis", "ideal"], default="thesis",
                   help="emulated hand: 'thesis' (Table 3.1 pre-shapes, the error sources the thesis names; "
                        "default) or 'ideal' (random per-digit moves on a clean emulator); both are reported")
    p.add_argument("--obstacle", choices=["index"], default=None, help="put a compliant object in this digit's path")
    p.add_argument("--unit-variation", type=float, default=None,
                   help="relative s.d. of the unit's travel times (default: the profile's, 0.03)")
    p.add_argument("--speed-jitter", type=float, default=None,
                   help="relative s.d. of each motion's speed (default: the profile's, thesis 0.05, ideal 0.02)")
    p.add_argument("--listener", choices=["tracking", "adaptive", "thesis"], default="tracking",
                   help="'tracking' (adaptive, plus a hand-wide speed, the load of other moving digits and "
                        "step changes of speed learned online; default), 'adaptive' (online re-estimation of travel "
                        "times, coast and soft-object yield, status-gated segmentation) or 'thesis' (fixed "
                        "calibrated times); all are reported")
    p.add_argument("--speed-change", type=float, action="append", default=None, metavar="F",
                   help="also run every listener with each motion this much faster after calibration "
                        "(relative, repeatable; default -0.10 and -0.17: 10 %% and 17 %% slower)")
    p.add_argument("--adapt-rate", type=float, default=None,
                   help="override the listener's travel-time re-estimation rate (0..1; thesis listener "
                        "default 0: fixed times; adaptive 0.2)")
    p.add_argument("--no-calibrate", action="store_true", help="use Table 3.2 times instead of calibrating first")
    p.add_argument("--calibration-repeats", type=positive_int, default=3,
                   help="close/open pairs per digit in the calibration before the trials (default 3)")
    p.add_argument("--calibration-average", choices=["median", "trimmed"], default="median",
                   help="combine the calibration's motions by their median (default) or the mean of their middle half")
    p.add_argument("--spurious", action="append", default=[], metavar="DIGIT",
                   help="inject sporadic current bursts at rest on this digit (repeatable)")
    p.add_argument("--via-driver", action="store_true",
                   help="run through sim://robolimb (the real driver on a virtual bus) and score HandState.closure")
    p.set_defaults(func=_evaluate)

    p = cmds.add_parser("calibrate", help="measure full open/close times with 1.5x commands and save the calibration")
    add_common(p)
    p.add_argument("--url", default="sim://robolimb?unit_variation=0.03", help="hand to calibrate (default: the emulator)")
    p.add_argument("--out", required=True, help="JSON file to write")
    p.add_argument("--repeats", type=positive_int, default=1, help="close/open pairs per digit (median kept)")
    p.add_argument("--average", choices=["median", "trimmed"], default="median",
                   help="combine the repeats by their median (default) or the mean of their middle half")
    p.set_defaults(func=_calibrate)


def _evaluate(args: argparse.Namespace) -> int:
    from .experiments.robolimb_listener import SPEED_CHANGES, evaluate_listeners

    if args.trials <= 0:
        raise ConfigError("--trials must be positive")
    if args.speed_change is not None and not all(-0.5 < f < 0.5 for f in args.speed_change):
        raise ConfigError(f"--speed-change must be in -0.5..0.5 (relative), got {args.speed_change}")
    if args.adapt_rate is not None and not 0.0 <= args.adapt_rate <= 1.0:
        raise ConfigError(f"--adapt-rate must be in 0..1, got {args.adapt_rate}")

    def bars(suffix: str) -> Callable[[Iterable[int], int, str], Iterable[int]]:
        def bar(it: Iterable[int], n: int, label: str) -> Iterable[int]:
            return progress(it, n, f"{label} ({suffix})", enabled=not args.json)
        return bar

    result = evaluate_listeners(
        args.trials, args.seed, args.obstacle, profile_name=args.profile, listener=args.listener, bars=bars,
        unit_variation=args.unit_variation, speed_jitter=args.speed_jitter, calibrate=not args.no_calibrate,
        spurious=args.spurious, via_driver=args.via_driver, adapt_rate=args.adapt_rate,
        calibration_repeats=args.calibration_repeats, calibration_average=args.calibration_average,
        speed_changes=SPEED_CHANGES if args.speed_change is None else tuple(args.speed_change))
    emit(args, result, _text)
    return 0


def _text(r: dict[str, Any]) -> str:
    ob = r["obstacle"] or "none"
    path = "through the driver on a virtual bus" if r.get("via_driver") else "in-process"
    kind = "Table 3.1 pre-shapes" if r.get("preshapes") else "random pre-shapes"
    others = [p for p in r.get("profiles", {}) if p != r.get("profile")]
    lines = [f"current listener, {r['trials']} {kind}, seed {r['seed']}, obstacle: {ob}, {path}, "
             f"profile {r.get('profile')}",
             f"{'digit':<8} {'moves':>6} {'MAE deg':>8} {'within 5 deg':>13}"
             + "".join(f" {p:>13}" for p in others) + f" {'thesis':>7}"]
    thesis = r.get("thesis_within_5deg", {})

    def pct(x: float | None) -> str:
        return "-" if x is None else f"{100 * x:.1f} %"

    for d, v in r["digits"].items():
        ref = pct(thesis[d]) if d in thesis else "-"
        mae = "-" if v["mae_deg"] is None else f"{v['mae_deg']:.2f}"
        lines.append(f"{d:<8} {v['moves']:>6} {mae:>8} {pct(v['within_5deg']):>13}"
                     + "".join(f" {pct(r['profiles'][p].get(d)):>13}" for p in others) + f" {ref:>7}")
    return "\n".join(lines)


def _calibrate(args: argparse.Namespace) -> int:
    import handctl
    from handctl.clock import Clock, WallClock
    from handctl.listener import calibrate_hand

    url = args.url
    kwargs: dict[str, object] = {}
    clock: Clock = WallClock()
    if url.startswith("sim://"):
        from handctl.sim import SimWorld

        if "seed=" not in url:
            url += ("&" if "?" in url else "?") + f"seed={args.seed}"
        world = SimWorld(seed=args.seed)  # the hand runs on the world's clock: calibrate on it
        kwargs["world"], clock = world, world.clock
    with handctl.open_hand(url, **kwargs) as hand:
        hand.enable()
        calibration = calibrate_hand(hand, clock=clock, repeats=args.repeats, average=args.average)
    calibration.save(args.out)
    emit(args, {"url": url, "out": args.out, "source": calibration.source,
                "digits": {d: {"open_s": t.open_s, "close_s": t.close_s, "range_deg": t.range_deg}
                           for d, t in calibration.digits.items()}})
    return 0
