"""The QR decoding sweep behind ``handctl vision evaluate``.

Frames come from the simulated QR scene (:mod:`handctl.sim.qr_scene`) at 640 x 480, 60
degrees field of view, a 5 cm label; each condition is rendered ``frames`` times with seeded
pose jitter and the payloads 1..9 of the Table 3.1 objects. Every installed decoder reads the
same frames. For each frame the printed module matrix is kept, so the sweep also counts the
frames whose damage is beyond a version-1 level-H code's error correction: no decoder can
read those, and the decodable share is the ceiling each decoder's rate is shown against.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import replace
from typing import Any

import numpy as np

__all__ = ["SWEEPS", "THESIS_DECODE_RATE", "BEFORE_CASCADE", "run_sweep"]

SWEEPS: dict[str, tuple[str, tuple[float, ...]]] = {
    "distance_m": ("distance_m", (0.15, 0.2, 0.3, 0.4, 0.5, 0.6)),
    "blur_px": ("blur_px", (0.0, 1.0, 2.0, 3.0, 4.0)),
    "damage": ("damage", (0.0, 0.05, 0.1, 0.2, 0.3)),
    "light": ("light", (1.0, 0.4, 0.15)),
}
#: the thesis's recognition rate (its own, easier setting: Experiment II, section 3.3)
THESIS_DECODE_RATE = 0.9998
#: this sweep's decode rates before zxing-cpp and the cascade (seed 0, 12 frames per condition)
BEFORE_CASCADE = {"pyzbar": 0.618, "opencv": 0.421}


def run_sweep(seed: int, frames: int, decoder_names: list[str],
              progress: Callable[[Iterable[Any], int, str], Iterable[Any]] | None = None) -> dict[str, Any]:
    """Decode every frame of the sweep with each named decoder.

    :returns: per decoder the decode rate (overall, per condition, and over the decodable
        frames only), misreads, wall-clock latency percentiles, and for the cascade the stage
        that decoded each frame; plus the decodable ceiling per condition.
    """
    from handctl.clock import WallClock
    from handctl.sim.qr_scene import ViewConditions, damage_beyond_capacity, qr_modules, render_view
    from handctl.vision import make_decoder

    decs = {n: make_decoder(n) for n in decoder_names}
    base = ViewConditions(distance_m=0.25, noise=3.0, blur_px=0.5, light=1.0, light_gradient=0.2)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 11]))
    clock = WallClock()
    hits: dict[str, dict[str, dict[str, list[bool]]]] = {n: {} for n in decoder_names}
    decodable: dict[str, dict[str, list[bool]]] = {}
    wrong = dict.fromkeys(decoder_names, 0)
    latency: dict[str, list[float]] = {n: [] for n in decoder_names}
    stages: dict[str, int] = {}
    jobs = [(sweep, field, v) for sweep, (field, values) in SWEEPS.items() for v in values]
    for sweep, field, value in (progress(jobs, len(jobs), "vision evaluate") if progress else jobs):
        key = f"{value:g}"
        for k in range(frames):
            payload = str(1 + (k % 9))
            cond = replace(base, **{field: value}, yaw_deg=float(rng.uniform(-25, 25)),
                           pitch_deg=float(rng.uniform(-15, 15)), roll_deg=float(rng.uniform(-180, 180)),
                           offset=(float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-0.3, 0.3))))
            if sweep == "light":
                cond = replace(cond, light_gradient=0.5)
            image, printed = render_view(payload, cond, rng)
            assert printed is not None
            decodable.setdefault(sweep, {}).setdefault(key, []).append(
                not damage_beyond_capacity(np.asarray(qr_modules(payload)), printed))
            for n, dec in decs.items():
                t0 = clock.now()
                found = dec.decode(image)
                latency[n].append(1e3 * (clock.now() - t0))
                ok = any(d.payload == payload for d in found)
                wrong[n] += sum(d.payload != payload for d in found)
                hits[n].setdefault(sweep, {}).setdefault(key, []).append(ok)
                if n == "cascade":
                    stage = getattr(dec, "last_stage", None) or "none"
                    stages[stage] = stages.get(stage, 0) + 1
    can = np.array([d for s in decodable.values() for v in s.values() for d in v])
    out: dict[str, Any] = {}
    for n in decoder_names:
        allhits = np.array([h for s in hits[n].values() for v in s.values() for h in v])
        lat = np.array(latency[n])
        out[n] = {
            "decode_rate": float(np.mean(allhits)),
            "decode_rate_of_decodable": float(np.mean(allhits[can])) if can.any() else None,
            "latency_ms_p50": float(np.percentile(lat, 50)),
            "latency_ms_p95": float(np.percentile(lat, 95)),
            "misreads": wrong[n],
            "frames": int(allhits.size),
            **{f"by_{sweep}": {v: float(np.mean(h)) for v, h in vals.items()} for sweep, vals in hits[n].items()},
        }
        if n == "cascade":
            out[n]["decoded_by_stage"] = dict(sorted(stages.items()))
    union = None
    if decoder_names:
        stacked = np.array([[h for s in hits[n].values() for v in s.values() for h in v] for n in decoder_names])
        union = float(stacked.any(axis=0).mean())
    return {
        "decoders": out,
        "decodable_ceiling": float(can.mean()),
        "decodable_by_condition": {f"by_{sweep}": {v: float(np.mean(d)) for v, d in vals.items()}
                                   for sweep, vals in decodable.items()},
        "any_decoder_rate": union,
        "seed": seed, "frames_per_condition": frames, "frames": int(can.size),
        "image": [640, 480], "label_m": base.label_m, "hfov_deg": 60.0,
        "thesis": {"decode_rate": THESIS_DECODE_RATE,
                   "note": "the thesis's own setting: labels in view at working distance, good light"},
        "before": {"decode_rate": BEFORE_CASCADE, "note": "pyzbar and OpenCV on this sweep before the zxing cascade"},
        "metric_definitions": {
            "decode_rate": "frames whose payload was decoded / frames",
            "decodable_ceiling": "frames whose printed damage leaves at most 8 codewords in error (version 1, level H: "
                                 "ISO/IEC 18004 Table 9) / frames; blur and light are not counted, so this bounds "
                                 "from above what any decoder can reach",
            "decode_rate_of_decodable": "decoded / decodable frames",
            "any_decoder_rate": "frames decoded by at least one of the decoders run",
            "misreads": "detections with a payload other than the one shown",
        },
        "note": "latency_ms_* are wall-clock times of decode() on this machine; decode rates are deterministic",
    }
