"""``handctl stream URL --name NAME``: publish a device on Lab Streaming Layer."""

from __future__ import annotations

import argparse
from typing import Any

from .common import emit, positive_float

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("stream", help="publish a sensor or a hand's state as an LSL stream (needs handctl[lsl])",
                       description="Publish a device as an LSL outlet with XDF channel metadata; other machines "
                                   "read it with lsl://, lsl+fsr://, lsl+proximity://, lsl+pose:// or lsl+hand://.")
    p.add_argument("url", help="device URL, e.g. sim://emg, fsrband+serial:///dev/ttyACM0, sim://hand")
    p.add_argument("--name", required=True, help="LSL stream name")
    p.add_argument("--source-id", default=None,
                   help="LSL source id (default: derived from the device, stable across restarts)")
    p.add_argument("--seconds", type=positive_float, default=None,
                   help="stop after this much device time (default: until interrupted)")
    p.add_argument("--hand-rate", type=positive_float, default=50.0, help="hand state samples per second (default 50)")
    p.add_argument("--speed", type=positive_float, default=1.0,
                   help="play a simulated device this many times faster than real time (default 1)")
    p.add_argument("--no-realtime", action="store_true",
                   help="do not pace a simulated device to the wall clock (as fast as it goes)")
    p.add_argument("--json", action="store_true", help="print one JSON summary object at the end")
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    from ..drivers.lsl.outlet import Outlet
    from ..drivers.lsl.publish import publish
    from ..registry import open_device

    device: Any = open_device(args.url)
    try:
        if device.info.interface == "Hand":
            device.read()  # a hand's digits are known once it reports
        with Outlet(device, name=args.name, source_id=args.source_id) as outlet:
            result = publish(device, outlet, seconds=args.seconds, hand_rate_hz=args.hand_rate,
                             realtime=False if args.no_realtime else None, speed=args.speed)
    finally:
        device.close()
    emit(args, {"url": args.url, "name": args.name, "source_id": outlet.source_id, "frames": result.frames,
                "samples": result.samples, "device_s": round(result.device_s, 6)},
         lambda r: f"published {r['frames']} frames ({r['samples']} samples) of {r['url']} as LSL stream "
                   f"{r['name']!r} (source_id {r['source_id']!r})")
    return 0
