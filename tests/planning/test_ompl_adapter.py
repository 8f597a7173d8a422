"""OMPL adapter: settings recorded, stop conditions, re-validation of OMPL's paths, errors."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import numpy.typing as npt
import pytest

from uav_env.config import OMPLConfig, PlannerConfig
from uav_env.planning import make_planner
from uav_env.planning.base import Budget, PlanningProblem
from uav_env.planning.metrics import check_path
from uav_env.planning.ompl_adapter import OMPLRRTStar
from uav_env.scenario.scene import Box, Formation, Scene
from uav_env.sim.world import World

pytest.importorskip("ompl")
pytestmark = pytest.mark.ompl

MARGIN = 0.5


@pytest.fixture(scope="module")
def world() -> Iterator[World]:
    scene = Scene(
        name="ompl_test",
        bounds_min=(0.0, 0.0, 0.0),
        bounds_max=(30.0, 12.0, 6.0),
        start=(2.0, 6.0, 3.0),
        goal=(28.0, 6.0, 3.0),
        formation=Formation(positions=((2.0, 6.0, 3.0),), offsets=((0.0, 0.0, 0.0),)),
        static=(Box(center=(15.0, 4.5, 3.0), size=(1.0, 9.0, 6.0)),),
    )
    w = World(scene)
    yield w
    w.close()


@pytest.fixture(scope="module")
def problem(world: World) -> PlanningProblem:
    return PlanningProblem.from_world(world, goal_tolerance=1.0, margin=MARGIN)


class _LyingWorld:
    """A world whose points are all free but whose segments all collide."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.scene = world.scene

    def clearance(self, points: npt.ArrayLike, radius: float = math.inf) -> npt.NDArray[np.float64]:
        return np.full(len(np.atleast_2d(points)), 10.0)

    def is_free(self, points: npt.ArrayLike, margin: float) -> npt.NDArray[np.bool_]:
        return np.ones(len(np.atleast_2d(points)), dtype=bool)

    def segments_free(
        self, a: npt.ArrayLike, b: npt.ArrayLike, margin: float
    ) -> npt.NDArray[np.bool_]:
        return np.zeros(len(np.atleast_2d(a)), dtype=bool)


def test_rrt_star_solves_and_records_settings(problem: PlanningProblem) -> None:
    r = make_planner("ompl_rrt_star").solve(problem, Budget(1500), np.random.default_rng(0))
    assert r.solved
    assert check_path(problem.world, r.path, MARGIN)
    np.testing.assert_allclose(r.path[0], problem.start)
    np.testing.assert_allclose(r.path[-1], problem.goal)  # the exact goal was connected
    assert r.settings["goal_connected"] is True
    assert np.linalg.norm(r.raw_path[-1] - problem.goal) <= 1.0 + 1e-9  # OMPL's goal region
    assert r.iterations == 1500
    assert r.settings["stop"] == "iterations"
    assert r.settings["range"] == PlannerConfig().delta_max
    assert r.settings["validity_resolution_m"] == pytest.approx(0.2)
    assert r.settings["validity_resolution"] == pytest.approx(0.2 / math.sqrt(30**2 + 12**2 + 6**2))
    assert r.settings["collision"] is False
    assert len(r.best_cost_trace) == 1500
    assert r.cost == pytest.approx(np.linalg.norm(np.diff(r.path, axis=0), axis=1).sum())
    assert 0 < r.time_first_solution <= r.total_time
    assert sorted(r.tree_snapshots) == [500, 1000, 1500]
    assert len(r.tree_nodes) == len(r.tree_parents) == r.num_nodes
    assert np.count_nonzero(r.tree_parents < 0) == 1


def test_second_plan_in_a_process_is_not_seeded(problem: PlanningProblem) -> None:
    p = make_planner("ompl_rrt_star")
    p.solve(problem, Budget(10), np.random.default_rng(0))
    b = p.solve(problem, Budget(10), np.random.default_rng(0))
    assert b.settings["seed_effective"] is False


def test_bit_star_counts_samples(problem: PlanningProblem) -> None:
    r = make_planner("ompl_bit_star", batch_size=100).solve(
        problem, Budget(300), np.random.default_rng(0)
    )
    assert r.solved and check_path(problem.world, r.path, MARGIN)
    assert r.settings["samples_per_batch"] == 100
    assert r.settings["rewire_factor"] == 1.3
    assert r.iterations >= 300
    assert r.iterations % 100 == 0


def test_aorrtc_stops_on_time(problem: PlanningProblem) -> None:
    r = make_planner("ompl_aorrtc").solve(
        problem, Budget(iterations=None, seconds=0.3), np.random.default_rng(0)
    )
    assert r.settings["stop"] == "time"
    assert r.solved and check_path(problem.world, r.path, MARGIN)
    assert 0.3 <= r.total_time < 5.0
    # an iteration budget alone falls back to fallback_seconds
    r = make_planner("ompl_aorrtc", fallback_seconds=0.2).solve(
        problem, Budget(500), np.random.default_rng(0)
    )
    assert r.settings["stop"] == "time"


def test_colliding_path_is_unsolved(problem: PlanningProblem) -> None:
    liar = _LyingWorld(problem.world)
    bad = PlanningProblem(
        liar,  # type: ignore[arg-type]
        problem.bounds_min,
        problem.bounds_max,
        problem.start,
        problem.goal,
        goal_tolerance=1.0,
        margin=MARGIN,
    )
    r = make_planner("ompl_rrt_star").solve(bad, Budget(200), np.random.default_rng(0))
    assert r.settings["status"] == "Exact solution"  # OMPL believed the points
    assert r.settings["collision"] is True
    assert not r.solved and r.path.shape == (0, 3) and math.isinf(r.cost)


def test_zero_iterations_is_unsolved(problem: PlanningProblem) -> None:
    r = make_planner("ompl_rrt_star").solve(problem, Budget(0), np.random.default_rng(0))
    assert not r.solved and r.settings["status"] == "not run"


def test_bad_options_raise() -> None:
    with pytest.raises(ValueError, match=r"ompl_rrt_star\.resolution: unknown key"):
        OMPLRRTStar(PlannerConfig(), resolution=0.1)
    with pytest.raises(ValueError, match=r"ompl_rrt_star\.resolution_m"):
        OMPLRRTStar(PlannerConfig(), resolution_m=0.0)
    with pytest.raises(ValueError, match="expected an OMPLConfig"):
        OMPLRRTStar(PlannerConfig(), ompl={"simplify": True})
    assert OMPLRRTStar(PlannerConfig(), ompl=OMPLConfig(simplify=True)).ompl_config.simplify


@pytest.mark.slow
def test_simplified_path_is_revalidated(problem: PlanningProblem) -> None:
    # OMPL's generator is process-global and seeded by the first solve of a process, so one
    # solve's outcome depends on the tests that ran before it (a simplified path that
    # collides is, rightly, an unsolved run). Over a few solves some succeed whatever the
    # order, and every path reported is collision-free.
    planner = make_planner("ompl_informed_rrt_star", simplify=True)
    results = [planner.solve(problem, Budget(3000), np.random.default_rng(s)) for s in range(4)]
    solved = [r for r in results if r.solved]
    assert solved and all(r.settings["simplify"] is True for r in results)
    for r in solved:
        assert check_path(problem.world, r.path, MARGIN)
        assert len(r.path) <= len(r.raw_path) + 1
