"""The simulator's output must not move: hashes recorded from main before the ray-casting
speed work (commit 90cc152), recomputed here from the current code.

The P2GI baseline is trained on this simulator's frames and its data hash is tested, so a
speedup that changes one bit of one distance is a regression even when it is "closer".
The digests cover the raw float64 distances (every bit), the batched per-ray ``t``, and
``sim://proximity`` / ``sim://vl6180x`` frames read over whole reaches.
"""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np
import pytest

import handctl
from handctl.sim import SimWorld
from handctl.sim.scene import GraspPosture, Scene, SubjectStyle, parse_object, plan_reach

# (object, posture, subject, self_occlusion) of the recorded reaches
_REACHES = [("MC", GraspPosture.POWER, 0, False), ("jar", GraspPosture.PRECISION, 1, False),
            ("PL", GraspPosture.LATERAL, 2, False), ("SS", GraspPosture.POWER, 3, True),
            ("pencil", GraspPosture.PRECISION, 4, True)]

RECORDED = {
    "batched_rays": "e7f8bb085f622fb367617da23531311ee58a0e60dd97cd141b6bd1b41bd65210",
    "sim_proximity": "1da865f61726539a4161fa922aac2f06fdae77d2ea3716cccea63224731e990f",
    "sim_vl6180x": "c21dd6c6ebbf4a2b22ea7679c6ce406644cea81872424f6c2165f4bf73f16c35",
    "true_distances": "f74ad4e2ef09fdffff6620ddbc0885731a9a3d0f17ebdec067ffd1d8f86c48c2",
}


def _scene(spec: str, posture: GraspPosture, subject: int, occl: bool, seed: int = 11) -> tuple[SimWorld, Scene, object]:
    world = SimWorld(seed=seed)
    obj = parse_object(spec)
    scene = Scene([obj], self_occlusion=occl).attach(world)
    trial = plan_reach(obj, posture, style=SubjectStyle.draw(subject, 0, seed=seed))
    trial.play(scene)
    return world, scene, trial


def digest_true_distances() -> str:
    h = hashlib.sha256()
    for spec, posture, subject, occl in _REACHES:
        _, scene, trial = _scene(spec, posture, subject, occl)
        for t in np.linspace(trial.t0, trial.close_start_s + trial.close_s, 60):  # type: ignore[attr-defined]
            h.update(np.ascontiguousarray(scene.true_distances(float(t))).tobytes())
    return h.hexdigest()


def digest_batched_rays() -> str:
    h = hashlib.sha256()
    for spec, posture, subject, occl in _REACHES:
        _, scene, trial = _scene(spec, posture, subject, occl)
        times = np.linspace(trial.t0, trial.close_start_s + trial.close_s, 40)  # type: ignore[attr-defined]
        poses = [scene.hand_pose(float(t)) for t in times]
        rot = np.stack([p[0] for p in poses])
        pos = np.stack([p[1] for p in poses])
        q = np.stack([scene.joint_angles(float(t)) for t in times])
        d, t_ray = scene.cast_sensors(scene.sensor_rays(rot, pos, q))
        h.update(np.ascontiguousarray(d).tobytes())
        h.update(np.ascontiguousarray(t_ray).tobytes())
    return h.hexdigest()


def _hash_frame(h: Any, f: Any) -> None:
    """Feed every bit of a ProximityFrame to ``h``: time, distances, validity, status."""
    h.update(np.float64(f.timestamp).tobytes())
    h.update(np.ascontiguousarray(f.distance_mm).tobytes())
    h.update(np.ascontiguousarray(f.valid).tobytes())
    h.update(np.ascontiguousarray(f.status).tobytes())


def digest_sim_proximity() -> str:
    h = hashlib.sha256()
    for spec, posture, subject, occl in _REACHES:
        world, _, _ = _scene(spec, posture, subject, occl)
        with handctl.open_proximity("sim://proximity?seed=5", world=world) as prox:
            for _ in range(180):
                world.advance(0.01)
                _hash_frame(h, prox.read())
    return h.hexdigest()


def digest_sim_vl6180x() -> str:
    h = hashlib.sha256()
    world, _, _ = _scene("MC", GraspPosture.POWER, 0, False)
    with handctl.open_proximity("sim://vl6180x?seed=5", world=world) as prox:
        for _ in range(40):
            _hash_frame(h, prox.read())
    return h.hexdigest()


@pytest.mark.parametrize("name", sorted(RECORDED))
def test_output_equals_the_hash_recorded_on_main(name: str) -> None:
    assert globals()[f"digest_{name}"]() == RECORDED[name]


if __name__ == "__main__":  # prints the digests (how RECORDED was filled in)
    for key in sorted(RECORDED):
        print(f'    "{key}": "{globals()[f"digest_{key}"]()}",')
