"""The shipped ``paper_urban`` scene really has the features of the paper's §5 scene."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from scipy import ndimage
from scipy.cluster.hierarchy import fcluster, linkage

from uav_env.scenario import occupancy as oc
from uav_env.scenario.io import DATA_DIR, get_scene, load_scene
from uav_env.scenario.scene import Box, Cylinder, Scene
from uav_env.sim.geometry import box_aabb, cylinder_aabb
from uav_env.sim.world import World

MARGIN = 0.8  # δ_safe, m
STRAIGHT = math.dist((2.0, 30.0, 5.0), (145.0, 30.0, 5.0))  # 143 m


@pytest.fixture(scope="module")
def scene() -> Scene:
    return get_scene("paper_urban")


@pytest.fixture(scope="module")
def grid_path(scene: Scene) -> tuple[float, np.ndarray]:
    grid, origin = oc.occupancy_grid(scene, 1.0, MARGIN)
    return oc.grid_shortest_path(grid, origin, 1.0, scene.start, scene.goal)


def with_box(scene: Scene, *boxes: Box) -> Scene:
    return dataclasses.replace(scene, static=scene.static + boxes)


# --- the mission of Tables 5 and 6 -----------------------------------------------------------


def test_mission_is_the_papers(scene: Scene) -> None:
    assert load_scene(DATA_DIR / "paper_urban.yaml") == scene
    assert scene.name == "paper_urban"
    assert scene.bounds_min == (0.0, 0.0, 0.0)
    assert scene.bounds_max == (150.0, 60.0, 20.0)
    assert scene.start == (2.0, 30.0, 5.0)
    assert scene.goal == (145.0, 30.0, 5.0)
    f = scene.formation
    assert f.positions == ((2, 30, 5), (2, 32, 5), (2, 28, 5), (2, 34, 5), (2, 26, 5))
    assert f.offsets == ((0, 0, 0), (-2, 2, 0), (-2, -2, 0), (-4, 4, 0), (-4, -4, 0))
    d1, d2 = scene.dynamic
    assert d1.shape == Cylinder(center=(82.8, 65.0, 10.0), radius=3.0, height=20.0)
    assert d1.velocity == (0.0, -0.325, 0.0) and d1.motion == "linear"
    assert d2.shape == Cylinder(center=(95.0, -5.0, 10.0), radius=3.0, height=20.0)
    assert d2.velocity == (0.0, 0.4, 0.0) and d2.motion == "linear"


def test_size_and_kinds(scene: Scene) -> None:
    counts = scene.counts()
    assert 40 <= len(scene.static) <= 80
    assert counts["box"] >= 25 and counts["cylinder"] >= 30
    tops = [s.center[2] + s.size[2] / 2 for s in scene.static if isinstance(s, Box)]
    assert sum(t == 20.0 for t in tops) >= 8  # buildings up to the ceiling: no flying over
    assert sum(t < 20.0 for t in tops) >= 8  # and lower ones that can be overflown
    assert any(isinstance(s, Box) and s.yaw != 0.0 for s in scene.static)


def test_start_goal_and_formation_keep_the_margin(scene: Scene) -> None:
    pts = np.array([scene.start, scene.goal, *scene.formation.positions])
    assert np.all(oc.clearance(scene, pts, include_dynamic=True) >= MARGIN)
    with World(scene) as world:
        assert world.is_free(pts, MARGIN).all()


def test_free_space_fraction(scene: Scene) -> None:
    # the header of paper_urban.yaml quotes these numbers
    assert oc.free_fraction(scene, 0.5) == pytest.approx(0.734, abs=0.005)
    assert 0.60 <= oc.free_fraction(scene, 0.5, margin=MARGIN) <= 0.66


# --- a non-trivial global path ----------------------------------------------------------------


def test_straight_line_is_blocked(scene: Scene) -> None:
    assert not oc.segment_clear(scene, scene.start, scene.goal, MARGIN)
    line = np.linspace(scene.start, scene.goal, 2000)
    assert oc.clearance(scene, line).min() < 0.0  # it runs into an obstacle, not just close
    with World(scene) as world:
        assert not world.segment_free(np.array(scene.start), np.array(scene.goal), MARGIN)


def test_grid_shortest_path_length_ratio(scene: Scene, grid_path: tuple[float, np.ndarray]) -> None:
    length, pts = grid_path
    assert 1.05 <= length / STRAIGHT <= 1.25
    assert length / STRAIGHT == pytest.approx(1.129, abs=0.005)  # the YAML header's number
    assert np.all(oc.clearance(scene, pts[1:-1]) >= MARGIN)


def test_a_collision_free_path_of_about_the_papers_length(scene: Scene) -> None:
    # grid nodes with clearance ≥ δ_safe + √3/2 m: every point of a 1 m grid edge is within
    # √3/2 m of a node, so (clearance being 1-Lipschitz) every edge keeps δ_safe
    grid, origin = oc.occupancy_grid(scene, 1.0, MARGIN + math.sqrt(3.0) / 2)
    length, pts = oc.grid_shortest_path(grid, origin, 1.0, scene.start, scene.goal)
    assert math.isfinite(length)
    taut = oc.shortcut_path(scene, pts, MARGIN)
    ratio = oc.path_length(taut) / STRAIGHT
    assert 1.05 <= ratio <= 1.25  # the paper's DASRRT* path: 161.13 m = 1.127 × 143 m
    assert ratio == pytest.approx(1.114, abs=0.005)  # the YAML header's number
    assert all(oc.segment_clear(scene, a, b, MARGIN) for a, b in itertools.pairwise(taut))
    with World(scene) as world:  # PyBullet agrees (dynamic obstacles are off-map at t = 0)
        assert world.segments_free(taut[:-1], taut[1:], MARGIN).all()


# --- the features -----------------------------------------------------------------------------


def test_u_trap_opens_toward_the_start(scene: Scene) -> None:
    inside = (26.0, 30.0)  # the pocket x 18-32, y 20.5-39.5
    for z in np.arange(0.5, 20.0, 1.0):
        p = np.array([*inside, z])
        assert oc.clearance(scene, p[None])[0] >= 5.0
        for end, open_ in [((10.0, 30.0), True), ((40.0, 30.0), False)]:
            assert oc.segment_clear(scene, p, np.array([*end, z]), MARGIN) == open_
        for y_end in (10.0, 50.0):  # the arms close the sides
            assert not oc.segment_clear(scene, p, np.array([26.0, y_end, z]), MARGIN)
    # the straight line from the start runs into the pocket before it is blocked
    blocked_at = next(
        x
        for x in np.arange(2.0, 145.0, 0.25)
        if oc.clearance(scene, np.array([[x, 30.0, 5.0]]))[0] < MARGIN
    )
    assert 30.0 < blocked_at < 32.0  # the U's back wall, x 32-34


def test_wall_with_windows(scene: Scene) -> None:
    ys, zs = np.arange(0.125, 60.0, 0.25), np.arange(0.125, 20.0, 0.25)
    yy, zz = np.meshgrid(ys, zs, indexing="ij")
    plane = np.stack([np.full(yy.size, 46.5), yy.ravel(), zz.ravel()], axis=1)
    free = (oc.clearance(scene, plane) >= 0.0).reshape(yy.shape)
    labels, n = ndimage.label(free)
    assert n == 3  # the wall x 46-47 spans the map except for three windows
    for k in range(1, n + 1):
        wy, wz = ys[(labels == k).any(axis=1)], zs[(labels == k).any(axis=0)]
        assert np.ptp(wy) + 0.25 == pytest.approx(4.5) and np.ptp(wz) + 0.25 == pytest.approx(4.5)
        centre = np.array([46.5, wy.mean(), wz.mean()])
        dx, wing = np.array([2.0, 0.0, 0.0]), np.array([0.0, 4.0, 0.0])
        a, b = centre - dx, centre + dx
        assert oc.segment_clear(scene, a, b, MARGIN)  # a point UAV fits through with δ_safe
        # ... but not the V formation: its wing UAVs fly 4 m to either side
        assert not oc.segment_clear(scene, a + wing, b + wing, MARGIN)
        assert not oc.segment_clear(scene, a - wing, b - wing, MARGIN)


def test_narrow_passage(scene: Scene) -> None:
    # buildings x 60-78 at y < 27.75 and y > 32.25: the gap is 4.5 m wide, full height
    for x, z in itertools.product(np.arange(60.5, 78.0, 1.0), np.arange(0.5, 20.0, 1.0)):
        assert oc.clearance(scene, np.array([[x, 30.0, z]]))[0] == pytest.approx(2.25)
    assert oc.segment_clear(scene, (58.0, 30.0, 5.0), (80.0, 30.0, 5.0), MARGIN)
    assert not oc.segment_clear(scene, (58.0, 28.5, 5.0), (80.0, 28.5, 5.0), MARGIN)
    offsets = np.array(scene.formation.offsets)
    v_width = np.ptp(offsets[:, 1])
    assert v_width == 8.0 and v_width > 4.5 - 2 * MARGIN  # the V has to compact
    # it matters: closing it sends the shortest path round the north alley, closing both
    # disconnects start and goal
    plug = Box(center=(69.0, 30.0, 10.0), size=(2.0, 5.0, 20.0))
    alley = Box(center=(69.0, 57.0, 10.0), size=(2.0, 6.0, 20.0))
    grid, origin = oc.occupancy_grid(with_box(scene, plug), 1.0, MARGIN)
    detour = oc.grid_shortest_path_length(grid, origin, 1.0, scene.start, scene.goal)
    assert 1.15 <= detour / STRAIGHT <= 1.25
    grid, origin = oc.occupancy_grid(with_box(scene, plug, alley), 1.0, MARGIN)
    start = oc.point_cell(grid, origin, 1.0, scene.start)
    goal = oc.point_cell(grid, origin, 1.0, scene.goal)
    assert start is not None and goal is not None
    assert not oc.connected(grid, start, goal)


def test_tree_clusters(scene: Scene) -> None:
    cyls = [s for s in scene.static if isinstance(s, Cylinder)]
    trees = []
    for trunk, crown in itertools.pairwise(cyls):
        if trunk.center[:2] == crown.center[:2] and crown.radius > 3 * trunk.radius:
            trunk_top = trunk.center[2] + trunk.height / 2
            assert trunk.center[2] - trunk.height / 2 == 0.0  # on the ground
            assert crown.center[2] - crown.height / 2 == pytest.approx(trunk_top)
            trees.append(trunk.center[:2])
    assert len(trees) >= 15
    clusters = fcluster(linkage(np.array(trees), "single"), t=6.0, criterion="distance")
    sizes = np.bincount(clusters)[1:]
    assert (sizes >= 5).sum() >= 3


def test_dynamic_obstacles_cross_the_route_around_90_s(
    scene: Scene, grid_path: tuple[float, np.ndarray]
) -> None:
    pts = grid_path[1]
    for d in scene.dynamic:
        x, y0, vy = d.shape.center[0], d.shape.center[1], d.velocity[1]
        t_cross = (30.0 - y0) / vy  # on the centre line y = 30
        assert 80.0 <= t_cross <= 110.0
        # the route passes the obstacle's track near the centre line
        y_route = np.interp(x, pts[:, 0], pts[:, 1])
        assert abs(y_route - 30.0) <= 3.0
        # the obstacle sweeps through empty space: no static obstacle in its track
        track = np.array([[x - 3.0, -10.0, 0.0], [x + 3.0, 70.0, 20.0]])
        for s in scene.static:
            assert isinstance(s, (Box, Cylinder))
            lo, hi = (
                box_aabb(s.center, s.size, s.yaw)
                if isinstance(s, Box)
                else cylinder_aabb(s.center, s.radius, s.height)
            )
            assert hi[0] < track[0, 0] or lo[0] > track[1, 0]
    # the formation, flying at up to v_max = 3.5 m/s, cannot get past them earlier than
    # route length / v_max
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    to_plaza = float(np.interp(82.8, pts[:, 0], arc))
    assert to_plaza / 3.5 >= 20.0
