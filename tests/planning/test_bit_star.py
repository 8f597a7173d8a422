"""BIT*: correctness of the search on small PyBullet worlds, determinism, budgets, errors."""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator

import numpy as np
import pytest

from uav_env.config import BITStarConfig, PlannerConfig
from uav_env.planning import make_planner
from uav_env.planning.base import Budget, PlanningProblem, PlanResult
from uav_env.planning.bit_star import BITStar, _Search
from uav_env.planning.metrics import check_path, path_length
from uav_env.scenario.scene import Box, Formation, Scene
from uav_env.sim.world import World

MARGIN = 0.5


def _scene(static: tuple[Box, ...]) -> Scene:
    return Scene(
        name="bit_test",
        bounds_min=(0.0, 0.0, 0.0),
        bounds_max=(30.0, 12.0, 6.0),
        start=(2.0, 6.0, 3.0),
        goal=(28.0, 6.0, 3.0),
        formation=Formation(positions=((2.0, 6.0, 3.0),), offsets=((0.0, 0.0, 0.0),)),
        static=static,
    )


# a full-height wall at x = 15 with a gap for y in [9, 12]
WALL = (Box(center=(15.0, 4.5, 3.0), size=(1.0, 9.0, 6.0)),)
# a wall that closes the corridor completely
CLOSED = (Box(center=(15.0, 6.0, 3.0), size=(1.0, 12.0, 6.0)),)


@pytest.fixture(scope="module")
def wall_problem() -> Iterator[PlanningProblem]:
    w = World(_scene(WALL))
    yield PlanningProblem.from_world(w, goal_tolerance=1.0, margin=MARGIN)
    w.close()


@pytest.fixture(scope="module")
def open_problem() -> Iterator[PlanningProblem]:
    w = World(_scene(()))
    yield PlanningProblem.from_world(w, goal_tolerance=1.0, margin=MARGIN)
    w.close()


@pytest.fixture(scope="module")
def wall_result(wall_problem: PlanningProblem) -> PlanResult:
    return make_planner("bit_star").solve(wall_problem, Budget(600), np.random.default_rng(3))


def _optimal_wall_length() -> float:
    """Shortest path around the wall's end (14.5..15.5, y ≤ 9) with clearance MARGIN."""
    # taut string: start → (14.5, 9+m) → (15.5, 9+m) → goal, hugging the edge; the rounded
    # corners (radius m) are slightly shorter, so this is an upper bound within ~0.1 m.
    y = 9.0 + MARGIN
    a = math.hypot(12.5, y - 6.0)
    return 2 * a + 1.0


def test_registry_builds_bit_star() -> None:
    p = make_planner("bit_star", PlannerConfig(), batch_size=50)
    assert isinstance(p, BITStar)
    assert p.bit.batch_size == 50


def test_solves_around_the_wall(wall_problem: PlanningProblem, wall_result: PlanResult) -> None:
    r = wall_result
    assert r.solved
    path = r.path
    np.testing.assert_allclose(path[0], wall_problem.start)
    np.testing.assert_allclose(path[-1], wall_problem.goal)
    assert check_path(wall_problem.world, path, MARGIN)
    assert r.cost == pytest.approx(path_length(path))
    opt = _optimal_wall_length()
    assert opt - 0.2 < r.cost < 1.1 * opt
    assert r.iterations == 600
    assert 0 < r.time_first_solution <= r.total_time


def test_trace_tree_and_snapshots(wall_problem: PlanningProblem, wall_result: PlanResult) -> None:
    r = wall_result
    trace = r.best_cost_trace
    assert trace.shape == (600,)
    finite = trace[np.isfinite(trace)]
    assert np.all(np.diff(finite) <= 1e-12)
    assert finite[-1] == pytest.approx(r.cost)
    nodes, parents = r.tree_nodes, r.tree_parents
    assert len(nodes) == len(parents) == r.num_nodes
    assert np.count_nonzero(parents < 0) == 1
    child = np.flatnonzero(parents >= 0)
    assert np.all(wall_problem.world.segments_free(nodes[parents[child]], nodes[child], MARGIN))
    assert sorted(r.tree_snapshots) == [200, 400, 600]
    sizes = [len(r.tree_snapshots[k][0]) for k in (200, 400, 600)]
    assert sizes[-1] == r.num_nodes  # (not monotone: pruning may shrink the tree)
    assert r.settings["stop"] == "samples"


def test_same_seed_same_path(wall_problem: PlanningProblem) -> None:
    p = make_planner("bit_star")
    a = p.solve(wall_problem, Budget(300), np.random.default_rng(11))
    b = p.solve(wall_problem, Budget(300), np.random.default_rng(11))
    c = p.solve(wall_problem, Budget(300), np.random.default_rng(12))
    np.testing.assert_array_equal(a.path, b.path)
    np.testing.assert_array_equal(a.tree_nodes, b.tree_nodes)
    assert not np.array_equal(a.tree_nodes, c.tree_nodes)


def test_batched_edge_checks_do_not_change_the_search(wall_problem: PlanningProblem) -> None:
    lazy = BITStar(PlannerConfig(), check_batch=1).solve(
        wall_problem, Budget(300), np.random.default_rng(5)
    )
    batched = BITStar(PlannerConfig(), check_batch=8).solve(
        wall_problem, Budget(300), np.random.default_rng(5)
    )
    np.testing.assert_array_equal(lazy.path, batched.path)
    np.testing.assert_array_equal(lazy.tree_parents, batched.tree_parents)
    nb, nl = batched.settings["collision_checks"], lazy.settings["collision_checks"]
    assert isinstance(nb, int) and isinstance(nl, int) and nb >= nl


def test_open_space_zero_samples_connects_straight(open_problem: PlanningProblem) -> None:
    # 26 m apart > r(2 states) = 16 m: no edge without samples; forced r = 30 m connects
    r = BITStar(PlannerConfig()).solve(open_problem, Budget(0), np.random.default_rng(0))
    assert not r.solved and r.iterations == 0
    r = BITStar(PlannerConfig(), r_min=30.0, r_max=30.0).solve(
        open_problem, Budget(0), np.random.default_rng(0)
    )
    assert r.solved
    np.testing.assert_allclose(r.path, [open_problem.start, open_problem.goal])
    assert r.cost == pytest.approx(26.0)


def test_unreachable_goal_is_unsolved() -> None:
    with World(_scene(CLOSED)) as w:
        prob = PlanningProblem.from_world(w, goal_tolerance=1.0, margin=MARGIN)
        r = make_planner("bit_star").solve(prob, Budget(300), np.random.default_rng(0))
    assert not r.solved
    assert r.path.shape == (0, 3) and math.isinf(r.cost) and math.isnan(r.time_first_solution)
    assert r.num_nodes >= 1


def test_time_budget_stops(wall_problem: PlanningProblem) -> None:
    r = make_planner("bit_star").solve(
        wall_problem, Budget(iterations=None, seconds=0.0), np.random.default_rng(0)
    )
    assert r.settings["stop"] == "time"
    assert r.iterations == 0


def test_the_sample_cap_is_the_smaller_of_the_budget_and_n_samples(
    wall_problem: PlanningProblem,
) -> None:
    rng = np.random.default_rng
    r = make_planner("bit_star", n_samples=300).solve(wall_problem, Budget(7000), rng(0))
    assert r.settings["sample_cap"] == 300 and r.iterations <= 300
    r = make_planner("bit_star").solve(wall_problem, Budget(300), rng(0))  # default 7000
    assert r.settings["sample_cap"] == 300
    r = make_planner("bit_star", n_samples=300).solve(
        wall_problem, Budget(iterations=None, seconds=60.0), rng(0)
    )
    assert r.settings["sample_cap"] == 300


def test_informed_samples_lie_in_the_ellipsoid(wall_problem: PlanningProblem) -> None:
    s = _Search(wall_problem, BITStarConfig(), np.random.default_rng(0), capacity=10)
    c_best = 30.0
    pts = s._draw(2000, c_best)
    assert len(pts) > 1000
    f = np.linalg.norm(pts - s.start, axis=1) + np.linalg.norm(pts - s.goal, axis=1)
    assert np.all(f <= c_best + 1e-9)
    assert np.all((pts >= s.lo) & (pts <= s.hi))
    # uniform in the spheroid: the fraction inside the inner spheroid of half the axes is 1/8
    a, b = c_best / 2, math.sqrt(c_best**2 - s.c_min**2) / 2
    local = (pts - 0.5 * (s.start + s.goal)) @ s._rotation_to_world()
    inner = (local[:, 0] / a) ** 2 + (local[:, 1] / b) ** 2 + (local[:, 2] / b) ** 2 <= 0.25
    # the box clips the spheroid (b = 7.9 m > 6 m half-width), so only a loose check
    assert inner.mean() > 0.1


def test_connection_radius_formula(wall_problem: PlanningProblem) -> None:
    cfg = BITStarConfig(r_max=1e6, r_min=1e-6)
    s = _Search(wall_problem, cfg, np.random.default_rng(0), capacity=1000)
    s._add_states(np.full((998, 3), 5.0))  # 1000 states
    box = 30.0 * 12.0 * 6.0
    zeta = 4 / 3 * math.pi
    want = (
        2 * 1.3 * (4 / 3) ** (1 / 3) * (box / zeta) ** (1 / 3) * (math.log(1000) / 1000) ** (1 / 3)
    )
    assert s.connection_radius() == pytest.approx(want)
    assert want < 19.0
    lo = _Search(wall_problem, BITStarConfig(r_min=19.0), np.random.default_rng(0), capacity=1000)
    lo._add_states(np.full((998, 3), 5.0))
    assert lo.connection_radius() == 19.0
    hi = _Search(wall_problem, BITStarConfig(r_max=3.0), np.random.default_rng(0), capacity=10)
    assert hi.connection_radius() == 3.0  # 2 states: the formula gives 16 m


def test_prune_drops_hopeless_states(
    wall_problem: PlanningProblem, wall_result: PlanResult
) -> None:
    s = _Search(wall_problem, BITStarConfig(), np.random.default_rng(0), capacity=2000)
    s.new_batch(1500)
    s.run_batch(math.inf, lambda: None)
    assert math.isfinite(s.c_best)
    s.new_batch(150)  # prunes first
    live = s.status[: s.n] != 2
    f = s.gh[: s.n] + s.h[: s.n]
    samples = s.status[: s.n] == 0
    assert not np.any(samples & (f >= s.c_best))
    assert np.all(f[live & (s.status[: s.n] == 1)] <= s.c_best + 1e-9)


def test_prune_keeps_a_collinear_solution_branch(open_problem: PlanningProblem) -> None:
    # start → m1..m7 → goal on one straight line: f̂(m) = c_best exactly, but these numbers
    # (found by search) give f̂(m) − c_best = 1.8e-15 in floating point; m must stay
    start = np.array([28.46831024813296, 13.801354179272883, 22.731865359248744])
    goal = np.array([14.92268086462857, 15.879364805903112, 23.573571021414224])
    t = np.array([0.1149326332809052, 0.4146558493556708, 0.7111428779897498,
                  0.7290151170763094, 0.7344835717887294, 0.9274239286245599,
                  0.9320596866133782])[:, None]  # fmt: skip
    prob = PlanningProblem(
        open_problem.world, np.zeros(3), np.full(3, 30.0), start, goal, margin=MARGIN
    )
    s = _Search(prob, BITStarConfig(), np.random.default_rng(0), capacity=10)
    s._add_states(start + t * (goal - start))  # indices 2..8
    chain = [0, *range(2, 9), 1]
    for p, c in itertools.pairwise(chain):
        s.status[c] = 1
        s.parent[c] = p
        s.children.setdefault(p, set()).add(c)
        s.g[c] = s.g[p] + float(np.linalg.norm(s.x[c] - s.x[p]))
    c_best = s.c_best
    assert np.max(s.gh[2:9] + s.h[2:9]) > c_best  # the rounding this test is about
    s.prune()
    assert s.c_best == c_best
    assert np.all(s.status[chain] == 1)
    np.testing.assert_array_equal(s.solution_path(), s.x[chain])


def test_bad_options_raise() -> None:
    with pytest.raises(ValueError, match=r"bit_star\.batch_sz: unknown key"):
        BITStar(PlannerConfig(), batch_sz=10)
    with pytest.raises(ValueError, match=r"bit_star\.eta"):
        BITStar(PlannerConfig(), eta=0.5)
    with pytest.raises(ValueError, match="r_min"):
        BITStar(PlannerConfig(), r_min=30.0)
    with pytest.raises(ValueError, match="expected a BITStarConfig"):
        BITStar(PlannerConfig(), bit={"eta": 2.0})


def test_invalid_problem_raises(wall_problem: PlanningProblem) -> None:
    bad = PlanningProblem(
        wall_problem.world,
        wall_problem.bounds_min,
        wall_problem.bounds_max,
        np.array([15.0, 4.0, 3.0]),  # inside the wall
        wall_problem.goal,
        margin=MARGIN,
    )
    with pytest.raises(ValueError, match=r"problem\.start"):
        make_planner("bit_star").solve(bad, Budget(10), np.random.default_rng(0))
