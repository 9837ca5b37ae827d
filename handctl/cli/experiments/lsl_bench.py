"""``handctl bench lsl``: latency and throughput through real liblsl, handctl vs plain pylsl.

Four paths, each timed on this machine's LSL clock (``local_clock()``, the clock both
ends share here):

* ``emg``: ``sim://emg?channels=12&sample_rate_hz=1000`` published by
  :class:`~handctl.drivers.lsl.Outlet` (paced to the wall clock by
  :func:`~handctl.drivers.lsl.publish.publish`) and read by the ``lsl://`` EMG inlet;
  the plain loop pushes 12-channel 20-sample chunks with ``push_chunk`` on the same
  schedule and reads them with ``pull_chunk``.
* ``proximity``: ``sim://proximity`` (16 sensors, 100 Hz) through ``Outlet`` and the
  ``lsl+proximity://`` inlet; the plain loop pushes 32-value samples (distance + status per
  sensor, the same layout) with ``push_sample`` and reads them with ``pull_sample``.

Latency of a sample = the reader's ``local_clock()`` when the sample is handed to the
caller minus the sample's timestamp (its device time on the LSL clock). For chunks, the
newest sample of each read is used (the oldest waited for the chunk to fill: that is the
device's chunking, not transport). Throughput = samples per second delivered when the
publisher pushes as fast as it can (no pacing); the frames are made before the clock
starts, so the simulation's own cost (ray casting) is not counted. The plain readers use
the efficient idiom (wait for one sample, then drain without waiting), as the handctl
inlets do.
"""

from __future__ import annotations

import threading
import uuid
from typing import Any

import numpy as np

from ..common import progress

__all__ = ["run_lsl_bench"]


def _stats(lat_s: list[float]) -> dict[str, float]:
    a = np.asarray(lat_s) * 1e3
    return {"latency_ms_p50": float(np.percentile(a, 50)), "latency_ms_p99": float(np.percentile(a, 99)),
            "reads": int(a.size)}


def _handctl_path(kind: str, seed: int, seconds: float, paced: bool, tag: str) -> dict[str, float]:
    import pylsl

    import handctl
    from handctl.drivers.lsl import Outlet

    url = {"emg": f"sim://emg?channels=12&sample_rate_hz=1000&block_samples=20&seed={seed}",
           "proximity": f"sim://proximity?sensors=16&period_s=0.01&seed={seed}"}[kind]
    name = f"handctl-bench-{kind}-{tag}"
    with handctl.open(url) as device:
        # frames made first: the simulation's own cost (ray casting...) is not LSL's
        frames = [device.read()]
        while frames[-1].timestamp - frames[0].timestamp < seconds - 1e-9:
            frames.append(device.read())
        info = device.info
    t_first = frames[0].timestamp
    with Outlet(info, name=name) as out:
        inlet_url = (f"lsl://{name}?source_id={out.source_id}&max_buffer_s=30" if kind == "emg"
                     else f"lsl+proximity://{name}?source_id={out.source_id}&max_buffer_s=30")
        with handctl.open(inlet_url) as inlet:
            out.wait_for_consumers(5.0)
            t0 = pylsl.local_clock() + 0.05
            out.offset_s = t0 - t_first  # device time t is pushed stamped t + offset, on local_clock

            def run() -> None:
                for f in frames:
                    if paced:
                        end = f.timestamp + getattr(f, "duration_s", 0.0)  # a chunk leaves once sampled
                        wait = out.lsl_time(end) - pylsl.local_clock()
                        if wait > 0:
                            threading.Event().wait(wait)
                    out.push(f)

            pub = threading.Thread(target=run, daemon=True)
            start = pylsl.local_clock()
            pub.start()
            lat: list[float] = []
            samples = 0
            total = sum(getattr(f, "n_samples", 1) for f in frames)
            while samples < total:
                try:
                    frame = inlet.read(timeout=0.5)
                except handctl.errors.DeviceTimeoutError:
                    if not pub.is_alive():
                        break
                    continue
                now = pylsl.local_clock()
                if kind == "emg":
                    samples += frame.n_samples
                    newest = frame.timestamp + (frame.n_samples - 1) / frame.sample_rate_hz
                else:
                    samples += 1
                    newest = frame.timestamp
                lat.append(now - newest)  # the inlet's clock (WallClock) is local_clock here
            wall = pylsl.local_clock() - start
            pub.join()
    return {**_stats(lat), "samples": samples, "samples_per_s": samples / wall}


def _plain_path(kind: str, seed: int, seconds: float, paced: bool, tag: str) -> dict[str, float]:
    import pylsl

    rng = np.random.default_rng(seed)
    if kind == "emg":
        channels, rate, per_push = 12, 1000.0, 20
    else:
        channels, rate, per_push = 32, 100.0, 1
    name = f"plain-bench-{kind}-{tag}"
    info = pylsl.StreamInfo(name, "Bench", channels, rate, pylsl.cf_double64, f"plain-{kind}-{tag}")
    outlet = pylsl.StreamOutlet(info)
    found = pylsl.resolve_byprop("source_id", f"plain-{kind}-{tag}", timeout=5.0)
    inlet = pylsl.StreamInlet(found[0], max_buflen=30)
    inlet.open_stream(timeout=5.0)
    outlet.wait_for_consumers(5.0)
    total = int(seconds * rate) + per_push
    data = rng.standard_normal((total, channels))

    def run() -> None:
        t0 = pylsl.local_clock() + 0.05
        for i in range(0, total, per_push):
            stamps = [t0 + (i + j) / rate for j in range(per_push)]
            if paced:  # a chunk leaves once its last sample is taken
                wait = stamps[-1] + (1 / rate if per_push > 1 else 0.0) - pylsl.local_clock()
                if wait > 0:
                    threading.Event().wait(wait)
            if per_push == 1:
                outlet.push_sample(data[i].tolist(), stamps[0])
            else:
                outlet.push_chunk(data[i:i + per_push].tolist(), stamps)

    pub = threading.Thread(target=run, daemon=True)
    start = pylsl.local_clock()
    pub.start()
    lat: list[float] = []
    samples = 0
    while samples < total:
        if per_push == 1:
            sample, ts = inlet.pull_sample(timeout=0.5)
            if sample is None:
                if not pub.is_alive():
                    break
                continue
            lat.append(pylsl.local_clock() - ts)
            samples += 1
        else:
            # the efficient idiom (the lsl:// driver's too): wait for one sample, then drain
            # without waiting (a pull of n samples with a timeout waits until n arrived)
            first, t_first = inlet.pull_sample(timeout=0.5)
            if first is None:
                if not pub.is_alive():
                    break
                continue
            chunk, stamps = inlet.pull_chunk(timeout=0.0, max_samples=4096)
            newest = stamps[-1] if stamps else t_first
            lat.append(pylsl.local_clock() - newest)
            samples += 1 + len(stamps)
    wall = pylsl.local_clock() - start
    pub.join()
    inlet.close_stream()
    return {**_stats(lat), "samples": samples, "samples_per_s": samples / wall}


def run_lsl_bench(seed: int, seconds: float, *, show_progress: bool = True) -> dict[str, Any]:
    """Every figure, with the plain-pylsl baseline and the ratios handctl / plain."""
    tag = uuid.uuid4().hex[:8]  # stream names of this run only (not part of the output)
    steps = [(kind, path, paced) for kind in ("emg", "proximity") for path in ("handctl", "plain")
             for paced in (True, False)]
    raw: dict[tuple[str, str, bool], dict[str, float]] = {}
    for kind, path, paced in progress(steps, len(steps), "bench lsl", enabled=show_progress):
        fn = _handctl_path if path == "handctl" else _plain_path
        raw[(kind, path, paced)] = fn(kind, seed, seconds, paced, f"{tag}{'p' if paced else 'f'}")
    out: dict[str, Any] = {"bench": "lsl", "seed": seed, "seconds": seconds}
    for kind in ("emg", "proximity"):
        h, p = raw[(kind, "handctl", True)], raw[(kind, "plain", True)]
        hf, pf = raw[(kind, "handctl", False)], raw[(kind, "plain", False)]
        out[kind] = {
            "stream": "12 ch x 1 kHz EMG (20-sample chunks)" if kind == "emg" else "16-sensor proximity at 100 Hz",
            "handctl_latency_ms_p50": round(h["latency_ms_p50"], 3), "handctl_latency_ms_p99": round(h["latency_ms_p99"], 3),
            "plain_latency_ms_p50": round(p["latency_ms_p50"], 3), "plain_latency_ms_p99": round(p["latency_ms_p99"], 3),
            "latency_ratio_p50": round(h["latency_ms_p50"] / p["latency_ms_p50"], 2) if p["latency_ms_p50"] > 0 else None,
            "latency_ratio_p99": round(h["latency_ms_p99"] / p["latency_ms_p99"], 2) if p["latency_ms_p99"] > 0 else None,
            "handctl_samples_per_s": round(hf["samples_per_s"], 1), "plain_samples_per_s": round(pf["samples_per_s"], 1),
            "throughput_ratio": round(hf["samples_per_s"] / pf["samples_per_s"], 3) if pf["samples_per_s"] else None,
            "handctl_samples_delivered_paced": int(h["samples"]), "plain_samples_delivered_paced": int(p["samples"]),
        }
    return out
