"""The scene's optimised ray casting against the straightforward code it replaced, bit for bit.

The reference (:mod:`handctl.cli.experiments.raycast_reference`) is main's code before the
speed work, copied; it reads only the scene's public description. Every comparison here is
``np.array_equal`` (not approximate): the P2GI training data are hashed, so "within 1e-15"
would still be a regression. Inputs are random joint vectors (inside and outside the
limits), hand poses aimed at random scenes of spheres, capped cylinders, boxes and
composites in any orientation, with and without self-occlusion, several cone sizes, and
rays exactly parallel to an axis or a face.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from handctl.cli.experiments.raycast_reference import (
    ReferenceScene,
    reference_cast,
    reference_cast_sensors,
    reference_forward,
    reference_true_distances,
    reference_true_distances_by_sensor,
)
from handctl.hands.frames import matrix_from_quat
from handctl.hands.kinematics import default_kinematics
from handctl.sim import SimWorld
from handctl.sim.scene import (
    Box,
    Cylinder,
    GraspPosture,
    Scene,
    SceneObject,
    SensorRays,
    Sphere,
    SubjectStyle,
    parse_object,
    plan_reach,
)

KIN = default_kinematics()


class _OwnSphere(Sphere):
    """A primitive kind the stacked casters do not know: cast through its own method."""


def _random_rot(rng: np.random.Generator) -> np.ndarray:
    return Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()


def _random_part(rng: np.random.Generator, centre: np.ndarray) -> Sphere | Cylinder | Box:
    kind = int(rng.integers(3))
    upright = rng.random() < 0.3  # axis-aligned parts: rays parallel to faces and axes happen
    rot = np.eye(3) if upright else _random_rot(rng)
    pos = centre + rng.normal(0.0, 0.04, 3)
    if kind == 0:
        return Sphere(radius=float(rng.uniform(0.005, 0.05)), rot=rot, pos=pos)
    if kind == 1:
        return Cylinder(radius=float(rng.uniform(0.003, 0.05)), height=float(rng.uniform(0.01, 0.25)), rot=rot, pos=pos)
    size = tuple(float(v) for v in rng.uniform(0.001, 0.2, 3))
    return Box(size=size, rot=rot, pos=pos)  # type: ignore[arg-type]


def _random_scene(rng: np.random.Generator, *, occlusion: bool, cone_rays: int = 6, angle: float = 25.0) -> Scene:
    centre = np.array([0.3, 0.0, 0.05])
    objects = [SceneObject(f"o{i}", tuple(_random_part(rng, centre) for _ in range(int(rng.integers(1, 4)))))
               for i in range(int(rng.integers(0, 4)))]
    return Scene(objects, table_z=float(rng.uniform(-0.15, 0.05)), self_occlusion=occlusion,
                 cone_rays=cone_rays, cone_angle_deg=angle)


def _random_joints(rng: np.random.Generator, n: int, *, beyond: float = 0.0) -> np.ndarray:
    span = KIN.upper - KIN.lower
    return rng.uniform(KIN.lower - beyond * span, KIN.upper + beyond * span, (n, 16))


def _random_poses(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    rot = Rotation.random(n, random_state=int(rng.integers(2**31))).as_matrix()
    pos = np.array([0.3, 0.0, 0.05]) + rng.normal(0.0, 0.08, (n, 3))
    rot[: n // 8] = np.eye(3)  # identity poses: cone centres exactly along axes in some links
    return rot, pos


def test_forward_kinematics_equals_the_chain_built_joint_by_joint() -> None:
    rng = np.random.default_rng(101)
    for q in (_random_joints(rng, 300, beyond=0.5), KIN.zero_pose(), np.zeros(16), _random_joints(rng, 1)[0]):
        got = KIN.forward(q)
        rot, pos = reference_forward(KIN, q)
        assert np.array_equal(got.rot, rot) and np.array_equal(got.pos, pos)
    # a non-contiguous batch and a list give the same frames
    qs = _random_joints(rng, 40)
    twice = np.repeat(qs, 2, axis=0)[::2]
    assert np.array_equal(KIN.forward(twice).rot, reference_forward(KIN, qs)[0])
    assert np.array_equal(KIN.forward(list(qs[0])).pos, reference_forward(KIN, qs[0])[1])


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("occlusion", [False, True])
def test_batched_casting_equals_the_reference_on_random_scenes(seed: int, occlusion: bool) -> None:
    rng = np.random.default_rng(1000 + seed)
    cone_rays, angle = [(6, 25.0), (0, 25.0), (3, 40.0), (6, 0.0), (8, 10.0), (6, 25.0)][seed]
    scene = _random_scene(rng, occlusion=occlusion, cone_rays=cone_rays, angle=angle)
    ref = ReferenceScene(scene)
    rot, pos = _random_poses(rng, 48)
    q = _random_joints(rng, 48, beyond=0.2)
    d, t = scene.cast_sensors(scene.sensor_rays(rot, pos, q))
    d_ref, t_ref = reference_cast_sensors(ref, rot, pos, q)
    assert np.array_equal(d, d_ref) and np.array_equal(t, t_ref)
    assert np.isfinite(t).any()  # the rays hit something (table at least)
    # one frame at a time, as the fakes call it
    for i in range(0, 48, 7):
        d1, t1 = scene.cast_sensors(scene.sensor_rays(rot[i], pos[i], q[i]))
        assert np.array_equal(d1[0], d_ref[i]) and np.array_equal(t1[0], t_ref[i])


def test_a_long_batch_cast_in_chunks_equals_the_reference() -> None:
    """Batches longer than a chunk (forward kinematics, ray bundles and casting each go
    through them in pieces) give every frame the values it has on its own."""
    rng = np.random.default_rng(77)
    scene = _random_scene(rng, occlusion=False)
    while not scene.objects:
        scene = _random_scene(rng, occlusion=False)
    ref = ReferenceScene(scene)
    rot, pos = _random_poses(rng, 230)
    q = _random_joints(rng, 230)
    d, t = scene.cast_sensors(scene.sensor_rays(rot, pos, q))
    d_ref, t_ref = reference_cast_sensors(ref, rot, pos, q)
    assert np.array_equal(d, d_ref) and np.array_equal(t, t_ref)
    got = KIN.forward(q)
    assert np.array_equal(got.rot, reference_forward(KIN, q)[0]) and np.array_equal(got.pos, reference_forward(KIN, q)[1])


@pytest.mark.parametrize("seed", range(4))
def test_flat_ray_casting_equals_the_reference(seed: int) -> None:
    rng = np.random.default_rng(2000 + seed)
    scene = _random_scene(rng, occlusion=False)
    n = 2000
    o = np.array([0.3, 0.0, 0.05]) + rng.normal(0.0, 0.1, (n, 3))
    d = rng.normal(size=(n, 3))
    d[:100, :2] = 0.0  # along z: a cylinder's axis, a box's faces
    d[100:200, 2] = 0.0
    d[200:210] = [1e-13, 0.0, 1.0]  # components below EPS count as parallel
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    args = (*o.T, *d.T)
    assert np.array_equal(scene.cast(*args), reference_cast(scene, *args))
    for obj in scene.objects:
        one = Scene([obj], table_z=-np.inf)  # no table
        assert np.array_equal(obj.cast(*args), reference_cast(one, *args))


@pytest.mark.parametrize("seed", range(4))
def test_bundles_with_rays_parallel_to_faces_and_axes_equal_the_reference(seed: int) -> None:
    """Hand-made bundles through the stacked casters, including the rays that send a stack
    back to the per-ray functions (a direction component below EPS, a ray along an axis)."""
    rng = np.random.default_rng(3000 + seed)
    upright = [Sphere(radius=0.03, pos=np.array([0.3, 0.0, 0.0])),
               Cylinder(radius=0.03, height=0.1, pos=np.array([0.3, 0.05, 0.0])),
               Box(size=(0.05, 0.04, 0.1), pos=np.array([0.3, -0.05, 0.0])),
               _OwnSphere(radius=0.02, pos=np.array([0.25, 0.0, 0.05]))]
    scene = Scene([SceneObject("upright", tuple(upright)), *_random_scene(rng, occlusion=False).objects],
                  table_z=-0.02)
    b, s, c = 3, 5, 4
    org = np.array([0.3, 0.0, 0.05])[:, None, None] + rng.normal(0.0, 0.06, (3, b, s))
    d = rng.normal(size=(3, c, b, s))
    if seed % 2:  # every bundle of this seed has exact axis / face parallels in it
        d[:2, 0] = 0.0  # along z: the cylinder's axis, parallel to four faces of the box
        d[2, 1] = 0.0  # parallel to the caps, the table and the box's top
        d[0, 2, 0] = 1e-13  # below EPS
    d /= np.linalg.norm(d, axis=0, keepdims=True)
    _, t = scene.cast_sensors(SensorRays.bundle(org, d))
    shape = (b, s, c)
    flat = [np.broadcast_to(org[i][..., None], shape).reshape(-1) for i in range(3)]
    flat += [np.ascontiguousarray(d[i].transpose(1, 2, 0)).reshape(-1) for i in range(3)]
    ref = reference_cast(scene, *flat).reshape(shape)
    assert np.array_equal(t, ref)
    assert np.isfinite(ref).sum() > 10


@pytest.mark.parametrize("spec,posture,occlusion", [("MC", GraspPosture.POWER, False),
                                                    ("jar", GraspPosture.PRECISION, True),
                                                    ("card", GraspPosture.LATERAL, False),
                                                    ("SS", GraspPosture.POWER, True)])
def test_true_distances_over_a_reach_equal_both_references(spec: str, posture: GraspPosture, occlusion: bool) -> None:
    obj = parse_object(spec)
    scene = Scene([obj], self_occlusion=occlusion).attach(SimWorld(seed=7))
    trial = plan_reach(obj, posture, style=SubjectStyle.draw(1, 0, seed=7))
    trial.play(scene)
    ref = ReferenceScene(scene)
    for t in np.linspace(trial.t0, trial.close_start_s + trial.close_s, 30):
        got = scene.true_distances(float(t))
        assert np.array_equal(got, reference_true_distances(ref, float(t)))
        if not occlusion:
            assert np.array_equal(got, reference_true_distances_by_sensor(ref, float(t)))


def test_a_scene_without_world_or_objects_equals_the_reference() -> None:
    scene = Scene([], table_z=-0.05)
    ref = ReferenceScene(scene)
    assert np.array_equal(scene.true_distances(0.0), reference_true_distances(ref, 0.0))
    scene.objects.append(parse_object("box:l=60,w=60,h=300", table_z=-0.05).placed(np.eye(3), [-0.35, 0.0, 0.0]))
    assert np.array_equal(scene.true_distances(0.0), reference_true_distances(ref, 0.0))


def test_repeated_poses_and_joints_reuse_nothing_stale() -> None:
    """A hand holding still reuses its kinematics and its orientation's rotation; a change
    of either (however small) is seen, and what the scene hands out stays the caller's."""
    world = SimWorld(seed=3)
    scene = Scene([parse_object("MC")]).attach(world)
    ref = ReferenceScene(scene)
    q = scene.posture.copy()
    scene.script = lambda t: q
    base = world.wrist_path
    for step in range(6):
        t = 0.1 * step
        if step == 3:
            q = q.copy()
            q[5] = np.nextafter(q[5], 1.0)  # one ulp: a new joint vector
        if step == 4:
            world.wrist_path = lambda t: (base(t)[0], Rotation.from_euler("z", 1e-9).as_quat())
        assert np.array_equal(scene.true_distances(t), reference_true_distances(ref, t))
    rot, _ = scene.hand_pose(0.0)
    rot[:] = 0.0  # the caller's copy
    assert np.array_equal(scene.true_distances(0.0), reference_true_distances(ref, 0.0))


def test_matrix_from_quat_equals_the_reference_formula() -> None:
    from handctl.cli.experiments.raycast_reference import _matrix_from_quat

    rng = np.random.default_rng(5)
    for q in rng.normal(size=(500, 4)):
        assert np.array_equal(matrix_from_quat(q), _matrix_from_quat(q))
    strided = rng.normal(size=(4, 2))[:, 0]
    assert np.array_equal(matrix_from_quat(strided), _matrix_from_quat(strided))
    assert np.array_equal(matrix_from_quat([0.0, 0.0, 0.0, 2.0]), np.eye(3))
    for other in (np.float32(rng.normal(size=4)), [1, 2, 3, 4]):
        assert np.array_equal(matrix_from_quat(other), _matrix_from_quat(other))
