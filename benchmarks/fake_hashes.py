"""Print a hash of every in-process fake's seeded output, to compare two trees.

A speed change to a fake must not change a bit of what it produces per seed. Run this
on both trees and compare the lines::

    PYTHONPATH=/path/to/main python benchmarks/fake_hashes.py > main.txt
    PYTHONPATH=. python benchmarks/fake_hashes.py | diff main.txt -

Each fake is read 300 times on seeds 0-3 with irregular clock steps (and, for the hands,
commands and heartbeats), and every array of every frame is hashed. The hash is no
expected value for a test (it would only restate the code); it is the before/after check.
"""

from __future__ import annotations

import hashlib

import numpy as np

import handctl
from handctl.sim import SimWorld

FAKES: tuple[tuple[str, tuple[float, ...]], ...] = (
    ("sim://emg", (0.02, 0.05, 0.001, 0.3)),
    ("sim://emg?channels=3&block_samples=7", (0.013, 0.2)),
    ("sim://emg?mode=bandpower&sample_rate_hz=2000&block_samples=50", (0.1, 0.025, 0.7)),
    ("sim://pose", (0.005, 0.02, 0.1)),
    ("sim://hand", (0.02, 0.1)),
    ("sim://hand/glove", (0.01, 0.05)),
    ("sim://camera?width=32&height=24", (0.03,)),
    ("sim://fsr", (0.001, 0.013)),
    ("sim://proximity", (0.02, 0.05)),
)
FIELDS = ("timestamp", "samples_v", "position_m", "orientation_xyzw", "velocity_m_s", "current_a", "closure",
          "force_n", "image", "voltage_v", "distance_mm")


def fake_hash(url: str, steps: tuple[float, ...], seeds: tuple[int, ...] = (0, 1, 2, 3), reads: int = 300) -> str:
    """SHA-256 (16 hex digits) of ``reads`` frames of ``url`` on each seed."""
    h = hashlib.sha256()
    for seed in seeds:
        world = SimWorld(seed=seed)
        with handctl.open(url, world=world) as dev:
            is_hand = url.startswith("sim://hand")
            for i in range(reads):
                world.advance(steps[i % len(steps)])
                if is_hand:
                    if not dev.is_enabled:
                        dev.enable()
                    elif url == "sim://hand" and i % 40 == 5:
                        dev.close_all() if i % 80 == 5 else dev.open_all()
                    else:
                        dev.heartbeat()
                frame = dev.read()
                for name in FIELDS:
                    value = getattr(frame, name, None)
                    if value is not None:
                        h.update(np.ascontiguousarray(np.asarray(value, dtype=np.float64)).tobytes())
    return h.hexdigest()[:16]


if __name__ == "__main__":
    for url, steps in FAKES:
        print(fake_hash(url, steps), url)
