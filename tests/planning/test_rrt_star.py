"""RRT* core: tree storage, the algorithm's invariants, budgets, determinism and safety."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.planning.conftest import analytic_path_clearance, wall_scene
from uav_env.config import PlannerConfig, override
from uav_env.planning import make_planner
from uav_env.planning.base import Budget, PlanningProblem, PlanResult
from uav_env.planning.metrics import path_length
from uav_env.planning.rrt_star import RRTStar
from uav_env.planning.tree import Tree
from uav_env.sim.world import World

ITERS = 1500


def _wall_problem(world: World, start: list[float], goal: list[float]) -> PlanningProblem:
    """A problem on the wall scene's box (40 × 20 × 10 m) between ``start`` and ``goal``."""
    return PlanningProblem(
        world=world,
        bounds_min=np.zeros(3),
        bounds_max=np.array([40.0, 20.0, 10.0]),
        start=np.array(start),
        goal=np.array(goal),
    )


# ------------------------------------------------------------------------------------ tree


def _random_tree(n: int, seed: int = 0) -> tuple[Tree, np.ndarray]:
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0, 10, (n, 3))
    tree = Tree(pts[0], capacity=4)
    for i in range(1, n):
        p = int(rng.integers(0, i))
        tree.add(pts[i], p, float(tree.cost[p]) + float(np.linalg.norm(pts[i] - pts[p])))
    return tree, pts


def test_tree_grows_past_its_capacity_and_keeps_everything() -> None:
    tree, pts = _random_tree(100)
    assert tree.n == 100 and tree.capacity >= 100 and tree.num_live == 100
    np.testing.assert_array_equal(tree.positions, pts)
    assert tree.parent[0] == -1
    assert sum(len(c) for c in tree.children[:100]) == 99


def test_tree_nearest_and_near_match_brute_force() -> None:
    tree, pts = _random_tree(300, seed=1)
    rng = np.random.default_rng(2)
    for q in rng.uniform(0, 10, (20, 3)):
        d = np.linalg.norm(pts - q, axis=1)
        assert tree.nearest(q) == int(np.argmin(d))
        idx, dist = tree.near(q, 2.5)
        np.testing.assert_array_equal(idx, np.flatnonzero(d <= 2.5))
        np.testing.assert_allclose(dist, d[d <= 2.5])


def test_tree_reparent_pushes_the_cost_change_down_the_subtree() -> None:
    tree = Tree(np.zeros(3))
    a = tree.add(np.array([1.0, 0, 0]), 0, 1.0)
    b = tree.add(np.array([2.0, 0, 0]), a, 5.0)  # deliberately expensive
    c = tree.add(np.array([3.0, 0, 0]), b, 6.0)
    d = tree.add(np.array([3.0, 1, 0]), c, 7.0)
    tree.reparent(b, 0, 2.0)
    np.testing.assert_allclose(tree.cost[[b, c, d]], [2.0, 3.0, 4.0])
    assert tree.parent[b] == 0 and b in tree.children[0] and b not in tree.children[a]
    np.testing.assert_array_equal(np.sort(tree.subtree(b)), [b, c, d])
    np.testing.assert_array_equal(tree.path_to_root(d), [0, b, c, d])


def test_tree_retired_nodes_leave_the_searches_but_not_the_tree() -> None:
    tree, pts = _random_tree(50, seed=3)
    mask = np.zeros(50, dtype=bool)
    mask[10:30] = True
    mask[0] = False
    assert tree.retire(mask) == 20
    assert tree.retire(mask) == 0  # already retired
    assert tree.num_live == 30 and tree.n == 50
    for q in np.random.default_rng(4).uniform(0, 10, (10, 3)):
        assert not mask[tree.nearest(q)]
        idx, _ = tree.near(q, 100.0)
        np.testing.assert_array_equal(idx, np.flatnonzero(~mask))
    # the drawable view: live nodes only, each attached to its nearest live ancestor
    nodes, parents = tree.live_view()
    live = np.flatnonzero(~mask)
    np.testing.assert_array_equal(nodes, pts[live])
    assert parents[0] == -1 and np.all(parents[1:] >= 0) and np.all(parents[1:] < len(live))
    for k, i in enumerate(live[1:], start=1):
        anc = int(tree.parent[i])
        while mask[anc]:
            anc = int(tree.parent[anc])
        assert live[parents[k]] == anc


def test_tree_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="root"):
        Tree(np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="root"):
        Tree(np.zeros(2))
    with pytest.raises(ValueError, match="capacity"):
        Tree(np.zeros(3), capacity=0)


# ----------------------------------------------------------------------------------- RRT*


@pytest.fixture(scope="module")
def result(wall_problem: PlanningProblem) -> PlanResult:
    return RRTStar(PlannerConfig()).solve(
        wall_problem, Budget(iterations=ITERS), np.random.default_rng(0)
    )


def test_registry_builds_rrt_star() -> None:
    planner = make_planner("rrt_star")
    assert type(planner) is RRTStar and planner.name == "rrt_star"


def test_rrt_star_finds_a_collision_free_path_that_ends_at_the_goal(
    wall_problem: PlanningProblem, result: PlanResult
) -> None:
    assert result.solved
    np.testing.assert_array_equal(result.path[0], wall_problem.start)
    np.testing.assert_array_equal(result.path[-1], wall_problem.goal)
    assert result.cost == pytest.approx(path_length(result.path))
    # independent check against the analytic box distances
    assert analytic_path_clearance(wall_scene(), result.path) >= wall_problem.margin - 1e-2
    # the straight line is blocked: the path must go through the gap in the wall
    assert result.cost > np.linalg.norm(wall_problem.goal - wall_problem.start)
    # (where the path crosses the wall's mid-plane x = 20, interpolated on the crossing
    # segment: inside the gap y ∈ [12, 16] shrunk by the margin on each side)
    crossing = np.flatnonzero(np.diff(np.sign(result.path[:, 0] - 20.0)))
    assert crossing.size == 1
    a, b = result.path[crossing[0]], result.path[crossing[0] + 1]
    y = a[1] + (b[1] - a[1]) * (20.0 - a[0]) / (b[0] - a[0])
    m = wall_problem.margin
    assert 12.0 + m - 1e-2 < y < 16.0 - m + 1e-2
    # the last tree node is within ε_goal of the goal
    assert np.linalg.norm(result.path[-2] - wall_problem.goal) <= wall_problem.goal_tolerance


def test_rrt_star_result_bookkeeping(wall_problem: PlanningProblem, result: PlanResult) -> None:
    assert result.iterations == ITERS
    assert result.best_cost_trace.shape == (ITERS,)
    finite = result.best_cost_trace[np.isfinite(result.best_cost_trace)]
    assert finite.size and np.all(np.diff(finite) <= 1e-12)  # the best cost never rises
    assert result.best_cost_trace[-1] == pytest.approx(path_length(result.raw_path))
    assert 0.0 < result.time_first_solution <= result.total_time
    assert result.num_nodes == len(result.tree_nodes) == len(result.tree_parents)
    assert result.num_nodes <= ITERS + 1
    assert result.tree_parents[0] == -1 and np.all(result.tree_parents[1:] >= 0)
    assert set(result.tree_snapshots) == {500, 1000, 1500}
    sizes = [len(result.tree_snapshots[k][0]) for k in (500, 1000, 1500)]
    assert sizes[0] <= sizes[1] <= sizes[2] == result.num_nodes
    assert result.settings["planner"] == "rrt_star"
    assert result.settings["r_rewire"] == 10.0 and result.settings["margin"] == 0.8
    np.testing.assert_array_equal(result.raw_path, result.path)  # no post-processing


def test_rrt_star_costs_are_consistent_with_the_tree(wall_problem: PlanningProblem) -> None:
    planner = RRTStar(PlannerConfig())
    planner.solve(wall_problem, Budget(iterations=800), np.random.default_rng(3))
    tree = planner.tree
    pos = tree.positions
    par = tree.parent[1 : tree.n]
    edge = np.linalg.norm(pos[1:] - pos[par], axis=1)
    np.testing.assert_allclose(tree.cost[1 : tree.n], tree.cost[par] + edge, atol=1e-9)
    assert np.all(edge <= planner.config.r_rewire + 1e-9)  # parents come from the near set
    assert np.all(wall_problem.world.segments_free(pos[par], pos[1:], wall_problem.margin))


def test_rrt_star_is_deterministic_per_seed(wall_problem: PlanningProblem) -> None:
    def run(seed: int) -> PlanResult:
        return make_planner("rrt_star").solve(
            wall_problem, Budget(iterations=600), np.random.default_rng(seed)
        )

    a, b, c = run(11), run(11), run(12)
    np.testing.assert_array_equal(a.path, b.path)
    np.testing.assert_array_equal(a.best_cost_trace, b.best_cost_trace)
    np.testing.assert_array_equal(a.tree_nodes, b.tree_nodes)
    assert not np.array_equal(a.tree_nodes, c.tree_nodes)


def test_rrt_star_more_iterations_do_not_worsen_the_path(wall_problem: PlanningProblem) -> None:
    res = RRTStar(PlannerConfig()).solve(
        wall_problem, Budget(iterations=3000), np.random.default_rng(5)
    )
    t = res.best_cost_trace
    assert np.all(np.diff(t[np.isfinite(t)]) <= 0.0)  # the best cost never rises
    assert np.isfinite(t[1499]) and t[-1] < t[1499] - 0.05  # and rewiring keeps lowering it


def _hand_tree(problem: PlanningProblem) -> RRTStar:
    """An RRT* reset on the wall scene (wall x ∈ [19.5, 20.5], y ∈ [0, 12]), to build on."""
    planner = RRTStar(PlannerConfig())
    planner._begin(problem, np.random.default_rng(0))
    return planner


def test_choose_parent_takes_the_cheapest_parent_with_a_free_edge(
    wall_problem: PlanningProblem,
) -> None:
    planner = _hand_tree(wall_problem)
    tree = planner.tree
    q_new = np.array([22.0, 10.0, 3.0])  # behind the wall as seen from the start
    i_near = tree.add(np.array([23.0, 10.0, 3.0]), 0, 100.0)  # nearest, dear: 101 via it
    i_free = tree.add(np.array([24.0, 12.0, 3.0]), 0, 50.0)  # 50 + 2.83
    tree.add(np.array([22.0, 7.0, 3.0]), 0, 60.0)  # 60 + 3: free, cheaper than i_near
    tree.add(np.array([17.0, 10.0, 3.0]), 0, 10.0)  # 10 + 5, cheapest, edge through the wall
    near_idx, near_d = tree.near(q_new, planner.radius())
    parent, cost = planner.choose_parent(q_new, i_near, near_idx, near_d)
    assert parent == i_free
    assert cost == pytest.approx(50.0 + math.sqrt(8.0))
    # with nothing cheaper than the nearest node, the nearest node it is
    only = np.array([i_near])
    assert planner.choose_parent(q_new, i_near, only, np.array([1.0])) == (i_near, 101.0)


def test_rewire_reparents_near_nodes_it_makes_cheaper_and_updates_their_subtrees(
    wall_problem: PlanningProblem,
) -> None:
    planner = _hand_tree(wall_problem)
    tree = planner.tree
    i_new = tree.add(np.array([22.0, 10.0, 3.0]), 0, 5.0)
    dear = tree.add(np.array([24.0, 10.0, 3.0]), 0, 50.0)  # 5 + 2 = 7 through i_new
    child = tree.add(np.array([26.0, 10.0, 3.0]), dear, 52.0)
    blocked = tree.add(np.array([18.0, 10.0, 3.0]), 0, 40.0)  # 5 + 4 = 9, but through the wall
    cheap = tree.add(np.array([22.0, 12.0, 3.0]), 0, 6.0)  # 5 + 2 = 7 > 6: stays
    near_idx, near_d = tree.near(tree.position(i_new), planner.radius())
    planner.rewire(i_new, near_idx, near_d)
    assert tree.parent[dear] == i_new and tree.cost[dear] == pytest.approx(7.0)
    assert tree.parent[child] == dear and tree.cost[child] == pytest.approx(9.0)
    assert tree.parent[blocked] == 0 and tree.cost[blocked] == 40.0
    assert tree.parent[cheap] == 0 and tree.cost[cheap] == 6.0
    assert dear in tree.children[i_new] and dear not in tree.children[0]


@pytest.mark.slow
def test_rrt_star_paths_approach_the_optimum_on_the_wall_scene(
    wall_problem: PlanningProblem,
) -> None:
    # measured on seeds 0-5: RRT* 37.9-38.2 m (mean 38.0; BIT* with 7000 samples: 37.6-37.7);
    # the nearest node as parent, RRT's rule, gives 39.1-41.1 m (mean 39.9), and without
    # rewiring too 42.9-55.4 m
    costs = [
        RRTStar(PlannerConfig(), snapshots=False)
        .solve(wall_problem, Budget(iterations=ITERS), np.random.default_rng(seed))
        .cost
        for seed in range(6)
    ]
    assert float(np.mean(costs)) < 38.6


def test_unreachable_goal_gives_an_unsolved_result(enclosed_problem: PlanningProblem) -> None:
    res = RRTStar(PlannerConfig()).solve(
        enclosed_problem, Budget(iterations=400), np.random.default_rng(0)
    )
    assert not res.solved
    assert res.path.shape == (0, 3) and res.raw_path.shape == (0, 3)
    assert res.cost == math.inf and math.isnan(res.time_first_solution)
    assert res.iterations == 400 and np.all(np.isinf(res.best_cost_trace))


def test_zero_iterations_is_an_unsolved_result(wall_problem: PlanningProblem) -> None:
    res = RRTStar(PlannerConfig()).solve(
        wall_problem, Budget(iterations=0), np.random.default_rng(0)
    )
    assert not res.solved and res.iterations == 0 and res.num_nodes == 1
    assert res.best_cost_trace.shape == (0,) and res.tree_snapshots == {}


def test_time_budget_stops_the_search(wall_problem: PlanningProblem) -> None:
    res = RRTStar(PlannerConfig()).solve(
        wall_problem, Budget(iterations=None, seconds=0.3), np.random.default_rng(0)
    )
    assert res.iterations > 0 and res.total_time >= 0.3
    assert res.best_cost_trace.shape == (res.iterations,)
    assert res.tree_snapshots == {}  # no iteration budget to take fractions of
    res0 = RRTStar(PlannerConfig()).solve(
        wall_problem, Budget(iterations=None, seconds=0.0), np.random.default_rng(0)
    )
    assert res0.iterations == 0 and not res0.solved


def test_start_within_the_goal_tolerance_is_solved_without_iterations(
    wall_world: World,
) -> None:
    prob = _wall_problem(wall_world, [2.0, 10.0, 3.0], [4.0, 10.0, 3.0])
    res = RRTStar(PlannerConfig()).solve(prob, Budget(iterations=0), np.random.default_rng(0))
    assert res.solved and res.cost == pytest.approx(2.0)
    np.testing.assert_array_equal(res.path, [[2.0, 10.0, 3.0], [4.0, 10.0, 3.0]])


def test_nan_start_is_a_value_error(wall_world: World) -> None:
    prob = _wall_problem(wall_world, [np.nan, 10.0, 3.0], [38.0, 10.0, 3.0])
    with pytest.raises(ValueError, match=r"problem\.start"):
        RRTStar(PlannerConfig()).solve(prob, Budget(iterations=10), np.random.default_rng(0))


def test_goal_inside_an_obstacle_is_a_value_error(wall_world: World) -> None:
    prob = _wall_problem(wall_world, [2.0, 10.0, 3.0], [20.0, 5.0, 3.0])  # inside the wall
    with pytest.raises(ValueError, match=r"problem\.goal.*collision"):
        RRTStar(PlannerConfig()).solve(prob, Budget(iterations=10), np.random.default_rng(0))


class _BadPostProcess(RRTStar):
    """Post-processing that returns the straight line through the wall."""

    def post_process(self, path: np.ndarray) -> np.ndarray:
        return np.stack([self.start, self.goal])


class _BadTreePath(RRTStar):
    """A tree path that (wrongly) runs straight through the wall."""

    def extract_path(self) -> np.ndarray:
        return np.stack([self.start, 0.5 * (self.start + self.goal), self.goal])


def test_a_colliding_post_processed_path_falls_back_to_the_tree_path(
    wall_problem: PlanningProblem,
) -> None:
    res = _BadPostProcess(PlannerConfig()).solve(
        wall_problem, Budget(iterations=ITERS), np.random.default_rng(0)
    )
    assert res.solved
    np.testing.assert_array_equal(res.path, res.raw_path)
    assert analytic_path_clearance(wall_scene(), res.path) >= wall_problem.margin - 1e-2


def test_a_colliding_path_is_never_returned(wall_problem: PlanningProblem) -> None:
    res = _BadTreePath(PlannerConfig()).solve(
        wall_problem, Budget(iterations=10), np.random.default_rng(0)
    )
    assert not res.solved and res.path.shape == (0, 3) and res.cost == math.inf


@pytest.mark.parametrize("name", ["rrt_star", "dasrrt_star"])
def test_unknown_planner_options_are_value_errors(name: str) -> None:
    with pytest.raises(ValueError, match=r"unknown option.*snapshot"):
        make_planner(name, snapshot=False)


# ------------------------------------------------------------------ goal connection, goal bias


def _fresh(problem: PlanningProblem, **config: float) -> RRTStar:
    planner = RRTStar(PlannerConfig(**config))
    planner._begin(problem, np.random.default_rng(0))
    return planner


def test_goal_extension_inserts_a_chain_that_ends_within_eps_goal(
    wall_problem: PlanningProblem,
) -> None:
    planner = _fresh(wall_problem)
    goal, world = wall_problem.goal, wall_problem.world
    q = np.array([31.0, 6.0, 3.0])
    d = float(np.linalg.norm(goal - q))  # 8.06 m: beyond ε_goal, within r_goal = 10 m
    assert wall_problem.goal_tolerance < d <= 10.0
    assert world.segment_free(q, goal, wall_problem.margin)
    i = planner.tree.add(q, 0, 50.0)
    planner.connect_goal(i)
    planner.update_best()
    # ceil(8.06 / min(δ_max, ε_goal) = 2) = 5 segments: 4 chain nodes on the segment
    chain = np.arange(i + 1, planner.tree.n)
    assert chain.size == 4
    expected = q + (goal - q) * (np.arange(1, 5) / 5)[:, None]
    np.testing.assert_allclose(planner.tree.positions[chain], expected, atol=1e-12)
    np.testing.assert_array_equal(planner.tree.parent[chain], [i, *chain[:-1]])
    np.testing.assert_allclose(planner.tree.cost[chain], 50.0 + d * np.arange(1, 5) / 5)
    assert planner._goal_nodes == [int(chain[-1])]
    assert planner._goal_edges[0] == pytest.approx(d / 5) and d / 5 <= wall_problem.goal_tolerance
    assert planner.c_best == pytest.approx(50.0 + d)
    path = planner.extract_path()
    np.testing.assert_allclose(path[-6:], np.vstack([q, expected, goal]), atol=1e-12)


def test_goal_extension_can_be_switched_off(wall_problem: PlanningProblem) -> None:
    planner = _fresh(wall_problem, goal_connect_radius=0.0)
    i = planner.tree.add(np.array([31.0, 6.0, 3.0]), 0, 50.0)
    planner.connect_goal(i)
    planner.update_best()
    assert planner.tree.n == 2 and planner._goal_nodes == [] and math.isinf(planner.c_best)


def test_goal_extension_needs_a_free_segment(wall_problem: PlanningProblem) -> None:
    planner = _fresh(wall_problem)
    q = np.array([28.5, 10.5, 3.0])  # 9.5 m from the goal, behind the yawed block
    assert wall_problem.world.is_free(q[None, :], wall_problem.margin)[0]
    assert not wall_problem.world.segment_free(q, wall_problem.goal, wall_problem.margin)
    i = planner.tree.add(q, 0, 50.0)
    planner.connect_goal(i)
    assert planner.tree.n == 2 and planner._goal_nodes == []


def test_goal_extension_only_when_it_can_lower_the_best_cost(
    wall_problem: PlanningProblem,
) -> None:
    planner = _fresh(wall_problem)
    planner.c_best = 55.0  # as if a solution of 55 m existed
    q = np.array([31.0, 6.0, 3.0])
    i = planner.tree.add(q, 0, 50.0)  # 50 + 8.06 > 55: cannot improve
    planner.connect_goal(i)
    assert planner.tree.n == 2
    j = planner.tree.add(q + np.array([0.0, 0.0, 0.5]), 0, 40.0)  # 40 + 8.08 < 55
    planner.connect_goal(j)
    assert planner.tree.n == 2 + 1 + 4


def test_goal_bias_samples_the_goal_only_before_a_solution(
    wall_problem: PlanningProblem,
) -> None:
    always = _fresh(wall_problem, goal_bias=1.0)
    np.testing.assert_array_equal(always.sample(), wall_problem.goal)
    always.c_best = 60.0
    q = always.sample()
    assert not np.array_equal(q, wall_problem.goal)
    assert np.all(q >= wall_problem.bounds_min) and np.all(q <= wall_problem.bounds_max)
    # goal_bias = 0 draws nothing: the sample stream is the plain uniform one
    never = _fresh(wall_problem, goal_bias=0.0)
    ref = np.random.default_rng(0)
    np.testing.assert_array_equal(
        never.sample(),
        wall_problem.bounds_min
        + (wall_problem.bounds_max - wall_problem.bounds_min) * ref.random(3),
    )


def test_goal_bias_rate(wall_problem: PlanningProblem) -> None:
    planner = _fresh(wall_problem, goal_bias=0.25)
    hits = sum(bool(np.array_equal(planner.sample(), wall_problem.goal)) for _ in range(4000))
    assert abs(hits / 4000 - 0.25) < 4 * math.sqrt(0.25 * 0.75 / 4000)


def test_core_params_reach_the_settings_and_are_validated() -> None:
    s = RRTStar(PlannerConfig(goal_connect_radius=4.0)).settings()
    assert s["goal_connect_radius"] == 4.0 and s["goal_bias"] == 0.05
    with pytest.raises(ValueError, match="goal_bias"):
        override(PlannerConfig(), {"goal_bias": 1.5})
    with pytest.raises(ValueError, match="goal_connect_radius"):
        override(PlannerConfig(), {"goal_connect_radius": -1.0})


# ------------------------------------------------------------------ budget and problem checks


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"iterations": 1.5}, "iterations"),
        ({"iterations": math.nan}, "iterations"),
        ({"iterations": "100"}, "iterations"),
        ({"iterations": True}, "iterations"),
        ({"iterations": -1}, "iterations"),
        ({"iterations": None, "seconds": -1.0}, "seconds"),
        ({"iterations": None, "seconds": math.nan}, "seconds"),
        ({"iterations": None, "seconds": "1"}, "seconds"),
    ],
)
def test_a_bad_budget_is_a_value_error_naming_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=rf"budget\.{field}"):
        Budget(**kwargs)


def test_budget_takes_numpy_numbers_as_plain_ones() -> None:
    b = Budget(iterations=np.int64(5), seconds=np.float32(0.5))
    assert type(b.iterations) is int and b.iterations == 5
    assert type(b.seconds) is float and b.seconds == 0.5


def test_start_equal_to_goal_is_a_value_error_for_every_planner(wall_world: World) -> None:
    from uav_env.planning import PLANNERS

    prob = _wall_problem(wall_world, [2.0, 10.0, 3.0], [2.0, 10.0, 3.0])
    for name in sorted(n for n in PLANNERS if not n.startswith("ompl_")):
        with pytest.raises(ValueError, match=r"problem\.goal.*coincides"):
            make_planner(name).solve(prob, Budget(iterations=10), np.random.default_rng(0))


def test_every_bad_problem_field_is_a_value_error_naming_it(wall_world: World) -> None:
    import dataclasses

    good = _wall_problem(wall_world, [2.0, 10.0, 3.0], [38.0, 10.0, 3.0])
    good.validate()
    for change, message in (
        ({"start": np.array([2.0, 10.0])}, r"problem\.start: expected shape \(3,\)"),
        ({"bounds_max": np.array([40.0, 0.0, 10.0])}, r"problem\.bounds_max: must exceed"),
        ({"goal_tolerance": 0.0}, r"problem\.goal_tolerance: must be > 0"),
        ({"goal_tolerance": math.nan}, r"problem\.goal_tolerance: must be > 0"),
        ({"margin": -0.1}, r"problem\.margin: must be ≥ 0"),
        ({"start": np.array([-1.0, 10.0, 3.0])}, r"problem\.start: .* is outside the bounds"),
        ({"goal": np.array([38.0, 10.0, 11.0])}, r"problem\.goal: .* is outside the bounds"),
    ):
        with pytest.raises(ValueError, match=message):
            dataclasses.replace(good, **change).validate()


def test_a_budget_with_no_limit_is_a_value_error() -> None:
    with pytest.raises(ValueError, match="budget: give iterations, seconds or both"):
        Budget(iterations=None, seconds=None)
