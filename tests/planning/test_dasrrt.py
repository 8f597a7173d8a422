"""DASRRT*: each module changes what it should (over several seeds), and only that."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from tests.conftest import analytic_distances
from tests.planning.conftest import (
    analytic_path_clearance,
    box_scene,
    first_solution_iteration,
    wall_scene,
)
from uav_env.config import Config, PlannerConfig, override
from uav_env.planning import make_planner
from uav_env.planning.base import Budget, PlanningProblem, PlanResult
from uav_env.planning.dasrrt import DASRRTStar, adaptive_step, ellipse_heuristic
from uav_env.planning.metrics import max_turning_angle_deg, path_length
from uav_env.planning.metrics import resample_path as metrics_resample
from uav_env.planning.rrt_star import RRTStar
from uav_env.planning.smoothing import prune_path
from uav_env.scenario.io import get_scene
from uav_env.sim.world import World

OFF = {"module_b": False, "module_c": False, "module_d": False, "module_e": False}
SEEDS = range(4)
ITERS = 1500

# the 12 module groups of paper Table 4
GROUPS = ["A", "AB", "AC", "AD", "AE", "ABC", "ABD", "ABE", "ACD", "ACE", "ADE", "ABCDE"]


def group_config(group: str) -> PlannerConfig:
    """The PlannerConfig of an ablation group such as ``"ABD"``."""
    return PlannerConfig(**{f"module_{m}": m.upper() in group for m in "bcde"})


def _run(problem: PlanningProblem, cfg: PlannerConfig, seed: int, iters: int = ITERS) -> PlanResult:
    return DASRRTStar(cfg, snapshots=False).solve(
        problem, Budget(iterations=iters), np.random.default_rng(seed)
    )


def test_registry_builds_dasrrt_star() -> None:
    planner = make_planner("dasrrt_star")
    assert type(planner) is DASRRTStar and planner.name == "dasrrt_star"


# ------------------------------------------------------------------------------- module C


def test_adaptive_step_hand_values() -> None:
    # δ = max(2 (1 − exp(−0.8 d)), 0.4)
    assert float(adaptive_step(0.0, 2.0, 0.8, 0.4)) == pytest.approx(0.4)
    assert float(adaptive_step(0.2, 2.0, 0.8, 0.4)) == pytest.approx(0.4)  # 0.295 < δ_min
    assert float(adaptive_step(1.0, 2.0, 0.8, 0.4)) == pytest.approx(2 * (1 - math.exp(-0.8)))
    assert float(adaptive_step(1.0, 2.0, 0.8, 0.4)) == pytest.approx(1.101342, abs=1e-6)
    assert float(adaptive_step(10.0, 2.0, 0.8, 0.4)) == pytest.approx(1.999329, abs=1e-6)
    np.testing.assert_allclose(
        adaptive_step(np.array([0.0, 1.0, 10.0]), 2.0, 0.8, 0.4),
        [0.4, 1.101342, 1.999329],
        atol=1e-6,
    )


def test_step_size_follows_the_nearest_nodes_clearance(wall_problem: PlanningProblem) -> None:
    planner = DASRRTStar(PlannerConfig(step_mode="paper"))
    planner._begin(wall_problem, np.random.default_rng(0))
    tree = planner.tree
    near_wall = tree.add(np.array([18.0, 8.0, 3.0]), 0, 16.0)  # 1.5 m from the wall face
    open_air = tree.add(np.array([6.0, 17.0, 5.0]), 0, 8.0)
    d = wall_problem.world.clearance(tree.positions[[near_wall, open_air]], radius=10.0)
    assert d[0] == pytest.approx(1.5, abs=1e-2)
    s_wall, s_open = planner.step_size(near_wall), planner.step_size(open_air)
    assert s_wall == pytest.approx(float(adaptive_step(d[0], 2.0, 0.8, 0.4)), rel=1e-9)
    assert s_open == pytest.approx(float(adaptive_step(d[1], 2.0, 0.8, 0.4)), rel=1e-9)
    assert s_wall < s_open <= 2.0
    # the step actually taken
    q = planner.steer(near_wall, np.array([10.0, 8.0, 3.0]))
    assert q is not None and np.linalg.norm(q - tree.position(near_wall)) == pytest.approx(s_wall)
    off = DASRRTStar(PlannerConfig(module_c=False))
    off._begin(wall_problem, np.random.default_rng(0))
    assert off.step_size(0) == 2.0


def test_fallback_mode_steps_full_first_then_adaptive(wall_problem: PlanningProblem) -> None:
    planner = DASRRTStar(PlannerConfig())  # default: step_mode = "fallback"
    assert planner.config.step_mode == "fallback"
    planner._begin(wall_problem, np.random.default_rng(0))
    tree = planner.tree
    near_wall = tree.add(np.array([18.0, 8.0, 3.0]), 0, 16.0)  # 1.5 m from the wall face
    assert planner.step_size(near_wall) == 2.0  # the full step first
    s_ad = planner.adaptive_step_size(near_wall)
    assert s_ad == pytest.approx(float(adaptive_step(1.5, 2.0, 0.8, 0.4)), rel=1e-3)
    q = planner.retry_steer(near_wall, np.array([25.0, 8.0, 3.0]))
    assert q is not None
    np.testing.assert_allclose(q, [18.0 + s_ad, 8.0, 3.0], atol=1e-9)
    # nothing different to try: q_rand within the adaptive step, C off, or the paper's mode
    assert planner.retry_steer(near_wall, np.array([18.5, 8.0, 3.0])) is None
    off = DASRRTStar(PlannerConfig(module_c=False))
    off._begin(wall_problem, np.random.default_rng(0))
    off.tree.add(np.array([18.0, 8.0, 3.0]), 0, 16.0)
    assert off.retry_steer(1, np.array([25.0, 8.0, 3.0])) is None
    paper = DASRRTStar(PlannerConfig(step_mode="paper"))
    paper._begin(wall_problem, np.random.default_rng(0))
    paper.tree.add(np.array([18.0, 8.0, 3.0]), 0, 16.0)
    assert paper.retry_steer(1, np.array([25.0, 8.0, 3.0])) is None


def test_fallback_adds_the_adaptive_step_node_when_the_full_step_collides(
    wall_problem: PlanningProblem,
) -> None:
    world, margin = wall_problem.world, wall_problem.margin
    planner = DASRRTStar(PlannerConfig(module_b=False, module_d=False, module_e=False))
    planner._begin(wall_problem, np.random.default_rng(0))
    q0 = np.array([16.9, 8.0, 3.0])  # 2.6 m in front of the wall face x = 19.5
    i = planner.tree.add(q0, 0, 15.0)
    s_ad = planner.adaptive_step_size(i)
    full, short = q0 + np.array([2.0, 0, 0]), q0 + np.array([s_ad, 0, 0])
    assert not world.segment_free(q0, full, margin) and world.segment_free(q0, short, margin)
    planner.sample = lambda: np.array([30.0, 8.0, 3.0])  # type: ignore[method-assign]
    planner.iterate()
    assert planner.tree.n == 3
    np.testing.assert_allclose(planner.tree.position(2), short, atol=1e-9)
    assert planner.tree.parent[2] == i
    # the paper's mode takes the adaptive step directly: the same node
    paper = DASRRTStar(
        PlannerConfig(module_b=False, module_d=False, module_e=False, step_mode="paper")
    )
    paper._begin(wall_problem, np.random.default_rng(0))
    paper.tree.add(q0, 0, 15.0)
    paper.sample = lambda: np.array([30.0, 8.0, 3.0])  # type: ignore[method-assign]
    paper.iterate()
    np.testing.assert_allclose(paper.tree.position(2), short, atol=1e-9)


def test_dasrrt_params_are_validated_and_recorded() -> None:
    with pytest.raises(ValueError, match=r"PlannerConfig.step_mode: 'always' is not one of"):
        PlannerConfig(step_mode="always")
    with pytest.raises(ValueError, match=r"planner.focus_out_of_box: 'wrap' is not one of"):
        override(Config(), {"planner": {"focus_out_of_box": "wrap"}})
    s = DASRRTStar(PlannerConfig()).settings()
    assert s["focus_out_of_box"] == "resample" and s["step_mode"] == "fallback"
    assert s["clearance_beyond_margin"] is False


def test_clearance_beyond_margin_shortens_the_step(wall_problem: PlanningProblem) -> None:
    planner = DASRRTStar(PlannerConfig(clearance_beyond_margin=True))
    planner._begin(wall_problem, np.random.default_rng(0))
    i = planner.tree.add(np.array([18.0, 8.0, 3.0]), 0, 16.0)  # clearance 1.5 m
    assert planner.adaptive_step_size(i) == pytest.approx(
        float(adaptive_step(1.5 - 0.8, 2.0, 0.8, 0.4)), rel=1e-3
    )


def test_module_b_resamples_out_of_box_focus_points_by_default(
    wall_problem: PlanningProblem,
) -> None:
    # wall scene: ball radius ‖q_goal − q_start‖ = 36 m around the goal, box 40 × 20 × 10 m
    planner = DASRRTStar(PlannerConfig(**{**OFF, "module_b": True}, p_f=1.0, p_g=1.0))
    planner._begin(wall_problem, np.random.default_rng(1))
    planner.c_best = 1e3  # past the first solution: no goal-bias draws
    q = np.array([planner.sample() for _ in range(500)])
    lo, hi = wall_problem.bounds_min, wall_problem.bounds_max
    assert not np.any((q == lo) | (q == hi))
    clamp = DASRRTStar(
        PlannerConfig(**{**OFF, "module_b": True}, p_f=1.0, p_g=1.0, focus_out_of_box="clamp")
    )
    clamp._begin(wall_problem, np.random.default_rng(1))
    clamp.c_best = 1e3
    qc = np.array([clamp.sample() for _ in range(500)])
    assert np.mean(np.any((qc == lo) | (qc == hi), axis=1)) > 0.5


def test_clearance_is_queried_once_per_node_and_capped(wall_problem: PlanningProblem) -> None:
    planner = DASRRTStar(PlannerConfig())
    planner._begin(wall_problem, np.random.default_rng(0))
    tree = planner.tree
    calls: list[int] = []
    world = wall_problem.world

    class Counting:
        def clearance(self, points: np.ndarray, radius: float) -> np.ndarray:
            calls.append(len(points))
            return world.clearance(points, radius=radius)

    planner.world = Counting()  # type: ignore[assignment]
    a = tree.add(np.array([6.0, 17.0, 5.0]), 0, 8.0)  # 6.04 m from a box: inside the horizon
    b = tree.add(np.array([10.0, 2.0, 9.0]), 0, 9.0)  # 7.16 m: beyond the 6.25 m horizon
    ca = planner.node_clearance(a)
    assert ca == pytest.approx(float(world.clearance(tree.position(a)[None, :], 10.0)[0]))
    assert planner.node_clearance(a) == ca and tree.clearance[a] == ca
    assert planner.node_clearance(b) == pytest.approx(5.0 / 0.8)  # capped at the horizon
    assert calls == [1, 1]


# ------------------------------------------------------------------------------- module D


def test_ellipse_heuristic_hand_value() -> None:
    s, g = np.zeros(3), np.array([4.0, 0.0, 0.0])
    np.testing.assert_allclose(
        ellipse_heuristic(np.array([[2.0, 0, 0], [2.0, 1.5, 0], [0, 3.0, 0]]), s, g),
        [4.0, 5.0, 8.0],
    )


@pytest.mark.slow
def test_pruning_lowers_the_live_node_count(wall_problem: PlanningProblem) -> None:
    for seed in SEEDS:
        plain = _run(wall_problem, PlannerConfig(**OFF), seed)
        pruned = _run(wall_problem, PlannerConfig(**{**OFF, "module_d": True}), seed)
        assert plain.solved and pruned.solved
        assert plain.num_nodes == len(plain.tree_nodes)
        assert pruned.num_nodes == len(pruned.tree_nodes)
        assert pruned.num_nodes < 0.5 * plain.num_nodes  # measured 0.28-0.38 (seeds 0-29)


def test_live_nodes_all_lie_in_the_informed_ellipsoid(wall_problem: PlanningProblem) -> None:
    planner = DASRRTStar(PlannerConfig(**{**OFF, "module_d": True}))
    res = planner.solve(wall_problem, Budget(iterations=ITERS), np.random.default_rng(2))
    tree = planner.tree
    live = tree.live[: tree.n]
    phi = ellipse_heuristic(tree.positions, wall_problem.start, wall_problem.goal)
    c_best = res.best_cost_trace[-1]
    assert np.all(phi[live] <= c_best + 1e-9)
    assert res.num_nodes == int(live.sum()) < tree.n  # some nodes were retired
    # the best path never loses a node to pruning
    best = planner._goal_nodes[int(np.argmin(planner.goal_link_costs()))]
    assert np.all(live[tree.path_to_root(best)])


# ------------------------------------------------------------------------------- module E


@pytest.mark.slow
def test_path_optimisation_lowers_the_turning_angle(wall_problem: PlanningProblem) -> None:
    for seed in SEEDS:
        plain = _run(wall_problem, PlannerConfig(**OFF), seed)
        smooth = _run(wall_problem, PlannerConfig(**{**OFF, "module_e": True}), seed)
        assert plain.solved and smooth.solved
        # same tree (module E acts only after the search), so the raw paths coincide
        np.testing.assert_array_equal(plain.raw_path, smooth.raw_path)
        # measured ratio 0.02-0.23 (seeds 0-29)
        assert max_turning_angle_deg(smooth.path) < 0.3 * max_turning_angle_deg(plain.path)
        # pruning never lengthens the tree path; smoothing rounds its corners, which can
        # cost a little length (seed 7: 38.35 -> 38.39 m) but usually saves some
        assert smooth.cost < 1.01 * plain.cost
        assert analytic_path_clearance(wall_scene(), smooth.path) >= wall_problem.margin - 1e-2
        # resampled at the smoothing interval, endpoints exact
        seg = np.linalg.norm(np.diff(smooth.path, axis=0), axis=1)
        assert seg.max() <= 0.25
        np.testing.assert_array_equal(smooth.path[-1], wall_problem.goal)


def test_path_optimisation_falls_back_to_the_pruned_path(wall_problem: PlanningProblem) -> None:
    # a smoothing weight so large the first solve flattens the path through the wall and one
    # iteration cannot repair it: the pruned path (collision-free) is returned instead
    cfg = PlannerConfig(**{**OFF, "module_e": True}, lambda_s=1e6, smooth_iters=1)
    res = _run(wall_problem, cfg, 0)
    assert res.solved
    world, margin = wall_problem.world, wall_problem.margin
    pruned = prune_path(res.raw_path, lambda a, b: world.segments_free(a, b, margin))
    np.testing.assert_array_equal(res.path, pruned)  # pruned, not resampled and smoothed
    assert path_length(res.path) <= path_length(res.raw_path)
    assert analytic_path_clearance(wall_scene(), res.path) >= wall_problem.margin - 1e-2


# ------------------------------------------------------------------------------- module B


@pytest.mark.slow
def test_guided_sampling_finds_a_first_solution_sooner(wide_problem: PlanningProblem) -> None:
    cap = 1500
    plain, guided = [], []
    for seed in range(30):
        r = _run(wide_problem, PlannerConfig(**OFF), seed, cap)
        plain.append(first_solution_iteration(r.best_cost_trace, cap))
        r = _run(wide_problem, PlannerConfig(**{**OFF, "module_b": True}), seed, cap)
        guided.append(first_solution_iteration(r.best_cost_trace, cap))
    assert np.mean(guided) < 0.85 * np.mean(plain)


def test_guided_sampling_changes_only_the_samples(wall_problem: PlanningProblem) -> None:
    planner = DASRRTStar(PlannerConfig(**{**OFF, "module_b": True}, p_f=1.0, p_g=1.0))
    planner._begin(wall_problem, np.random.default_rng(0))
    q = np.array([planner.sample() for _ in range(500)])
    r = np.linalg.norm(q - wall_problem.goal, axis=1)
    assert np.all(r <= np.linalg.norm(wall_problem.goal - wall_problem.start) + 1e-9)
    assert np.all(q >= wall_problem.bounds_min) and np.all(q <= wall_problem.bounds_max)


# ------------------------------------------------------------------------------- together


def test_all_modules_off_is_exactly_plain_rrt_star(wall_problem: PlanningProblem) -> None:
    a = _run(wall_problem, PlannerConfig(**OFF), 7, 800)
    b = RRTStar(PlannerConfig(), snapshots=False).solve(
        wall_problem, Budget(iterations=800), np.random.default_rng(7)
    )
    np.testing.assert_array_equal(a.path, b.path)
    np.testing.assert_array_equal(a.tree_nodes, b.tree_nodes)
    assert a.num_nodes == b.num_nodes


@pytest.mark.slow
@pytest.mark.parametrize("group", GROUPS)
def test_every_ablation_group_runs_from_configuration(
    wall_problem: PlanningProblem, group: str
) -> None:
    res = _run(wall_problem, group_config(group), 0, ITERS)
    for m in "bcde":
        assert res.settings[f"module_{m}"] == (m.upper() in group)
    assert res.solved
    assert analytic_path_clearance(wall_scene(), res.path) >= wall_problem.margin - 1e-2


def test_full_dasrrt_is_deterministic_per_seed(wall_problem: PlanningProblem) -> None:
    a, b = _run(wall_problem, PlannerConfig(), 3, 800), _run(wall_problem, PlannerConfig(), 3, 800)
    np.testing.assert_array_equal(a.path, b.path)
    np.testing.assert_array_equal(a.best_cost_trace, b.best_cost_trace)
    c = _run(wall_problem, PlannerConfig(), 4, 800)  # and the seed is what decides
    assert not np.array_equal(a.tree_nodes, c.tree_nodes)


def test_smoothing_parameters_are_recorded(wall_problem: PlanningProblem) -> None:
    planner = DASRRTStar(PlannerConfig(smooth_spread=4))
    assert planner.settings()["smooth_spread"] == 4


def test_unreachable_goal_with_every_module_on(enclosed_problem: PlanningProblem) -> None:
    res = _run(enclosed_problem, PlannerConfig(), 0, 300)
    assert not res.solved and res.path.shape == (0, 3) and res.cost == math.inf


# ------------------------------------------------------------------------------- paper scene


@pytest.fixture(scope="module")
def urban_problem() -> Iterator[PlanningProblem]:
    world = World(get_scene("paper_urban"))
    yield PlanningProblem.from_world(world)
    world.close()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["rrt_star", "dasrrt_star"])
def test_paper_urban_path_is_collision_free_by_analytic_geometry(
    urban_problem: PlanningProblem, name: str
) -> None:
    planner = make_planner(name, snapshots=False)
    res = planner.solve(urban_problem, Budget(iterations=7000), np.random.default_rng(2))
    assert res.solved
    straight = float(np.linalg.norm(urban_problem.goal - urban_problem.start))
    assert straight < res.cost < 1.3 * straight
    pts = metrics_resample(res.path, 0.05)
    d = analytic_distances(urban_problem.world.scene, pts).min(axis=0)
    assert d.min() >= urban_problem.margin - 1e-2
    if name == "dasrrt_star":
        assert isinstance(planner, DASRRTStar)
        tree = planner.tree
        assert res.num_nodes == int(tree.live[: tree.n].sum()) < tree.n  # D retired some
        assert max_turning_angle_deg(res.path) < 10.0


def test_open_space_gives_the_straight_segment() -> None:
    scene = box_scene("open", (0, 0, 0), (40, 20, 10), (2, 10, 3), (38, 10, 3), ())
    world = World(scene)
    try:
        prob = PlanningProblem.from_world(world)
        dasrrt = _run(prob, PlannerConfig(), 0, 600)
        plain = _run(prob, PlannerConfig(**OFF), 0, 600)
    finally:
        world.close()
    # module E prunes any tree path in open space to the single start → goal segment
    np.testing.assert_array_equal(dasrrt.path, [[2, 10, 3], [38, 10, 3]])
    assert dasrrt.cost == pytest.approx(36.0)
    assert 36.0 < plain.cost < 1.1 * 36.0  # RRT* itself is only near-optimal


@pytest.mark.slow
def test_dasrrt_solves_paper_urban_at_the_papers_iteration_budget(
    urban_problem: PlanningProblem,
) -> None:
    # regression for issue 3: before the goal extension, the resampled focus samples and the
    # fallback step, DASRRT* solved 6 of seeds 0–19 (seeds 0 and 1 among the failures)
    for seed in range(4):
        res = make_planner("dasrrt_star", snapshots=False).solve(
            urban_problem, Budget(iterations=7000), np.random.default_rng(seed)
        )
        assert res.solved, f"seed {seed}"
        # the grid shortest path is 161.5 m (1.13 × the 143 m straight line), the paper's
        # 161.13 m; a run may settle in a longer corridor (up to 168 m measured)
        straight = float(np.linalg.norm(urban_problem.goal - urban_problem.start))
        assert res.cost < 1.2 * straight
        assert max_turning_angle_deg(res.path) < 10.0
