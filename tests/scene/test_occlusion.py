"""The hand occludes (and is seen by) its own sensors, never the link a sensor sits on."""

from __future__ import annotations

import numpy as np

from handctl.sim.scene import Scene, default_kinematics


def _distances(scene: Scene, q: np.ndarray) -> np.ndarray:
    d, _ = scene.cast_sensors(scene.sensor_rays(np.eye(3), np.array([0.0, 0.0, 1.0]), q))
    return d[0]


def test_flat_open_hand_sees_only_its_thumb_side_and_never_its_own_links() -> None:
    scene = Scene([], table_z=-10.0, self_occlusion=True)  # the table is far away: anything near is the hand
    d = _distances(scene, default_kinematics().zero_pose())
    near = [n for n, x in zip(scene.sensor_names, d) if x < 0.2]
    # the flat thumb lies beside the palm with its palmar face toward the index base; every
    # other sensor starts on its own link's surface and must not see that link (t = 0)
    assert near == ["thumb_proximal"]
    assert np.all(d > 0.05)


def test_a_thumb_across_the_palm_is_seen_by_the_finger_sensors() -> None:
    k = default_kinematics()
    q = k.zero_pose()
    q[1:4] = [0.9, 0.9, 0.6]  # index curls over the palm
    q[12:16] = [1.396, 0.6, 0.6, 0.6]  # thumb opposed, in front of the palm
    seen = _distances(Scene([], table_z=-10.0, self_occlusion=True), q)
    blind = _distances(Scene([], table_z=-10.0), q)  # the default: objects and table only
    assert np.all(blind > 1.0)
    hits = seen < 0.2
    assert hits.sum() >= 3 and np.all(seen[hits] > 0.0)


def test_hand_occluder_casting_matches_the_tested_primitives() -> None:
    """The batched box/sphere pass equals casting each link as a separate (sphere-tracing
    tested) Box or Sphere, at random joint angles and hand poses."""
    from scipy.spatial.transform import Rotation

    from handctl.sim.scene import Box, Sphere

    k = default_kinematics()
    scene = Scene([], table_z=-10.0, self_occlusion=True)
    occ = scene._occluders
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = rng.uniform(k.lower, k.upper)
        rot = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
        pos = rng.normal(size=3) * 0.1
        rays = scene.sensor_rays(rot, pos, q)
        flat = [a.reshape(1, -1) for a in rays.flat()]
        got = occ.cast(rays.frames, rays.rot, rays.pos, *flat)[0]
        fr = k.forward(q)
        ref = np.full(got.shape, np.inf)
        ox, oy, oz, dx, dy, dz = (a[0] for a in flat)
        # the same visibility: a sensor does not see the link it sits on
        for kk, (f, link, centre, half) in enumerate(zip(occ.box_finger, occ.box_frame, occ.box_centre, occ.box_half)):
            r_w = rot @ fr.rot[0, f, link]
            c_w = rot @ (fr.pos[0, f, link] + fr.rot[0, f, link] @ centre) + pos
            box = Box(size=tuple(2 * half), rot=r_w, pos=c_w - r_w[:, 2] * half[2])
            ref = np.minimum(ref, np.where(occ._vis_box[kk], box.cast(ox, oy, oz, dx, dy, dz), np.inf))
        palm = Box(size=tuple(k.palm_size_m), rot=rot, pos=rot @ k.palm_center_m + pos - rot[:, 2] * k.palm_size_m[2] / 2)
        ref = np.minimum(ref, palm.cast(ox, oy, oz, dx, dy, dz))
        for f in range(4):
            tip = rot @ fr.pos[0, f, 4] + pos
            t_tip = Sphere(radius=k.tip_radius_m, pos=tip - np.array([0, 0, k.tip_radius_m])).cast(ox, oy, oz, dx, dy, dz)
            ref = np.minimum(ref, np.where(occ._vis_tip[f], t_tip, np.inf))
        mismatch = np.isinf(got) != np.isinf(ref)
        assert not mismatch.any(), (got[mismatch], ref[mismatch])
        np.testing.assert_allclose(got, ref, atol=1e-12)
        assert np.isfinite(ref).sum() > 20
