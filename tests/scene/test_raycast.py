"""Exact ray casting against an independent reference: sphere tracing of signed distance
functions written here from the shapes' parameters (not the library's SDFs)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from handctl.sim.scene import Box, Cylinder, SceneObject, Sphere
from handctl.sim.scene.raycast import ray_halfspace_z


def _sdf_sphere(c: np.ndarray, r: float):
    return lambda p: np.linalg.norm(p - c, axis=-1) - r


def _sdf_cylinder(rot: np.ndarray, pos: np.ndarray, r: float, h: float):
    def f(p: np.ndarray) -> np.ndarray:
        loc = (p - pos) @ rot  # world -> local
        radial = np.sqrt(loc[:, 0] ** 2 + loc[:, 1] ** 2) - r
        axial = np.maximum(-loc[:, 2], loc[:, 2] - h)
        out = np.sqrt(np.maximum(radial, 0) ** 2 + np.maximum(axial, 0) ** 2)
        return out + np.minimum(np.maximum(radial, axial), 0)
    return f


def _sdf_box(rot: np.ndarray, pos: np.ndarray, size: tuple[float, float, float]):
    def f(p: np.ndarray) -> np.ndarray:
        loc = (p - pos) @ rot
        half = np.array(size) / 2
        q = np.abs(loc - np.array([0, 0, half[2]])) - half
        return np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)
    return f


def _sphere_trace(sdf, o: np.ndarray, d: np.ndarray, t_max: float = 1.0, eps: float = 1e-7) -> np.ndarray:
    t = np.zeros(len(o))
    done = np.zeros(len(o), dtype=bool)
    hit = np.zeros(len(o), dtype=bool)
    for _ in range(3000):
        dist = sdf(o + t[:, None] * d)
        newly = ~done & (dist < eps)
        hit |= newly
        done |= newly | (t > t_max)
        if done.all():
            break
        t = np.where(done, t, t + np.maximum(dist, 0.0))
    return np.where(hit, t, np.inf)


def _rays(rng: np.random.Generator, n: int, centre: np.ndarray, spread: float) -> tuple[np.ndarray, np.ndarray]:
    o = centre + rng.uniform(-spread, spread, (n, 3))
    aim = centre + rng.normal(0, 0.03, (n, 3))  # most rays point near the object, some miss
    d = aim - o
    d[: n // 10] = rng.normal(size=(n // 10, 3))  # arbitrary directions, incl. ones leaving
    d[n // 10: n // 10 + 20] = np.array([0.0, 0.0, 1.0])  # parallel to an axis / slab
    d[n // 10 + 20: n // 10 + 40] = np.array([1.0, 0.0, 0.0])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return o, d


def _check(obj: SceneObject, sdf, seed: int, n: int = 3000) -> None:
    rng = np.random.default_rng(seed)
    o, d = _rays(rng, n, obj.grasp_center, 0.12)
    start_inside = sdf(o) < 0
    got = obj.cast(o[:, 0], o[:, 1], o[:, 2], d[:, 0], d[:, 1], d[:, 2])
    ref = _sphere_trace(sdf, o, d)
    ref[start_inside] = 0.0
    hit = np.isfinite(ref)
    assert 0.2 * n < hit.sum() < 0.95 * n  # the ray set exercises both hits and misses
    # grazing rays can be missed by sphere tracing: compare where the reference is decisive
    assert np.all(np.isfinite(got[hit]))
    np.testing.assert_allclose(got[hit], ref[hit], atol=1e-5)  # 10 um; tracing stalls near grazing
    miss = ~hit
    wrong = np.isfinite(got[miss])
    # a ray the reference misses but the exact caster hits must be a grazing one
    if wrong.any():
        p = o[miss][wrong] + got[miss][wrong, None] * d[miss][wrong]
        assert np.all(np.abs(sdf(p)) < 1e-6)
        assert wrong.sum() < 0.01 * n


@pytest.mark.parametrize("seed", [1, 2])
def test_sphere_matches_sphere_tracing(seed: int) -> None:
    s = Sphere(radius=0.03, pos=np.array([0.3, 0.05, 0.02]))
    _check(SceneObject("s", (s,)), _sdf_sphere(s.center, 0.03), seed)


@pytest.mark.parametrize("seed", [3, 4])
def test_oriented_cylinder_matches_sphere_tracing(seed: int) -> None:
    rot = Rotation.from_euler("xyz", [0.4, -0.7, 1.1]).as_matrix()
    pos = np.array([0.35, -0.02, 0.05])
    c = Cylinder(radius=0.025, height=0.12, rot=rot, pos=pos)
    _check(SceneObject("c", (c,)), _sdf_cylinder(rot, pos, 0.025, 0.12), seed)


@pytest.mark.parametrize("seed", [5, 6])
def test_oriented_box_matches_sphere_tracing(seed: int) -> None:
    rot = Rotation.from_euler("zyx", [0.9, 0.3, -0.5]).as_matrix()
    pos = np.array([0.3, 0.0, 0.0])
    b = Box(size=(0.08, 0.01, 0.12), rot=rot, pos=pos)
    _check(SceneObject("b", (b,)), _sdf_box(rot, pos, (0.08, 0.01, 0.12)), seed)


def test_composite_matches_the_union_of_its_parts() -> None:
    rot = Rotation.from_euler("x", 0.2).as_matrix()
    pos = np.array([0.3, 0.0, 0.0])
    parts = (Cylinder(radius=0.036, height=0.095, pos=pos), Cylinder(radius=0.004, height=0.17, rot=rot, pos=pos))
    sdfs = [_sdf_cylinder(np.eye(3), pos, 0.036, 0.095), _sdf_cylinder(rot, pos, 0.004, 0.17)]
    _check(SceneObject("pencil", parts), lambda p: np.minimum(sdfs[0](p), sdfs[1](p)), 7)


def test_axis_parallel_rays_inside_and_outside_a_cylinder() -> None:
    c = Cylinder(radius=0.02, height=0.1)
    o = np.array([[0.0, 0.0, -0.05], [0.03, 0.0, -0.05], [0.0, 0.0, 0.05], [0.0, 0.0, 0.2]])
    d = np.tile([0.0, 0.0, 1.0], (4, 1))
    t = c.cast(*o.T, *d.T)
    np.testing.assert_allclose(t, [0.05, np.inf, 0.0, np.inf])


def test_table_is_a_solid_half_space() -> None:
    oz = np.array([0.1, 0.1, -0.01, 0.1])
    dz = np.array([-1.0, -0.5, -1.0, 0.5])
    np.testing.assert_allclose(ray_halfspace_z(oz, dz, 0.0), [0.1, 0.2, 0.0, np.inf])


def test_the_benchmark_reference_gives_the_same_distances_bit_for_bit():
    from handctl.cli.experiments.raycast_reference import ReferenceScene, reference_true_distances_by_sensor
    from handctl.sim import SimWorld
    from handctl.sim.scene import GraspPosture, Scene, SubjectStyle, parse_object, plan_reach

    obj = parse_object("MC")
    scene = Scene([obj], table_z=0.0).attach(SimWorld(seed=0))
    trial = plan_reach(obj, GraspPosture.POWER, style=SubjectStyle.draw(0, 0, seed=0))
    trial.play(scene)
    ref = ReferenceScene(scene)
    for t in np.linspace(trial.t0, trial.close_start_s + trial.close_s, 25):
        np.testing.assert_array_equal(reference_true_distances_by_sensor(ref, float(t)), scene.true_distances(float(t)))


# -- the straightforward version, kept as the reference of the fast paths -----------------
# (handctl.sim.scene.raycast before its fast paths for rays with no parallel / axial
# component: every ray through every mask). The library's result must equal it bit for bit.
RAY_EPS = 1e-12
F = np.ndarray


def _ref_slab(o: F, d: F, lo: float, hi: float) -> tuple[F, F]:
    """Entry and exit ``t`` of the slab ``lo <= o + t d <= hi`` (parallel rays handled)."""
    par = np.abs(d) < RAY_EPS
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.where(par, 1.0, d)
    t1 = (lo - o) * inv
    t2 = (hi - o) * inv
    inside = (o >= lo) & (o <= hi)
    enter = np.where(par, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    leave = np.where(par, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    return enter, leave


def _ref_interval_hit(enter: F, leave: F) -> F:
    return np.where((enter <= leave) & (leave >= 0.0), np.maximum(enter, 0.0), np.inf)


def ref_ray_capped_cylinder(px: F, py: F, pz: F, dx: F, dy: F, dz: F, r: float, h: float) -> F:
    """Solid cylinder ``x^2 + y^2 <= r^2, 0 <= z <= h`` in its own frame (rays already
    transformed into it): the side interval intersected with the cap slab."""
    a = dx * dx + dy * dy
    b = px * dx + py * dy
    k = px * px + py * py - r * r
    disc = b * b - a * k
    axial = a < RAY_EPS
    root = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_a = 1.0 / np.where(axial, 1.0, a)
    s_enter = (-b - root) * inv_a
    s_leave = (-b + root) * inv_a
    miss_side = ~axial & (disc < 0.0)
    # a ray along the axis is inside the side surface for all t, or never
    s_enter = np.where(axial, np.where(k <= 0.0, -np.inf, np.inf), np.where(miss_side, np.inf, s_enter))
    s_leave = np.where(axial, np.where(k <= 0.0, np.inf, -np.inf), np.where(miss_side, -np.inf, s_leave))
    c_enter, c_leave = _ref_slab(pz, dz, 0.0, h)
    return _ref_interval_hit(np.maximum(s_enter, c_enter), np.minimum(s_leave, c_leave))


def ref_ray_box(px: F, py: F, pz: F, dx: F, dy: F, dz: F, lo: tuple[float, float, float],
                hi: tuple[float, float, float]) -> F:
    """Solid axis-aligned box ``lo <= p <= hi`` in its own frame: the slab method."""
    ex, lx = _ref_slab(px, dx, lo[0], hi[0])
    ey, ly = _ref_slab(py, dy, lo[1], hi[1])
    ez, lz = _ref_slab(pz, dz, lo[2], hi[2])
    return _ref_interval_hit(np.maximum(np.maximum(ex, ey), ez), np.minimum(np.minimum(lx, ly), lz))


def _edge_rays(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    o = rng.normal(0.0, 0.05, (n, 3))
    d = rng.normal(size=(n, 3))
    d[: n // 8, :2] = 0.0  # along the axis (cylinder) / parallel to x and y slabs
    d[n // 8: n // 4, 2] = 0.0  # parallel to the caps / z slab
    d[n // 4: n // 4 + 5, 2] = 1e-13  # below EPS: taken as parallel
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o[: n // 16, :2] = 0.0  # some start on the axis, inside
    return (*o.T, *d.T)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("edge", [False, True])
def test_fast_paths_equal_the_straightforward_version_bit_for_bit(seed, edge):
    from handctl.sim.scene.raycast import ray_box, ray_capped_cylinder

    rng = np.random.default_rng(seed)
    if edge:
        rays = _edge_rays(rng, 400)
    else:  # generic rays: the fast paths are taken
        o = rng.normal(0.0, 0.08, (400, 3))
        d = rng.normal(size=(400, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        rays = (*o.T, *d.T)
    np.testing.assert_array_equal(ray_capped_cylinder(*rays, 0.025, 0.12), ref_ray_capped_cylinder(*rays, 0.025, 0.12))
    lo, hi = (-0.02, -0.03, 0.0), (0.02, 0.03, 0.05)
    np.testing.assert_array_equal(ray_box(*rays, lo, hi), ref_ray_box(*rays, lo, hi))
