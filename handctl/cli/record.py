"""``handctl record URL --out FILE``: record a sensor stream for later replay."""

from __future__ import annotations

import argparse
from typing import Any

from .common import emit, non_negative_float, positive_float

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("record", help="record a sensor to an .hrec file (replay it with replay:///path)")
    p.add_argument("url", help="sensor URL, e.g. sim://emg or a hardware URL")
    p.add_argument("--out", required=True, help="file to write (appended to when it exists)")
    p.add_argument("--seconds", type=positive_float, default=10.0, help="how long to record, in the device's time")
    p.add_argument("--flush-interval", type=non_negative_float, default=1.0, help="longest time frames stay unwritten, s")
    p.add_argument("--json", action="store_true", help="print one JSON summary object")
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    from ..recording import Recorder
    from ..registry import open_device

    device: Any = open_device(args.url)
    try:
        if device.info.interface == "Hand":
            from ..errors import ConfigError

            raise ConfigError("record takes a sensor URL; a hand's state is recorded by your controller with Recorder")
        start = device.clock.now()
        frames = 0
        with Recorder(args.out, device.info, flush_interval_s=args.flush_interval, clock=device.clock) as rec:
            while device.clock.now() - start < args.seconds:
                rec.write(device.read(timeout=max(1.0, args.seconds)))
                frames += 1
    finally:
        device.close()
    emit(args, {"url": args.url, "out": args.out, "frames": frames, "interface": device.info.interface},
         lambda r: f"recorded {r['frames']} {r['interface']} frames from {r['url']} to {r['out']}")
    return 0
