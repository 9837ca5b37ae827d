"""``handctl record URL... --out FILE``: record sensor streams (``.hrec``, or XDF for several)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .common import emit, non_negative_float, positive_float

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("record", help="record sensors to an .hrec file or several to one XDF file "
                                      "(replay either with replay:///path)")
    p.add_argument("url", nargs="+", help="sensor URL(s), e.g. sim://emg or lsl+fsr://Forearm?source_id=...; "
                                          "several need --format xdf")
    p.add_argument("--out", required=True, help="file to write (.hrec is appended to when it exists; .xdf is replaced)")
    p.add_argument("--format", choices=("hrec", "xdf"), default=None,
                   help="file format (default: from the --out suffix, else hrec)")
    p.add_argument("--seconds", type=positive_float, default=10.0,
                   help="how long to record, in the devices' time (default: %(default)s)")
    p.add_argument("--flush-interval", type=non_negative_float, default=1.0,
                   help=".hrec: longest time frames stay unwritten, s (default: %(default)s)")
    p.add_argument("--seed", type=int, default=None,
                   help="simulate every sim:// URL in one world with this seed (default: each URL's own seed=, "
                        "or one world with seed 0 when several sim:// URLs are given)")
    p.add_argument("--json", action="store_true", help="print one JSON summary object")
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    from ..errors import ConfigError

    fmt = args.format or ("xdf" if Path(args.out).suffix.lower() == ".xdf" else "hrec")
    if fmt == "hrec" and len(args.url) > 1:
        raise ConfigError("an .hrec file holds one device; record several with --format xdf --out FILE.xdf")
    devices = _open_all(args.url, args.seed)
    try:
        for url, dev in zip(args.url, devices):
            if dev.info.interface == "Hand":
                raise ConfigError(f"record takes sensor URLs; {url} is a hand (its state is recorded by your "
                                  "controller with Recorder, or published with handctl stream)")
        if fmt == "xdf":
            counts = _record_xdf(devices, args.url, args.out, args.seconds)
        else:
            counts = [_record_hrec(devices[0], args.out, args.seconds, args.flush_interval)]
    finally:
        for dev in devices:
            dev.close()
    result = {"urls": list(args.url), "out": args.out, "format": fmt, "frames": dict(zip(args.url, counts)),
              "interfaces": [d.info.interface for d in devices]}
    emit(args, result, lambda r: "recorded " + ", ".join(f"{n} frames of {u}" for u, n in r["frames"].items())
         + f" to {r['out']} ({r['format']})")
    return 0


def _open_all(urls: list[str], seed: int | None) -> list[Any]:
    from ..registry import open_device, parse_url

    sims = [u for u in urls if parse_url(u).scheme == "sim"]
    world = None
    if sims and (seed is not None or len(sims) > 1):
        from ..sim import SimWorld

        world = SimWorld(seed=seed or 0)  # one world: one clock, one subject, for every simulated device
    devices: list[Any] = []
    try:
        for url in urls:
            devices.append(open_device(url, world=world) if world is not None and url in sims else open_device(url))
    except BaseException:
        for dev in devices:
            dev.close()
        raise
    return devices


def _record_hrec(device: Any, out: str, seconds: float, flush_interval: float) -> int:
    from ..recording import Recorder

    start = device.clock.now()
    frames = 0
    with Recorder(out, device.info, flush_interval_s=flush_interval, clock=device.clock) as rec:
        while device.clock.now() - start < seconds:
            rec.write(device.read(timeout=max(1.0, seconds)))
            frames += 1
    return frames


def _next_due(frame: Any, rate: float | None) -> float:
    """When the device's next frame can be read: an EMG chunk ends one chunk length after
    the one just read; a sampled sensor's next frame comes one period later."""
    if hasattr(frame, "duration_s"):
        return float(frame.timestamp + 2 * frame.duration_s)
    return float(frame.timestamp + (1.0 / rate if rate else 0.0))


def _first_chunk_s(info: Any) -> float:
    """How long an EMG device samples before its first chunk (0 for other sensors)."""
    if info.interface != "EMGChannel" or not info.sample_rate_hz:
        return 0.0
    return float(info.extra.get("block_samples", 1)) / float(info.sample_rate_hz)


def _record_xdf(devices: list[Any], urls: list[str], out: str, seconds: float) -> list[int]:
    from ..recording.xdf_session import XDFSession

    counts = [0] * len(devices)
    starts = [d.clock.now() for d in devices]
    # an EMG device delivers its first chunk only once the chunk has been sampled
    due = [t + _first_chunk_s(d.info) for t, d in zip(starts, devices)]
    with XDFSession(out) as xdf:
        handles = [xdf.add_device(d.info, name=d.info.extra.get("stream_name") or url) for d, url in zip(devices, urls)]
        active = set(range(len(devices)))
        while active:
            # read the device whose next frame is due first, so devices sharing a simulated
            # clock each deliver every frame (a sampled fake keeps only its newest one)
            i = min(active, key=lambda k: due[k])
            dev = devices[i]
            frame = dev.read(timeout=max(1.0, seconds))
            xdf.write(handles[i], frame)
            counts[i] += 1
            due[i] = _next_due(frame, dev.info.sample_rate_hz)
            if dev.clock.now() - starts[i] >= seconds:
                active.discard(i)
    return counts
