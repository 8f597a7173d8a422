"""random_city: determinism, guarantees over many seeds, obstacle kinds and config errors."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uav_env.scenario import occupancy as oc
from uav_env.scenario.io import scene_from_dict, scene_to_dict
from uav_env.scenario.random_city import (
    RandomCityConfig,
    city_is_connected,
    random_city,
    v_formation,
)
from uav_env.scenario.scene import Box, Cylinder, Formation, Scene
from uav_env.sim.geometry import box_aabb, cylinder_aabb
from uav_env.sim.world import World

CFG = RandomCityConfig()


def aabb(shape: Box | Cylinder, center: np.ndarray | None = None) -> np.ndarray:
    c = np.asarray(shape.center if center is None else center)
    if isinstance(shape, Box):
        return box_aabb(c, shape.size, shape.yaw)
    return cylinder_aabb(c, shape.radius, shape.height)


# --- determinism ---------------------------------------------------------------------------


def test_same_seed_same_scene_different_seed_different_scene() -> None:
    a, b = random_city(12345), random_city(12345)
    assert a == b
    assert a.name == "random_city_12345"
    assert random_city(12346) != a
    assert random_city(np.int64(12345)) == a  # numpy integers are seeds too
    other = RandomCityConfig(num_uavs=7)
    assert random_city(12345, config=other) != a


def test_round_trips_through_the_scene_format() -> None:
    scene = random_city(7)
    again = scene_from_dict(scene_to_dict(scene))
    assert dataclasses.replace(again, name=scene.name) == scene


# --- guarantees over many seeds ------------------------------------------------------------


def check_guarantees(scene: Scene, cfg: RandomCityConfig) -> None:
    lo, hi = np.asarray(scene.bounds_min), np.asarray(scene.bounds_max)
    np.testing.assert_array_equal(hi, [cfg.size_x, cfg.size_y, cfg.size_z])
    pts = np.array([scene.start, scene.goal, *scene.formation.positions])
    assert np.all(pts >= lo) and np.all(pts <= hi)
    assert scene.formation.positions[0] == scene.start
    assert scene.start[0] == cfg.start_margin and scene.goal[0] == cfg.size_x - cfg.goal_margin
    # free: clearance ≥ endpoint_clearance (> 0.8 m) from every obstacle, movers included
    clear = oc.clearance(scene, pts, include_dynamic=True)
    assert np.all(clear >= cfg.endpoint_clearance - 1e-9), clear.min()
    # connected on the static grid at the planners' margin, independently recomputed
    grid, origin = oc.occupancy_grid(scene, 1.0, 0.8)
    a = oc.point_cell(grid, origin, 1.0, scene.start)
    b = oc.point_cell(grid, origin, 1.0, scene.goal)
    assert a is not None and b is not None and oc.connected(grid, a, b)
    # every static obstacle inside the map
    for s in scene.static:
        assert isinstance(s, (Box, Cylinder))
        box = aabb(s)
        assert np.all(box[0] >= lo - 1e-9) and np.all(box[1] <= hi + 1e-9)
    # movers: bounce inside the map at a speed in range, never through a static obstacle
    statics = np.array([aabb(s) for s in scene.static if isinstance(s, (Box, Cylinder))])
    for d in scene.dynamic:
        assert d.motion == "bounce"
        speed = float(np.linalg.norm(d.velocity))
        assert cfg.dynamic_speed_min <= speed <= cfg.dynamic_speed_max
        assert np.count_nonzero(d.velocity) == 1  # along a street
        # (T, 2, 3) boxes over two bounce periods vs (S, 2, 3): no overlap at any time
        times = np.arange(0.0, 2 * 2 * cfg.size_x / speed, 0.5)
        half = aabb(d.shape, np.zeros(3))[1]
        centres = np.array([d.state_at(t, lo, hi)[0] for t in times])
        mover = np.stack([centres - half, centres + half], axis=1)
        hit = np.all(mover[:, None, 0] < statics[None, :, 1], axis=2) & np.all(
            statics[None, :, 0] < mover[:, None, 1], axis=2
        )
        assert not hit.any(), (d, times[np.nonzero(hit)[0][:1]])


@pytest.mark.slow
@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10**6))
def test_guarantees_hold_for_any_seed(seed: int) -> None:
    check_guarantees(random_city(seed), CFG)


@pytest.mark.parametrize(
    "cfg",
    [
        RandomCityConfig(num_uavs=9, spacing=2.0),
        RandomCityConfig(num_uavs=3, street_width=8.0, block_size=20.0, num_dynamic=4),
        RandomCityConfig(size_x=80.0, size_y=40.0, plaza_length=12.0, tree_clusters=1),
        RandomCityConfig(merge_probability=1.0, building_fill=1.0, walls_with_windows=6),
    ],
)
def test_guarantees_hold_for_other_configs(cfg: RandomCityConfig) -> None:
    for seed in range(3):
        check_guarantees(random_city(seed, config=cfg), cfg)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_path_exists_and_is_not_shorter_than_the_straight_line(seed: int) -> None:
    scene = random_city(seed)
    grid, origin = oc.occupancy_grid(scene, 1.0, 0.8)
    length, pts = oc.grid_shortest_path(grid, origin, 1.0, scene.start, scene.goal)
    assert math.dist(scene.start, scene.goal) <= length < 1.5 * math.dist(scene.start, scene.goal)
    assert np.all(oc.clearance(scene, pts) >= 0.8)


# --- what a city holds ----------------------------------------------------------------------


def test_produces_every_obstacle_kind() -> None:
    scene = random_city(3, config=RandomCityConfig(yaw_probability=0.5, num_dynamic=4))
    counts = scene.counts()
    assert counts["box"] >= 20
    assert counts["dynamic_cylinder"] == 2 and counts["dynamic_box"] == 2
    boxes = [s for s in scene.static if isinstance(s, Box)]
    assert any(b.yaw != 0.0 for b in boxes)  # yawed buildings
    heights = [b.size[2] for b in boxes]
    assert min(heights) < CFG.building_height_max and max(heights) > CFG.building_height_min
    # walls: pieces one wall_thickness thick; a window is the gap between sill and lintel
    walls = [b for b in boxes if CFG.wall_thickness in (b.size[0], b.size[1])]
    assert len(walls) >= 3 * CFG.walls_with_windows
    gaps = []
    for sill, lintel in itertools.combinations(walls, 2):
        same_plane = sill.center[:2] == lintel.center[:2] and sill.size[:2] == lintel.size[:2]
        if same_plane and sill.center[2] < lintel.center[2]:
            gaps.append(
                (lintel.center[2] - lintel.size[2] / 2) - (sill.center[2] + sill.size[2] / 2)
            )
    assert gaps and all(g == pytest.approx(CFG.window_size) for g in gaps)
    # trees: a thin trunk on the ground under a wider crown, in clusters
    cyls = [s for s in scene.static if isinstance(s, Cylinder)]
    trunks = [
        t
        for t, c in itertools.pairwise(cyls)
        if t.center[:2] == c.center[:2]
        and c.radius > t.radius
        and t.center[2] == pytest.approx(t.height / 2)
        and c.center[2] - c.height / 2 == pytest.approx(t.height)
    ]
    assert len(trunks) == len(cyls) // 2 >= CFG.tree_clusters * 2


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_a_wall_window_is_passable_but_the_wall_is_not(seed: int) -> None:
    cfg = RandomCityConfig(walls_with_windows=1, tree_clusters=0, building_fill=0.0)
    scene = random_city(seed, config=cfg)
    walls = [s for s in scene.static if isinstance(s, Box)]
    assert len(walls) == 4  # two piers, a sill and a lintel
    thin = 0 if walls[0].size[0] == cfg.wall_thickness else 1  # the wall's normal axis
    span = 1 - thin  # the axis across the street
    assert all(w.size[thin] == cfg.wall_thickness for w in walls)
    assert len({w.center[thin] for w in walls}) == 1
    lo = min(w.center[span] - w.size[span] / 2 for w in walls)
    hi = max(w.center[span] + w.size[span] / 2 for w in walls)
    assert hi - lo == pytest.approx(cfg.street_width)
    top = max(w.center[2] + w.size[2] / 2 for w in walls)
    on_ground = [w for w in walls if w.center[2] == w.size[2] / 2]
    piers = [w for w in on_ground if w.size[2] == top]
    (sill,) = [w for w in on_ground if w.size[2] < top]
    (lintel,) = [w for w in walls if w.center[2] > w.size[2] / 2]
    assert len(piers) == 2
    window_u = sill.center[span]
    window_z = ((sill.center[2] + sill.size[2] / 2) + (lintel.center[2] - lintel.size[2] / 2)) / 2
    assert lintel.center[2] - lintel.size[2] / 2 - (sill.center[2] + sill.size[2] / 2) == (
        pytest.approx(cfg.window_size)
    )

    def through(u: float, z: float) -> bool:
        a, b = np.zeros(3), np.zeros(3)
        a[thin], b[thin] = walls[0].center[thin] - 2.0, walls[0].center[thin] + 2.0
        a[span] = b[span] = u
        a[2] = b[2] = z
        return oc.segment_clear(scene, a, b, 0.8)

    assert through(window_u, window_z)  # the window lets a UAV through with δ_safe
    assert not through(window_u, window_z + cfg.window_size / 2)  # not above it
    for pier in piers:
        assert not through(pier.center[span], window_z)  # nor beside it


def test_v_formation_offsets() -> None:
    f = v_formation((10.0, 30.0, 5.0), 5, 2.0)  # paper Table 5
    assert f.offsets == ((0, 0, 0), (-2, 2, 0), (-2, -2, 0), (-4, 4, 0), (-4, -4, 0))
    assert f.positions == ((10, 30, 5), (8, 32, 5), (8, 28, 5), (6, 34, 5), (6, 26, 5))
    assert v_formation((0.0, 0.0, 0.0), 1, 2.0) == Formation(((0, 0, 0),), ((0, 0, 0),))
    four = v_formation((0.0, 0.0, 0.0), 4, 1.5).offsets
    assert four == ((0, 0, 0), (-1.5, 1.5, 0), (-1.5, -1.5, 0), (-3, 3, 0))
    nine = v_formation((0.0, 0.0, 0.0), 9, 2.0).offsets
    assert nine[-2:] == ((-8, 8, 0), (-8, -8, 0))
    with pytest.raises(ValueError, match="num_uavs"):
        v_formation((0.0, 0.0, 0.0), 0, 2.0)
    with pytest.raises(ValueError, match="spacing"):
        v_formation((0.0, 0.0, 0.0), 3, -1.0)


def test_formation_size_follows_the_config() -> None:
    for n in (3, 5, 7, 9):
        scene = random_city(5, config=RandomCityConfig(num_uavs=n))
        assert scene.formation.num_uavs == n
        assert scene.formation.offsets == v_formation(scene.start, n, 2.0).offsets


def test_city_is_connected_sees_a_closing_wall() -> None:
    scene = random_city(2, config=RandomCityConfig(num_dynamic=0))
    assert city_is_connected(scene, 1.0, 0.8)
    wall = Box(center=(scene.goal[0] - 3.0, 30.0, 10.0), size=(1.0, 60.0, 20.0))
    closed = dataclasses.replace(scene, static=(*scene.static, wall))
    assert not city_is_connected(closed, 1.0, 0.8)
    with World(scene) as world:  # PyBullet builds it and agrees the formation is free
        pts = np.array([scene.start, scene.goal, *scene.formation.positions])
        assert world.is_free(pts, 0.8).all()


# --- errors ---------------------------------------------------------------------------------


def test_gives_up_naming_the_seed() -> None:
    # full-height, gap-free blocks and a margin wider than a street: no way through
    cfg = RandomCityConfig(
        margin=6.5,  # wider than a street, so even the streets along the map edge close
        endpoint_clearance=7.0,
        start_margin=12.0,
        building_height_min=20.0,
        building_fill=1.0,
        setback_min=0.3,
        setback_max=0.3,
        tree_clusters=0,
        max_attempts=2,
    )
    with pytest.raises(ValueError, match=r"random_city\(seed=42\).*2 attempts"):
        random_city(42, config=cfg)


@pytest.mark.parametrize("seed", [-1, 1.5, True, "3"])
def test_bad_seed(seed: object) -> None:
    with pytest.raises(ValueError, match="seed"):
        random_city(seed)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"street_width": 0.0}, "street_width"),
        ({"street_width": math.nan}, "street_width"),
        ({"building_fill": 1.5}, "building_fill"),
        ({"merge_probability": -0.1}, "merge_probability"),
        ({"num_uavs": 0}, "num_uavs"),
        ({"num_uavs": 2.5}, "num_uavs"),
        ({"num_dynamic": True}, "num_dynamic"),
        ({"max_attempts": 0}, "max_attempts"),
        ({"max_yaw": 1.0}, "max_yaw"),
        ({"size_x": "150"}, "size_x"),
        ({"setback_min": 2.0, "setback_max": 1.0}, "setback_min"),
        ({"building_height_min": 15.0, "building_height_max": 10.0}, "building_height_min"),
        ({"building_height_max": 25.0}, "building_height_max"),
        ({"dynamic_speed_min": 1.0, "dynamic_speed_max": 0.5}, "dynamic_speed_min"),
        ({"dynamic_radius_min": 2.5, "dynamic_radius_max": 2.0}, "dynamic_radius_min"),
        ({"dynamic_radius_max": 3.0}, "dynamic_radius_max"),
        ({"window_size": 6.0}, "window_size"),
        (
            {
                "window_size": 5.0,
                "street_width": 8.0,
                "size_z": 5.5,
                "building_height_min": 4.0,
                "building_height_max": 5.0,
            },
            "window_size",
        ),
        ({"flight_altitude": 20.0}, "flight_altitude"),
        ({"endpoint_clearance": 0.8}, "endpoint_clearance"),
        ({"num_uavs": 9, "spacing": 3.0}, "start_margin"),
        ({"num_uavs": 59, "spacing": 1.0, "start_margin": 32.0, "plaza_length": 33.0}, "num_uavs"),
        ({"trunk_height_min": 3.0, "trunk_height_max": 2.0}, "trunk_height_min"),
        ({"crown_radius_min": 0.2}, "crown_radius_min"),
        ({"crown_height_min": 9.0}, "crown_height_min"),
        ({"wall_full_height_probability": 2.0}, "wall_full_height_probability"),
        ({"goal_margin": 14.0}, "goal_margin"),
        ({"plaza_length": 70.0}, "plaza_length"),
        ({"block_size": 50.0}, "block_size"),
    ],
)
def test_bad_config_names_the_field(changes: dict[str, object], field: str) -> None:
    with pytest.raises(ValueError, match=rf"RandomCityConfig\.{field}\b"):
        RandomCityConfig(**changes)  # type: ignore[arg-type]


def test_too_many_parks_for_the_grid() -> None:
    with pytest.raises(ValueError, match=r"RandomCityConfig\.tree_clusters"):
        random_city(0, config=RandomCityConfig(tree_clusters=500))
