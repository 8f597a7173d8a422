"""The reachability check (issue #12 §2): its answers are proofs, it names where the goal is
closed off, and planning refuses a goal it proves unreachable before any planner runs."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tests.env.envkit import SMALL_SCENE, StraightLinePlanner
from uav_env.config import Config
from uav_env.guidance.mission import PathCache, plan_global_path
from uav_env.planning import Budget
from uav_env.scenario import occupancy as oc
from uav_env.scenario import reachability as rc
from uav_env.scenario.io import get_scene
from uav_env.scenario.scene import Box, Formation, Scene
from uav_env.sim.world import World

MARGIN = 0.8


def box_map(
    name: str, top: tuple[float, float, float], start: tuple[float, float, float],
    goal: tuple[float, float, float], *static: Box,
) -> Scene:  # fmt: skip
    """A map box from the origin to ``top`` with one UAV flying ``start`` → ``goal``."""
    return Scene(
        name=name,
        bounds_min=(0.0, 0.0, 0.0),
        bounds_max=top,
        start=start,
        goal=goal,
        formation=Formation((start,), ((0.0, 0.0, 0.0),)),
        static=static,
    )


def corridor(*static: Box) -> Scene:
    """A 20 m x 6 m x 4 m corridor from x = 1 to x = 19 along its middle."""
    return box_map("corridor", (20.0, 6.0, 4.0), (1.0, 3.0, 2.0), (19.0, 3.0, 2.0), *static)


def wall(thickness: float, gap: float = 0.0) -> Box:
    """A wall across the corridor at x = 10, leaving ``gap`` metres free at y = 6."""
    width = 6.0 - gap
    return Box(center=(10.0, width / 2, 2.0), size=(thickness, width, 4.0))


def test_an_empty_map_is_connected_on_the_first_grid() -> None:
    report = rc.reachability(corridor(), MARGIN)
    assert report.status == "connected" and len(report.resolutions) == 1


@pytest.mark.parametrize("thickness", [4.0, 1.0, 0.2])
def test_a_wall_across_the_map_is_proved_to_disconnect(thickness: float) -> None:
    # a wall thinner than the cells escapes the centre clearance test; the corner test (every
    # corner of a cell within the margin of the wall) proves it on the first, coarse grid
    report = rc.reachability(corridor(wall(thickness)), MARGIN, first_cells=200)
    assert report.status == "disconnected"
    assert report.resolutions[0] > 1.0 > thickness or thickness >= 1.0
    assert len(report.resolutions) == 1
    assert report.enclosed in ("start", "goal")
    assert report.blocking_min is not None and report.blocking_max is not None
    assert report.blocking_min[0] <= 10.0 <= report.blocking_max[0]
    assert report.blocking_max[0] - report.blocking_min[0] <= thickness + 2.0
    assert report.region_xy.shape == report.blocking_xy.shape and report.blocking_xy.any()
    text = report.describe("scene 'corridor'")
    assert "scene 'corridor'" in text and "margin 0.8 m" in text and "x " in text


def test_a_gap_wider_than_the_margin_connects_and_a_narrower_one_does_not() -> None:
    # the gap at y = 6 is a half-channel against the map wall: it needs a width ≥ margin
    assert rc.reachability(corridor(wall(1.0, gap=1.6)), MARGIN).status == "connected"
    assert rc.reachability(corridor(wall(1.0, gap=0.5)), MARGIN).status == "disconnected"


def test_an_undecidable_passage_is_unknown_not_an_error() -> None:
    # a gap of exactly the margin (a zero-width corridor of clearance ≥ 0.8) cannot be
    # decided on any finite grid: the check gives up at its finest grid
    report = rc.reachability(corridor(wall(1.0, gap=MARGIN)), MARGIN, first_cells=200, finest=0.1)
    assert report.status == "unknown"
    assert report.resolution < report.resolutions[0]
    rc.require_reachable(corridor(wall(1.0, gap=MARGIN)), MARGIN)  # does not raise


@pytest.mark.parametrize("max_cells", [rc.REACH_MAX_CELLS, 4000])
def test_the_answers_agree_with_a_fine_occupancy_grid(max_cells: int) -> None:
    # max_cells 4000 stops halving the whole grid at 0.4 m cells: the undecided scenes are
    # then decided (or not) by refining their undecided cells only, with the same proofs
    rng = np.random.default_rng(3)
    decided = refined = 0
    for _ in range(12):
        boxes = [
            Box(
                center=(float(rng.uniform(3, 17)), float(rng.uniform(0, 6)), 2.0),
                size=(float(rng.uniform(0.5, 3)), float(rng.uniform(1, 5)), 4.0),
            )
            for _ in range(4)
        ]
        s = corridor(*boxes)
        if oc.clearance(s, [s.start, s.goal]).min() < MARGIN:
            continue
        report = rc.reachability(s, MARGIN, first_cells=200, max_cells=max_cells)
        grid, origin = oc.occupancy_grid(s, 0.1, MARGIN)
        a = oc.point_cell(grid, origin, 0.1, s.start)
        b = oc.point_cell(grid, origin, 0.1, s.goal)
        fine = a is not None and b is not None and oc.connected(grid, a, b)
        if report.status != "unknown":
            assert (report.status == "connected") == fine
            decided += 1
            refined += report.refined_cells > 0
    assert decided >= 6
    assert refined > 0 if max_cells < rc.REACH_MAX_CELLS else refined == 0


def test_paper_urban_is_connected_and_closing_both_routes_is_found() -> None:
    scene = get_scene("paper_urban")
    assert rc.reachability(scene, MARGIN).status == "connected"
    plug = Box(center=(69.0, 30.0, 10.0), size=(2.0, 5.0, 20.0))  # the narrow passage
    alley = Box(center=(69.0, 57.0, 10.0), size=(2.0, 6.0, 20.0))  # the north alley
    closed = dataclasses.replace(scene, static=(*scene.static, plug, alley))
    report = rc.reachability(closed, MARGIN)
    assert report.status == "disconnected"
    assert report.blocking_min is not None and report.blocking_max is not None
    # the thinnest wall between the two regions is the plugs' x range, not the whole map
    assert report.blocking_min[0] >= 66.0 and report.blocking_max[0] <= 72.0
    assert report.blocking_min[1] <= 30.0 and report.blocking_max[1] >= 57.0


def test_an_end_inside_an_obstacle_is_its_own_region() -> None:
    report = rc.reachability(corridor(Box(center=(19.0, 3.0, 2.0), size=(2.0, 2.0, 2.0))), 0.0)
    assert report.status == "disconnected" and report.enclosed == "goal"


def test_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="margin: must be a finite number ≥ 0"):
        rc.reachability(corridor(), -1.0)
    with pytest.raises(ValueError, match="margin"):
        rc.reachability(corridor(), math.nan)
    with pytest.raises(ValueError, match=r"goal \[30.0, 3.0, 2.0\]: outside the map box"):
        rc.reachability(corridor(), MARGIN, goal=(30.0, 3.0, 2.0))
    with pytest.raises(ValueError, match="first_cells, max_cells: must be ≥ 1"):
        rc.reachability(corridor(), MARGIN, max_cells=0)


def test_require_reachable_names_the_scene_and_the_margin() -> None:
    with pytest.raises(ValueError, match=r"scene 'corridor': .* margin 0.8 m"):
        rc.require_reachable(corridor(wall(1.0)), MARGIN)
    assert rc.require_reachable(corridor(), MARGIN).status == "connected"


def test_planning_refuses_an_unreachable_goal_before_any_planner_runs() -> None:
    closed = dataclasses.replace(
        SMALL_SCENE,
        static=(*SMALL_SCENE.static, Box(center=(30.0, 10.0, 5.0), size=(1.0, 20.0, 10.0))),
    )
    planner = StraightLinePlanner()
    with World(closed) as world, pytest.raises(ValueError) as exc:
        plan_global_path(
            world, planner=planner, planner_config=Config().planner, budget=Budget(7000),
            seed=0, attempts=3, cache=PathCache(),
        )  # fmt: skip
    assert planner.calls == 0
    assert "scene 'small_test'" in str(exc.value) and "margin 0.8 m" in str(exc.value)
    # the open scene plans as before
    with World(SMALL_SCENE) as world:
        path, _ = plan_global_path(
            world, planner=planner, planner_config=Config().planner, budget=Budget(1),
            seed=0, cache=PathCache(),
        )  # fmt: skip
    assert planner.calls == 1 and len(path) == 3


@pytest.mark.parametrize("thickness", [2.0, 1.5, 1.0, 0.2])
def test_a_thin_wall_across_a_large_map_is_proved_to_disconnect(thickness: float) -> None:
    # 400 m x 400 m x 40 m: the finest grid the cell cap allows has 1.47 m cells; the corner
    # test proves any wall whose band within the margin (thickness + 2 x 0.8 m) holds a whole
    # cell wherever the cell boundaries fall, i.e. at least two cells wide: 1.34 m and
    # thicker here. Thinner walls (1 m, 0.2 m) are proved by refining the undecided cells
    # along the wall only (0.74 m cells), not the whole map
    wall_ = Box(center=(200.0, 200.0, 20.0), size=(thickness, 400.0, 40.0))
    big = box_map("big", (400.0, 400.0, 40.0), (5.0, 5.0, 5.0), (395.0, 395.0, 5.0), wall_)
    report = rc.reachability(big, MARGIN)
    assert report.status == "disconnected"
    assert report.blocking_min is not None and report.blocking_max is not None
    assert report.blocking_min[0] <= 200.0 <= report.blocking_max[0]
    assert report.blocking_max[0] - report.blocking_min[0] <= thickness + 4.0
    assert report.enclosed_volume == pytest.approx(400.0 * 400.0 * 40.0 / 2, rel=0.02)
    if thickness < 1.34:
        # refined locally: a band a few cells wide along the wall, a fraction of the map
        assert 0 < report.refined_cells * 8 < rc.REACH_MAX_CELLS
        assert report.refined_factor == 2 and report.resolution < 0.75
        text = report.describe("scene 'big'")
        assert f"1.5 m grid refined to 0.74 m in {report.refined_cells} cells" in text
    else:
        assert report.refined_cells == 0 and report.refined_factor == 1
    for gap in (4.0, 2.0):  # a gap at y = 400 - gap .. 400 (against the map's side: ≥ margin)
        width = 400.0 - gap
        wall_ = Box(center=(200.0, width / 2, 20.0), size=(thickness, width, 40.0))
        report = rc.reachability(dataclasses.replace(big, static=(wall_,)), MARGIN)
        assert report.status == "connected"
        # 2 m: no 1.47 m cell in the gap is clear; 0.74 m cells along the wall are
        assert (report.refined_cells > 0) == (gap == 2.0)


def skewed_wall(thickness: float, gap: float = 0.0) -> Box:
    """:func:`wall` at x = 10.6, where the band within the margin of a 0.2 m wall holds no
    whole cell of the 1.33 m grid of ``first_cells=200``."""
    width = 6.0 - gap
    return Box(center=(10.6, width / 2, 2.0), size=(thickness, width, 4.0))


@pytest.mark.parametrize("gap", [0.0, 0.5])
def test_a_capped_grid_refines_only_the_cells_along_the_wall(gap: float) -> None:
    s = corridor(skewed_wall(0.2, gap))
    whole = rc.reachability(s, MARGIN, first_cells=200)
    assert whole.status == "disconnected" and whole.refined_cells == 0
    assert whole.resolutions[0] > whole.resolution  # the whole grid was halved
    # 1500 cells: halving the whole 225-cell grid (1620 cells) is refused; refining the
    # 45 undecided cells along the wall into 8 each is not
    local = rc.reachability(s, MARGIN, first_cells=200, max_cells=1500)
    assert local.status == "disconnected"
    assert local.refined_cells == 45 and local.refined_factor == 2
    assert local.resolutions == whole.resolutions
    assert local.blocking_min is not None and local.blocking_max is not None
    assert local.blocking_min[0] <= 10.6 <= local.blocking_max[0]
    assert local.region_xy.shape == (15, 5) and local.blocking_xy.any()
    # fewer cells than the undecided ones would take: undecided, not wrong
    capped = rc.reachability(s, MARGIN, first_cells=200, max_cells=300)
    assert capped.status == "unknown" and capped.refined_cells == 0
