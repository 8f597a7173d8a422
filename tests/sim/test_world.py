"""World: PyBullet answers against analytic geometry, isolation, pickling, leaks."""

from __future__ import annotations

import copy
import dataclasses
import gc
import math
import pickle
from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from tests.conftest import analytic_distances, make_block_scene
from uav_env.scenario.scene import Box, Cylinder, DynamicObstacle, Formation, Mesh, Scene
from uav_env.sim import world as world_module
from uav_env.sim.geometry import (
    box_primitive,
    box_signed_distance,
    cylinder_primitive,
    cylinder_signed_distance,
    primitive_signed_distance,
)
from uav_env.sim.world import SegmentStatus, World

# PyBullet's narrowphase answers within a millimetre of the analytic distance here.
TOL = 2e-3
TOL_PENETRATION = 5e-3


def _tiny_scene(static: tuple = (), dynamic: tuple = ()) -> Scene:  # type: ignore[type-arg]
    return Scene(
        name="tiny",
        bounds_min=(0.0, 0.0, 0.0),
        bounds_max=(20.0, 20.0, 20.0),
        start=(1.0, 1.0, 1.0),
        goal=(19.0, 19.0, 1.0),
        formation=Formation(((1.0, 1.0, 1.0),), ((0.0, 0.0, 0.0),)),
        static=static,
        dynamic=dynamic,
    )


@pytest.fixture()
def world(block_scene: Scene):  # type: ignore[no-untyped-def]
    w = World(block_scene)
    yield w
    w.close()


def test_closest_distances_match_analytic(world: World, block_scene: Scene) -> None:
    rng = np.random.default_rng(1)
    pts = rng.uniform([0, 0, 0], [150, 60, 20], (3000, 3))
    hits = world.closest_obstacles(pts, radius=5.0)
    ref_all = analytic_distances(block_scene, pts)
    ref = ref_all.min(axis=0)
    within = ref <= 5.0 - TOL
    beyond = ref > 5.0 + TOL
    assert within.sum() > 500 and beyond.sum() > 500  # the sample exercises both cases
    np.testing.assert_allclose(hits.distance[within], ref[within], atol=TOL)
    assert np.all(np.isinf(hits.distance[beyond]))
    assert np.all(hits.obstacle_id[beyond] == -1)
    # the reported point lies on the reported obstacle's surface, at the reported distance
    ok = within & (hits.distance > 0.05)
    np.testing.assert_allclose(
        np.linalg.norm(pts[ok] - hits.point[ok], axis=1), hits.distance[ok], atol=TOL
    )
    surf = analytic_distances(block_scene, hits.point[ok])
    np.testing.assert_allclose(surf[hits.obstacle_id[ok], np.arange(ok.sum())], 0.0, atol=TOL)
    # normals point from the obstacle to the query point
    expect = (pts[ok] - hits.point[ok]) / hits.distance[ok, None]
    np.testing.assert_allclose(hits.normal[ok], expect, atol=1e-2)


def test_clearance_is_the_analytic_distance_capped_at_the_radius(
    world: World, block_scene: Scene
) -> None:
    # boxes and cylinders: exactly the analytic signed distance, inside points included, and
    # PyBullet's closest points agree with it within its tolerance
    rng = np.random.default_rng(4)
    pts = np.concatenate(
        [rng.uniform([0, 0, 0], [150, 60, 20], (2000, 3)), [s.center for s in block_scene.static]]
    )
    ref = analytic_distances(block_scene, pts).min(axis=0)
    for radius in (0.5, 5.0, math.inf):
        got = world.clearance(pts, radius=radius)
        np.testing.assert_allclose(got, np.minimum(ref, radius), rtol=0.0, atol=1e-9)
    hits = world.closest_obstacles(pts, radius=5.0).distance
    seen = np.isfinite(hits) & (ref > 0.05)
    assert seen.sum() > 500
    np.testing.assert_allclose(world.clearance(pts, 5.0)[seen], hits[seen], atol=TOL)


def test_inside_points_have_negative_distance(world: World, block_scene: Scene) -> None:
    centres = np.array([s.center for s in block_scene.static])
    d = world.clearance(centres, radius=5.0)
    assert np.all(d < 0)
    assert np.all(world.contains(centres))
    ref = analytic_distances(block_scene, centres).min(axis=0)
    # penetration depths come from Bullet's EPA, a few mm off on cylinders
    np.testing.assert_allclose(d, ref, atol=TOL_PENETRATION)


def test_nearby_obstacles_sorted_and_per_obstacle(world: World, block_scene: Scene) -> None:
    rng = np.random.default_rng(2)
    pts = rng.uniform([0, 0, 0], [150, 60, 20], (400, 3))
    hits = world.nearby_obstacles(pts, radius=8.0, k=3)
    assert hits.distance.shape == (400, 3) and hits.point.shape == (400, 3, 3)
    ref = analytic_distances(block_scene, pts)
    order = np.sort(np.where(ref <= 8.0, ref, np.inf), axis=0)[:3].T
    fin = np.isfinite(order) & (order < 8.0 - TOL)
    np.testing.assert_allclose(hits.distance[fin], order[fin], atol=TOL)
    finite_pairs = np.isfinite(hits.distance[:, 1:])
    gaps = hits.distance[:, 1:][finite_pairs] - hits.distance[:, :-1][finite_pairs]
    assert np.all(gaps >= 0)
    ids = hits.obstacle_id
    for row in ids:
        real = row[row >= 0]
        assert len(set(real.tolist())) == len(real)


def test_dynamic_obstacle_moves_and_reports_velocity() -> None:
    mover = DynamicObstacle(Cylinder((10.0, 2.0, 10.0), 1.0, 20.0), (0.0, 0.5, 0.0))
    w = World(_tiny_scene(dynamic=(mover,)))
    q = np.array([[10.0, 10.0, 10.0]])
    assert np.isinf(w.closest_obstacles(q, 5.0).distance[0])
    w.step(10.0)  # centre at y = 7, surface at y = 8
    h = w.closest_obstacles(q, 5.0)
    assert h.distance[0] == pytest.approx(2.0, abs=TOL)
    np.testing.assert_allclose(h.velocity[0], [0.0, 0.5, 0.0])
    assert w.time == pytest.approx(10.0)
    w.reset()
    assert np.isinf(w.closest_obstacles(q, 5.0).distance[0])
    w.close()


def test_segments_match_dense_sampling(world: World, block_scene: Scene) -> None:
    rng = np.random.default_rng(3)
    a = rng.uniform([0, 0, 0], [150, 60, 20], (1500, 3))
    d = rng.normal(size=(1500, 3))
    b = a + 2.0 * d / np.linalg.norm(d, axis=1)[:, None]
    free = world.segments_free(a, b, margin=0.8)
    s = np.linspace(0.0, 1.0, 401)
    clear = np.array(
        [
            analytic_distances(block_scene, a[i] + s[:, None] * (b[i] - a[i])).min()
            for i in range(len(a))
        ]
    )
    decided = np.abs(clear - 0.8) > 0.02  # away from the 5 mm sampling / quantum ambiguity
    assert (~free).sum() > 50 and free.sum() > 50
    np.testing.assert_array_equal(free[decided], clear[decided] >= 0.8)
    single = np.array([world.segment_free(a[i], b[i], 0.8) for i in range(len(a))])
    np.testing.assert_array_equal(single, free)  # the single-edge fast path is the same test


def test_segment_through_thin_wall_and_long_segments() -> None:
    wall = Box((10.0, 10.0, 10.0), (0.2, 20.0, 20.0))
    w = World(_tiny_scene(static=(wall,)))
    a = np.array([[1.0, 10.0, 10.0], [1.0, 10.0, 10.0], [9.05, 1.0, 10.0]])
    b = np.array([[19.0, 10.0, 10.0], [8.0, 10.0, 10.0], [9.05, 19.0, 10.0]])
    # crosses the wall; stays 1.9 m away; runs parallel 0.85 m from the face (> 0.8 m)
    np.testing.assert_array_equal(w.segments_free(a, b, 0.8), [False, True, True])
    np.testing.assert_array_equal(w.segments_free(a[2:], b[2:], 0.9), [False])
    # a zero-length segment is a point check
    assert w.segment_free([5.0, 5.0, 5.0], [5.0, 5.0, 5.0], 0.8)
    assert not w.segment_free([9.5, 5.0, 5.0], [9.5, 5.0, 5.0], 0.8)
    w.close()


def test_segment_status_is_segment_free_of_the_segment_and_of_its_end(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``segment_status`` answers what ``segment_free(a, b)`` and ``segment_free(b, b)``
    answer, for boxes (yawed), cylinders and a mesh, and the hand cases by name."""
    obj = _unit_cube_obj(tmp_path)
    worlds = [
        World(
            _tiny_scene(
                static=(
                    Box((6.0, 14.0, 10.0), (4.0, 3.0, 6.0), 0.6),
                    Cylinder((14.0, 6.0, 10.0), 1.5, 8.0),
                )
            )
        ),
        World(_tiny_scene(static=(Mesh(obj, (4.0, 4.0, 4.0), (8.0, 8.0, 8.0)),))),
    ]
    rng = np.random.default_rng(5)
    a = rng.uniform(2.0, 18.0, (800, 3))
    d = rng.normal(size=(800, 3))
    b = a + rng.uniform(0.0, 4.0, (800, 1)) * d / np.linalg.norm(d, axis=1)[:, None]
    for w in worlds:
        got = [w.segment_status(a[i], b[i], 0.8) for i in range(len(a))]
        want = [
            SegmentStatus.FREE
            if w.segment_free(a[i], b[i], 0.8)
            else SegmentStatus.END_BLOCKED
            if not w.segment_free(b[i], b[i], 0.8)
            else SegmentStatus.GRAZES
            for i in range(len(a))
        ]
        assert got == want
        assert {SegmentStatus.FREE, SegmentStatus.END_BLOCKED, SegmentStatus.GRAZES} <= set(got)
    wall = World(_tiny_scene(static=(Box((10.0, 10.0, 10.0), (0.2, 20.0, 20.0)),)))
    status = wall.segment_status
    assert status([5.0, 10.0, 10.0], [8.0, 10.0, 10.0], 0.8) == SegmentStatus.FREE
    assert status([5.0, 10.0, 10.0], [9.5, 10.0, 10.0], 0.8) == SegmentStatus.END_BLOCKED
    assert status([5.0, 10.0, 10.0], [15.0, 10.0, 10.0], 0.8) == SegmentStatus.GRAZES
    assert status([9.5, 10.0, 10.0], [5.0, 10.0, 10.0], 0.8) == SegmentStatus.GRAZES  # a in it
    with pytest.raises(ValueError, match=r"^b: not finite"):
        status([5.0, 10.0, 10.0], [math.nan, 10.0, 10.0], 0.8)
    with pytest.raises(ValueError, match=r"^a: expected 3 numbers"):
        status([5.0, 10.0], [8.0, 10.0, 10.0], 0.8)
    with pytest.raises(ValueError, match=r"^margin: must be ≥ 0"):
        status([5.0, 10.0, 10.0], [8.0, 10.0, 10.0], -0.1)
    empty = World(_tiny_scene())
    assert empty.segment_status([1.0, 1.0, 1.0], [2.0, 2.0, 2.0], 0.8) == SegmentStatus.FREE
    for x in (*worlds, wall, empty):
        x.close()


def test_ray_cast_hits_boxes() -> None:
    wall = Box((10.0, 10.0, 10.0), (2.0, 20.0, 20.0))
    w = World(_tiny_scene(static=(wall,)))
    hits = w.ray_cast(
        [[0.0, 10.0, 10.0], [0.0, 10.0, 10.0]], [[20.0, 10.0, 10.0], [5.0, 10.0, 10.0]]
    )
    np.testing.assert_allclose(hits.fraction, [9.0 / 20.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(hits.point[0], [9.0, 10.0, 10.0], atol=1e-6)
    np.testing.assert_allclose(hits.normal[0], [-1.0, 0.0, 0.0], atol=1e-6)
    np.testing.assert_array_equal(hits.obstacle_id, [0, -1])
    # more rays than one pybullet batch
    many = w.ray_cast(
        np.tile([0.0, 10.0, 10.0], (20000, 1)), np.tile([20.0, 10.0, 10.0], (20000, 1))
    )
    assert np.all(many.obstacle_id == 0)
    w.close()


def test_is_free_bounds_and_margin() -> None:
    w = World(_tiny_scene(static=(Box((10.0, 10.0, 10.0), (2.0, 2.0, 2.0)),)))
    pts = [[5.0, 5.0, 5.0], [11.5, 10.0, 10.0], [12.0, 10.0, 10.0], [-1.0, 5.0, 5.0]]
    np.testing.assert_array_equal(w.is_free(pts, 0.8), [True, False, True, False])
    w.close()


def _unit_cube_obj(folder: Path) -> Path:
    """Write the cube [0, 1]³ as ``folder/cube.obj`` (quads, outward faces) and return it."""
    obj = folder / "cube.obj"
    verts = [(x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)]
    faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
    obj.write_text(
        "".join(f"v {x} {y} {z}\n" for x, y, z in verts)
        + "".join("f " + " ".join(map(str, f)) + "\n" for f in faces)
    )
    return obj


def test_mesh_obstacle_distance_and_inside(tmp_path) -> None:  # type: ignore[no-untyped-def]
    obj = _unit_cube_obj(tmp_path)
    mesh = Mesh(obj, scale=(4.0, 4.0, 4.0), position=(8.0, 8.0, 8.0))  # cube [8, 12]^3
    w = World(_tiny_scene(static=(mesh,)))
    d = w.clearance([[5.0, 10.0, 10.0], [10.0, 10.0, 14.5], [10.0, 10.0, 10.0]], radius=6.0)
    np.testing.assert_allclose(d[:2], [3.0, 2.5], atol=TOL)
    assert d[2] < 0  # the winding number marks the inside of the closed mesh
    assert w.contains([[10.0, 10.0, 10.0]])[0]
    assert w.clearance([[10.0, 10.0, 10.0]], radius=0.5)[0] == pytest.approx(-2.0, abs=TOL)
    assert not w.is_free([[10.0, 10.0, 10.0]], 0.8)[0]
    assert not w.segment_free([5.0, 10.0, 10.0], [15.0, 10.0, 10.0], 0.5)
    assert w.segment_free([5.0, 5.0, 10.0], [15.0, 5.0, 10.0], 0.5)
    w.close()


def test_bad_query_input_is_rejected(world: World) -> None:
    with pytest.raises(ValueError, match=r"points\[1\]: not finite"):
        world.closest_obstacles([[1.0, 2.0, 3.0], [np.nan, 0.0, 0.0]], 5.0)
    with pytest.raises(ValueError, match=r"points: expected shape \(M, 3\)"):
        world.closest_obstacles([[1.0, 2.0]], 5.0)
    with pytest.raises(ValueError, match="b: shape"):
        world.segments_free([[0.0, 0.0, 0.0]], [[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]], 0.8)
    with pytest.raises(ValueError, match="margin"):
        world.segments_free([[0.0, 0.0, 0.0]], [[1.0, 1.0, 1.0]], -1.0)
    with pytest.raises(ValueError, match=r"a: not finite"):
        world.segment_free([np.nan, 0.0, 0.0], [1.0, 1.0, 1.0], 0.8)
    with pytest.raises(ValueError, match=r"b: not finite"):
        world.segment_free([0.0, 0.0, 0.0], [1.0, np.inf, 1.0], 0.8)
    with pytest.raises(ValueError, match=r"b: expected 3 numbers, got shape \(2,\)"):
        world.segment_free([0.0, 0.0, 0.0], [1.0, 1.0], 0.8)
    with pytest.raises(ValueError, match=r"a: expected 3 numbers, got shape \(1, 3\)"):
        world.segment_free([[0.0, 0.0, 0.0]], [1.0, 1.0, 1.0], 0.8)
    with pytest.raises(ValueError, match="margin"):
        world.segment_free([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], -1.0)
    with pytest.raises(ValueError, match="k: must be"):
        world.nearby_obstacles([[0.0, 0.0, 0.0]], 5.0, 0)
    with pytest.raises(ValueError, match="radius: must be ≥ 0, got -1"):
        world.nearby_obstacles([[0.0, 0.0, 0.0]], -1.0, 2)
    with pytest.raises(ValueError, match="radius: must be ≥ 0, got -1"):
        world.closest_obstacles([[0.0, 0.0, 0.0]], -1.0)
    with pytest.raises(ValueError, match=r"ends: shape \(2, 3\) differs from origins: \(1, 3\)"):
        world.ray_cast([[0.0, 0.0, 0.0]], [[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]])
    with pytest.raises(ValueError, match="time"):
        world.set_time(float("inf"))


def test_two_worlds_are_isolated() -> None:
    w1 = World(_tiny_scene(static=(Box((10.0, 10.0, 10.0), (2.0, 2.0, 2.0)),)))
    w2 = World(_tiny_scene(static=(Box((15.0, 15.0, 15.0), (2.0, 2.0, 2.0)),)))
    q = [[10.0, 10.0, 13.0]]
    assert w1.clearance(q, 10.0)[0] == pytest.approx(2.0, abs=TOL)
    assert w2.clearance(q, 10.0)[0] == pytest.approx(np.sqrt(33.0), abs=TOL)
    assert w1.client_id != w2.client_id
    w1.close()
    assert w2.clearance(q, 10.0)[0] == pytest.approx(np.sqrt(33.0), abs=TOL)
    w2.close()


def test_pickle_and_copy_round_trip(world: World) -> None:
    pts = np.random.default_rng(4).uniform([0, 0, 0], [150, 60, 20], (200, 3))
    world.step(30.0)
    expect = world.clearance(pts, 5.0)
    for clone in (pickle.loads(pickle.dumps(world)), copy.deepcopy(world)):
        assert clone.time == world.time
        np.testing.assert_array_equal(clone.clearance(pts, 5.0), expect)
        assert clone.client_id != world.client_id
        clone.close()
    np.testing.assert_array_equal(world.clearance(pts, 5.0), expect)


def test_a_shallow_copy_moves_its_obstacles_alone() -> None:
    mover = DynamicObstacle(Box((2.0, 10.0, 10.0), (2.0, 2.0, 2.0)), (1.0, 0.0, 0.0))
    w = World(_tiny_scene(dynamic=(mover,)))
    w.set_time(8.0)  # the box is at x = 10 now
    through = ([10.0, 5.0, 10.0], [10.0, 15.0, 10.0])
    assert not w.segment_free(*through, 0.5)
    clone = copy.copy(w)
    clone.set_time(0.0)  # moves the clone's box back to x = 2, not the original's
    assert clone.segment_free(*through, 0.5)
    assert not w.segment_free(*through, 0.5)
    assert not w.segments_free([through[0]], [through[1]], 0.5)[0]
    for x in (w, clone):
        x.close()


def test_close_is_idempotent_and_final(block_scene: Scene) -> None:
    w = World(block_scene)
    cid = w.client_id
    w.close()
    w.close()
    assert not p.isConnected(physicsClientId=cid)
    with pytest.raises(RuntimeError, match="closed"):
        w.clearance([[1.0, 1.0, 1.0]], 100.0)


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * 4096 / 2**20


def test_thousand_worlds_leak_neither_clients_nor_memory() -> None:
    scene = make_block_scene(5, n=20)
    q = [[50.0, 30.0, 5.0]]

    def cycle() -> int:
        w = World(scene)
        w.clearance(q, 5.0)
        cid = w.client_id
        w.close()
        return cid

    for _ in range(50):  # warm-up: allocator pools, pybullet's statics
        cycle()
    gc.collect()
    before = _rss_mb()
    ids = [cycle() for _ in range(1000)]
    gc.collect()
    grown = _rss_mb() - before
    assert not any(p.isConnected(physicsClientId=c) for c in set(ids))
    assert grown < 20.0, f"RSS grew by {grown:.1f} MB over 1000 worlds"


def test_single_queries_agree_with_batches(world: World) -> None:
    """Small batches take PyBullet's broadphase, large ones numpy's: same answers."""
    rng = np.random.default_rng(6)
    pts = rng.uniform([0, 0, 0], [150, 60, 20], (300, 3))
    d = rng.normal(size=(300, 3))
    ends = pts + 2.0 * d / np.linalg.norm(d, axis=1)[:, None]
    world.step(95.0)  # dynamic obstacles inside the map, moved since the bodies were built
    batch = world.closest_obstacles(pts, 5.0)
    single = [world.closest_obstacles(pts[i : i + 1], 5.0) for i in range(len(pts))]
    np.testing.assert_array_equal(np.concatenate([s.distance for s in single]), batch.distance)
    np.testing.assert_array_equal(
        np.concatenate([s.obstacle_id for s in single]), batch.obstacle_id
    )
    np.testing.assert_array_equal(np.concatenate([s.velocity for s in single]), batch.velocity)
    free = world.segments_free(pts, ends, 0.8)
    assert (~free).sum() > 20
    for i in range(len(pts)):
        assert world.segment_free(pts[i], ends[i], 0.8) == free[i]
    assert np.any(batch.obstacle_id >= world.num_static)  # the moved obstacles were seen


def test_a_world_without_obstacles_answers_every_query() -> None:
    w = World(_tiny_scene())
    q = [[5.0, 5.0, 5.0], [6.0, 6.0, 6.0]]
    h = w.closest_obstacles(q, 5.0)
    assert np.all(np.isinf(h.distance)) and np.all(h.obstacle_id == -1)
    np.testing.assert_array_equal(h.velocity, np.zeros((2, 3)))
    assert np.all(w.clearance(q, 3.0) == 3.0)
    assert w.nearby_obstacles(q, 5.0, 2).distance.shape == (2, 2)
    assert np.all(w.segments_free(q, q[::-1], 0.8))
    assert w.segment_free(q[0], q[1], 0.8)
    assert np.all(w.ray_cast(q, q[::-1]).obstacle_id == -1)
    assert not np.any(w.contains(q))
    w.close()


def test_every_motion_kind_follows_state_at() -> None:
    movers = (
        DynamicObstacle(Cylinder((5.0, 5.0, 5.0), 1.0, 2.0), (1.0, 0.5, 0.0)),
        DynamicObstacle(Box((10.0, 10.0, 5.0), (2.0, 1.0, 2.0), 0.4), (3.0, 0.0, 0.0), "bounce"),
        DynamicObstacle(
            Cylinder((3.0, 15.0, 5.0), 0.5, 2.0),
            (2.0, 0.0, 0.0),
            "waypoints",
            ((15.0, 15.0, 5.0), (15.0, 3.0, 5.0)),
        ),
    )
    scene = _tiny_scene(dynamic=movers)
    w = World(scene)
    for t in (0.0, 3.3, 7.9, 21.4):
        w.set_time(t)
        for j, d in enumerate(movers):
            c, v = d.state_at(t, scene.bounds_min, scene.bounds_max)
            np.testing.assert_allclose(w.obstacle_velocities()[j], v)
            box = w.obstacle_aabbs()[j]
            np.testing.assert_allclose(0.5 * (box[0] + box[1]), c, atol=1e-12)
            # the PyBullet body is there too: its surface is at the analytic distance
            probe = c + np.array([0.0, 0.0, 4.0])
            ref = analytic_distances(scene, probe[None, :], t)[j, 0]
            got = w.nearby_obstacles(probe[None, :], 10.0, 3)
            assert ref == pytest.approx(got.distance[0][got.obstacle_id[0] == j][0], abs=TOL)
    w.close()


def test_edge_certificates_agree_with_pybullet_for_every_kind(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Boxes (yawed), cylinders, moved obstacles and meshes give the same answers as dense
    analytic sampling, near the margin included; the mesh cube (no certificate, PyBullet
    only) and an identical box agree edge for edge."""
    obj = _unit_cube_obj(tmp_path)
    box = Box((6.0, 14.0, 10.0), (4.0, 3.0, 6.0), 0.6)
    cyl = Cylinder((14.0, 6.0, 10.0), 1.5, 8.0)
    mover = DynamicObstacle(Box((2.0, 2.0, 10.0), (3.0, 3.0, 3.0)), (1.0, 1.0, 0.0))
    mesh_world = World(_tiny_scene(static=(Mesh(obj, (4.0, 4.0, 4.0), (8.0, 8.0, 8.0)),)))
    twin = World(_tiny_scene(static=(Box((10.0, 10.0, 10.0), (4.0, 4.0, 4.0)),)))
    w = World(_tiny_scene(static=(box, cyl), dynamic=(mover,)))
    w.set_time(8.0)  # the mover's box is now centred at (10, 10, 10)
    moved = Box((10.0, 10.0, 10.0), (3.0, 3.0, 3.0))
    rng = np.random.default_rng(11)
    a = rng.uniform(2.0, 18.0, (1200, 3))
    d = rng.normal(size=(1200, 3))
    b = a + rng.uniform(0.0, 4.0, (1200, 1)) * d / np.linalg.norm(d, axis=1)[:, None]
    s = np.linspace(0.0, 1.0, 801)
    pts = a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]
    flat = pts.reshape(-1, 3)
    phi = np.minimum.reduce(
        [
            box_signed_distance(flat, box.center, box.size, box.yaw),
            cylinder_signed_distance(flat, cyl.center, cyl.radius, cyl.height),
            box_signed_distance(flat, moved.center, moved.size, moved.yaw),
        ]
    )
    clear = phi.reshape(len(a), -1).min(axis=1)
    free = w.segments_free(a, b, 0.8)
    single = np.array([w.segment_free(a[i], b[i], 0.8) for i in range(len(a))])
    np.testing.assert_array_equal(single, free)
    with pytest.MonkeyPatch.context() as mp:  # no certificate applies: PyBullet alone
        mp.setattr(world_module, "_CERTIFICATE_TOL", math.inf)
        np.testing.assert_array_equal(w.segments_free(a, b, 0.8), free)
    decided = np.abs(clear - 0.8) > 0.02  # the 5 mm sampling / quantum ambiguity left out
    near = np.abs(clear - 0.8) < 0.1
    assert near.sum() > 20 and (~free).sum() > 100 and free.sum() > 100
    np.testing.assert_array_equal(free[decided], clear[decided] >= 0.8)
    np.testing.assert_array_equal(
        mesh_world.segments_free(a, b, 0.8), twin.segments_free(a, b, 0.8)
    )
    # wholly inside the mesh cube [8, 12]^3, more than the margin from every face: PyBullet
    # alone (a surface) would call it free
    assert not mesh_world.segment_free([9.5, 10.0, 10.0], [10.5, 10.0, 10.0], 0.8)
    assert not mesh_world.segments_free([[9.5, 10.0, 10.0]], [[10.5, 10.0, 10.0]], 0.8)[0]
    assert mesh_world.segment_free([5.0, 10.0, 10.0], [6.0, 10.0, 10.0], 0.8)
    for x in (w, mesh_world, twin):
        x.close()


def test_primitive_signed_distance_matches_the_vectorised_functions() -> None:
    rng = np.random.default_rng(4)
    q = rng.uniform(-6.0, 6.0, (500, 3))
    for yaw in (0.0, 0.7, -2.1):
        prim = box_primitive((0.5, -1.0, 0.2), (3.0, 1.5, 2.0), yaw)
        ref = box_signed_distance(q, (0.5, -1.0, 0.2), (3.0, 1.5, 2.0), yaw)
        got = np.array([primitive_signed_distance(prim, p) for p in q.tolist()])
        np.testing.assert_allclose(got, ref, atol=1e-12)
    prim = cylinder_primitive((1.0, 0.0, -0.5), 1.2, 3.0)
    ref = cylinder_signed_distance(q, (1.0, 0.0, -0.5), 1.2, 3.0)
    got = np.array([primitive_signed_distance(prim, p) for p in q.tolist()])
    np.testing.assert_allclose(got, ref, atol=1e-12)


# --------------------------------------------------------------------------------------------
# Mesh geometry that cannot be silently wrong
# --------------------------------------------------------------------------------------------


def _cube_obj(path: Path, lo: float, hi: float) -> Path:
    """An outward-wound closed cube [lo, hi]^3 as a Wavefront file."""
    verts = [(x, y, z) for x in (lo, hi) for y in (lo, hi) for z in (lo, hi)]
    faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
    path.write_text(
        "".join(f"v {x} {y} {z}\n" for x, y, z in verts)
        + "".join("f " + " ".join(map(str, f)) + "\n" for f in faces)
    )
    return path


def test_an_edited_mesh_file_gives_the_new_shape_in_one_process(tmp_path: Path) -> None:
    obj = _cube_obj(tmp_path / "m.obj", 0.0, 10.0)
    probe = [[5.0, 5.0, 12.0], [5.0, 5.0, 5.0]]
    with World(_tiny_scene(static=(Mesh(obj),))) as w:
        np.testing.assert_allclose(w.clearance(probe), [2.0, -5.0], atol=TOL)
    _cube_obj(obj, 4.0, 6.0)  # the same file name, a smaller cube
    with World(_tiny_scene(static=(Mesh(obj),))) as w:
        np.testing.assert_allclose(w.clearance(probe), [6.0, -1.0], atol=TOL)
        assert w.segment_free([5.0, 5.0, 7.5], [5.0, 8.0, 7.5], 1.0)


def test_a_worlds_meshes_are_the_files_as_they_were_when_it_was_built(tmp_path: Path) -> None:
    obj = _cube_obj(tmp_path / "m.obj", 4.0, 6.0)
    w = World(_tiny_scene(static=(Mesh(obj),)))  # PyBullet is not connected yet
    _cube_obj(obj, 0.0, 10.0)
    probe = [[5.0, 5.0, 12.0], [5.0, 5.0, 5.0]]
    np.testing.assert_allclose(w.clearance(probe), [6.0, -1.0], atol=TOL)
    assert w.segment_free([5.0, 5.0, 7.5], [5.0, 8.0, 7.5], 1.0)
    clone = pickle.loads(pickle.dumps(w))  # a copy builds its own client from the same shape
    np.testing.assert_allclose(clone.clearance(probe), [6.0, -1.0], atol=TOL)
    for x in (w, clone):
        x.close()


def test_a_zero_area_triangle_neither_blocks_segments_nor_shows_in_distances(
    tmp_path: Path,
) -> None:
    # a cube [4, 6]^3 with a needle: a zero-area triangle from its corner (6, 6, 6) out to
    # (9, 9, 9); PyBullet's point queries skip such a triangle but its capsules hit it
    obj = _cube_obj(tmp_path / "m.obj", 4.0, 6.0)
    with obj.open("a") as fh:
        fh.write("v 8 8 8\nv 9 9 9\nf 8 9 10\n")  # v 8 is the corner (6, 6, 6)
    with World(_tiny_scene(static=(Mesh(obj),))) as w:
        # 0.2 m from the needle, sqrt(2^2 + 2^2 + 2.2^2) m from the cube's corner
        assert w.clearance([[8.0, 8.0, 8.2]])[0] == pytest.approx(math.sqrt(12.84), abs=TOL)
        across = ([8.0, 7.0, 8.0], [8.0, 9.0, 8.0])  # through the needle at (8, 8, 8)
        along = w.clearance(np.linspace(across[0], across[1], 41))
        assert along.min() == pytest.approx(3.0, abs=TOL)  # at (8, 7, 8), from the corner
        assert w.segment_free(*across, 1.0)
        assert w.segments_free([across[0]], [across[1]], 1.0)[0]


def test_a_mesh_too_large_for_pybullet_arrays_reads_the_same(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    obj = _unit_cube_obj(tmp_path)
    scene = _tiny_scene(static=(Mesh(obj, (4.0, 4.0, 4.0), (8.0, 8.0, 8.0)),))
    rng = np.random.default_rng(3)
    pts = rng.uniform(4.0, 16.0, (300, 3))
    a, b = pts[:150], pts[150:]
    with World(scene) as w:
        expect = (w.clearance(pts, 6.0), w.segments_free(a, b, 0.8), w.ray_cast(a, b).fraction)
    for name in ("_MAX_MESH_VERTICES", "_MAX_MESH_INDICES"):
        with monkeypatch.context() as mp:
            mp.setattr(world_module, name, 4)  # the cube no longer fits: a temporary file
            with World(scene) as w:
                np.testing.assert_allclose(w.clearance(pts, 6.0), expect[0], atol=1e-9)
                np.testing.assert_array_equal(w.segments_free(a, b, 0.8), expect[1])
                np.testing.assert_allclose(w.ray_cast(a, b).fraction, expect[2], atol=1e-9)


def test_the_world_validates_its_scene(tmp_path: Path) -> None:
    """A Scene built in code meets the scene file's rules and messages."""
    scene = _tiny_scene(static=(Box((10.0, 10.0, 10.0), (2.0, 2.0, 2.0)),))
    with pytest.raises(ValueError, match=r"^scene 'tiny': goal\[1\]: expected a finite number"):
        World(dataclasses.replace(scene, goal=(19.0, math.nan, 1.0)))
    with pytest.raises(ValueError, match=r"^scene 'tiny': start: \[10, 10, 10\] is inside static"):
        World(dataclasses.replace(scene, start=(10.0, 10.0, 10.0)))
    with pytest.raises(ValueError, match=r"^scene 'tiny': static\[0\]\.size: all entries must be"):
        World(_tiny_scene(static=(Box((10.0, 10.0, 10.0), (2.0, -2.0, 2.0)),)))
    obj = _cube_obj(tmp_path / "m.obj", 4.0, 6.0)
    obj.write_text(obj.read_text().replace("v 4.0 4.0 4.0", "v inf 4.0 4.0"))
    with pytest.raises(ValueError) as info:
        World(_tiny_scene(static=(Mesh(obj),)))
    assert str(info.value) == (
        f"scene 'tiny': static[0].path: cannot use mesh '{obj}': {obj}:1: malformed record: "
        "vertex coordinates must be finite"
    )


@pytest.mark.parametrize("margin", [0.0, 0.8])
def test_segments_free_decides_each_segment_as_segment_free(margin: float) -> None:
    """The batch query (certificates vectorised over every pair) and the single-edge query
    (certificates pair by pair) give the same answer for every segment, movers included."""
    scene = make_block_scene(2)
    w = World(scene)
    w.set_time(17.3)
    rng = np.random.default_rng(4)
    a = rng.uniform([0, 0, 0], [150, 60, 20], (600, 3))
    b = a + rng.normal(0.0, 10.0, (600, 3))
    batch = w.segments_free(a, b, margin)
    single = np.array([w.segment_free(x, y, margin) for x, y in zip(a, b, strict=True)])
    assert min(batch.sum(), (~batch).sum()) > 20  # the sample has both answers
    np.testing.assert_array_equal(batch, single)
    w.close()
