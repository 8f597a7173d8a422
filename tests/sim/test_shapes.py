"""Analytic obstacle sensing (ShapeTable, World.nearby_obstacles_at) against the analytic
reference of tests/conftest.py and against PyBullet's closest points."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.conftest import analytic_distances, make_block_scene
from tests.sim.test_world import _tiny_scene, _unit_cube_obj
from uav_env.scenario.scene import Box, Cylinder, DynamicObstacle, Mesh, Scene
from uav_env.sim.world import World

# PyBullet's narrowphase answers within a millimetre of the analytic distance (test_world.py)
TOL = 2e-3
K = 6


def _moving_scene() -> Scene:
    """The block scene with movers of every motion kind, yawed boxes among them."""
    base = make_block_scene(3)
    dynamic = (
        *base.dynamic,
        DynamicObstacle(Box((40.0, 30.0, 6.0), (4.0, 2.0, 3.0), 0.7), (1.5, -0.5, 0.0), "bounce"),
        DynamicObstacle(
            Cylinder((100.0, 20.0, 5.0), 1.5, 8.0),
            (0.0, 2.0, 0.0),
            "waypoints",
            ((100.0, 50.0, 5.0), (120.0, 50.0, 8.0)),
        ),
    )
    return dataclasses.replace(base, dynamic=dynamic)


def _points(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform([0, -5, -2], [150, 65, 22], (n, 3))


def test_analytic_hits_are_the_exact_distances_and_surface_points() -> None:
    scene = _moving_scene()
    world = World(scene)
    q = _points(3000, 0)
    t = 13.7
    hits = world.nearby_obstacles_at(q[None], [t], 5.0, K)
    d, pt, ids = hits.distance[0], hits.point[0], hits.obstacle_id[0]
    ref = analytic_distances(scene, q, t)  # (obstacles, M), an independent formula
    order = np.sort(np.where(ref <= 5.0, ref, np.inf), axis=0)[:K].T
    np.testing.assert_allclose(d, order, rtol=0, atol=1e-9)
    found = np.isfinite(d)
    # the sample exercises empty, single and multiple slots, outside and inside points
    assert found[:, 0].sum() > 500 and found[:, 1].sum() > 100 and (d[found] < 0).sum() > 20
    np.testing.assert_array_equal(ids >= 0, found)
    # each point lies on its obstacle's surface, |d| from the query point
    rows, slots = np.nonzero(found)
    on = analytic_distances(scene, pt[rows, slots], t)[ids[rows, slots], np.arange(len(rows))]
    np.testing.assert_allclose(on, 0.0, atol=1e-9)
    gap = np.linalg.norm(q[rows] - pt[rows, slots], axis=1)
    np.testing.assert_allclose(gap, np.abs(d[rows, slots]), atol=1e-9)
    # outside, the normal points from the surface point to the query point
    out = d[rows, slots] > 1e-6
    expect = (q[rows] - pt[rows, slots])[out] / d[rows, slots][out, None]
    np.testing.assert_allclose(hits.normal[0][rows, slots][out], expect, atol=1e-9)
    # the movers' velocities at time t, zero for static obstacles
    n_static = len(scene.static)
    for i, s in zip(rows, slots, strict=True):
        o = ids[i, s]
        want = (
            np.zeros(3) if o < n_static
            else scene.dynamic[o - n_static].state_at(t, scene.bounds_min, scene.bounds_max)[1]
        )  # fmt: skip
        np.testing.assert_array_equal(hits.velocity[0][i, s], want)
    world.close()


@pytest.mark.parametrize("t", [0.0, 21.35])
def test_analytic_hits_agree_with_pybullet_to_two_millimetres(t: float) -> None:
    scene = _moving_scene()
    world = World(scene)
    q = _points(2000, 1)
    world.set_time(t)
    bullet = world.nearby_obstacles(q, 5.0, K)
    ours = world.nearby_obstacles_at(q[None], [t], 5.0, K)
    assert world.time == t  # the analytic query neither reads nor moves the world's clock
    d_b, d_a = bullet.distance, ours.distance[0]
    # slot by slot, away from the sensing radius (where 2 mm may put an obstacle in or out)
    clear = np.all(np.abs(np.where(np.isfinite(d_a), d_a, 0.0) - 5.0) > TOL, axis=1)
    np.testing.assert_array_equal(np.isfinite(d_b[clear]), np.isfinite(d_a[clear]))
    both = np.isfinite(d_b) & np.isfinite(d_a)
    np.testing.assert_allclose(d_a[both], d_b[both], rtol=0, atol=TOL)
    same = both & (bullet.obstacle_id == ours.obstacle_id[0])
    assert same.sum() > 0.99 * both.sum()  # slots differ only where two obstacles near-tie
    np.testing.assert_allclose(ours.point[0][same], bullet.point[same], rtol=0, atol=TOL)
    np.testing.assert_array_equal(ours.velocity[0][same], bullet.velocity[same])
    world.close()


def test_missions_at_their_own_clocks_answer_as_each_alone() -> None:
    world = World(_moving_scene())
    rng = np.random.default_rng(2)
    q = rng.uniform([0, 0, 0], [150, 60, 20], (5, 7, 3))
    times = np.array([0.0, 3.2, 3.2, 40.05, 111.0])
    together = world.nearby_obstacles_at(q, times, 4.0, K)
    for t in range(len(times)):
        alone = world.nearby_obstacles_at(q[t : t + 1], times[t : t + 1], 4.0, K)
        for name, a, b in zip(together._fields, together, alone, strict=True):
            np.testing.assert_array_equal(a[t], b[0], err_msg=name)
    # and the clocks matter: the movers are elsewhere at another time
    moved = world.nearby_obstacles_at(q, times + 5.0, 4.0, K)
    assert not np.array_equal(moved.distance, together.distance, equal_nan=True)
    world.close()


def test_meshes_are_asked_of_pybullet_and_merged_by_distance(tmp_path) -> None:  # type: ignore[no-untyped-def]
    cube = Mesh(_unit_cube_obj(tmp_path), scale=(4.0, 4.0, 4.0), position=(8.0, 8.0, 8.0))
    box = Box((15.0, 10.0, 10.0), (2.0, 2.0, 2.0))
    world = World(_tiny_scene(static=(cube, box)))
    q = np.array([[[12.8, 10.0, 10.0], [5.0, 10.0, 10.0], [10.0, 10.0, 17.0]]])
    hits = world.nearby_obstacles_at(q, [0.0], 6.0, 2)
    # between the cube ([8, 12]^3, mesh 0) and the box ([14, 16] x [9, 11]^2, obstacle 1)
    np.testing.assert_array_equal(hits.obstacle_id[0], [[0, 1], [0, -1], [0, -1]])
    np.testing.assert_allclose(hits.distance[0][:, 0], [0.8, 3.0, 5.0], atol=TOL)
    assert hits.distance[0][0, 1] == pytest.approx(1.2)  # the box, analytic
    bullet = world.nearby_obstacles(q[0], 6.0, 2)
    np.testing.assert_array_equal(bullet.obstacle_id, hits.obstacle_id[0])
    np.testing.assert_allclose(bullet.distance[:, 0], hits.distance[0][:, 0], atol=TOL)
    world.close()


def test_bad_queries_are_named() -> None:
    world = World(_moving_scene())
    q = np.zeros((2, 3, 3))
    with pytest.raises(ValueError, match=r"points: expected shape \(T, M, 3\)"):
        world.nearby_obstacles_at(q[0], [0.0], 1.0, 1)
    with pytest.raises(ValueError, match="times: expected 2 finite clocks"):
        world.nearby_obstacles_at(q, [0.0], 1.0, 1)
    with pytest.raises(ValueError, match="times: expected 2 finite clocks"):
        world.nearby_obstacles_at(q, [0.0, np.nan], 1.0, 1)
    bad = q.copy()
    bad[1, 2, 0] = np.inf
    with pytest.raises(ValueError, match=r"points\[5\]: not finite"):
        world.nearby_obstacles_at(bad, [0.0, 0.0], 1.0, 1)
    with pytest.raises(ValueError, match="radius"):
        world.nearby_obstacles_at(q, [0.0, 0.0], -1.0, 1)
    with pytest.raises(ValueError, match="k: must be"):
        world.nearby_obstacles_at(q, [0.0, 0.0], 1.0, 0)
    world.close()
