"""DASRRT*: each module changes what it should (over several seeds), and only that."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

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
from uav_env.scenario.scene import Box, Scene
from uav_env.sim.world import SegmentStatus, World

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


WallRuns = Callable[[PlannerConfig, int], PlanResult]

# The tests that read wall_runs share its runs (a run is a function of its configuration
# and seed: test_full_dasrrt_is_deterministic_per_seed); make test's --dist loadgroup puts
# them on one worker.
WALL_RUNS = pytest.mark.xdist_group("dasrrt_wall_runs")


@pytest.fixture(scope="module")
def wall_runs(wall_problem: PlanningProblem) -> WallRuns:
    """``_run(wall_problem, cfg, seed)`` at ITERS iterations, each (cfg, seed) run once: the
    all-off runs are both the pruning's and the smoothing's baseline, and groups A, AD and
    AE are their seed-0 runs."""
    done: dict[tuple[PlannerConfig, int], PlanResult] = {}

    def run(cfg: PlannerConfig, seed: int) -> PlanResult:
        if (cfg, seed) not in done:
            done[cfg, seed] = _run(wall_problem, cfg, seed)
        return done[cfg, seed]

    return run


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
    planner = DASRRTStar(PlannerConfig(step_mode="fallback"))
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
    planner = DASRRTStar(
        PlannerConfig(module_b=False, module_d=False, module_e=False, step_mode="fallback")
    )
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
    # the default ("graze") does not retry: the full step ends 0.6 m from the face, inside
    # δ_safe, so the shorter step would only stop in front of the wall
    graze = DASRRTStar(PlannerConfig(module_b=False, module_d=False, module_e=False))
    assert graze.config.step_mode == "graze"
    graze._begin(wall_problem, np.random.default_rng(0))
    graze.tree.add(q0, 0, 15.0)
    assert graze.retry_steer(1, np.array([30.0, 8.0, 3.0])) is None
    graze.sample = lambda: np.array([30.0, 8.0, 3.0])  # type: ignore[method-assign]
    graze.iterate()
    assert graze.tree.n == 2  # no node added


def pillar_scene() -> Scene:
    """A node at the origin (z = 5 m) between a wall 1 m below it (y ≤ −1) and a thin pillar
    (x ∈ [1.45, 1.6], y ∈ [0.75, 0.9]) beside the +x direction, 1.63 m away."""
    boxes = (
        Box((5.0, -5.5, 5.0), (30.0, 9.0, 10.0)),  # y ∈ [−10, −1]
        Box((1.525, 0.825, 5.0), (0.15, 0.15, 10.0)),  # the pillar
    )
    return box_scene("pillar", (-5, -10, 0), (15, 10, 10), (-3, 5, 5), (12, 5, 5), boxes)


def test_graze_mode_retries_when_the_full_step_ends_free() -> None:
    # Hand values: the node's clearance is 1.0 m (the wall face y = −1; the pillar's corner
    # (1.45, 0.75) is 1.63 m away), so δ = 2 (1 − e^−0.8) = 1.101342 m. Toward +x the 2 m
    # edge passes the pillar 0.75 m off (< δ_safe = 0.8 m): it collides, but its end (2, 0)
    # is 0.85 m from the pillar: free, a graze. The 1.101 m edge ends 0.827 m from the
    # pillar: free. So the retry adds the node at (1.101342, 0, 5).
    world = World(pillar_scene())
    try:
        problem = PlanningProblem.from_world(world)
        q0, q_rand = np.array([0.0, 0.0, 5.0]), np.array([10.0, 0.0, 5.0])
        full = q0 + np.array([2.0, 0.0, 0.0])
        step = 2.0 * (1.0 - math.exp(-0.8))
        short = q0 + np.array([step, 0.0, 0.0])
        assert not world.segment_free(q0, full, 0.8) and world.is_free(full[None, :], 0.8)[0]
        assert world.segment_free(q0, short, 0.8)
        graze = DASRRTStar(PlannerConfig(module_b=False, module_d=False, module_e=False))
        graze._begin(problem, np.random.default_rng(0))
        i = graze.tree.add(q0, 0, 6.0)
        assert graze.node_clearance(i) == pytest.approx(1.0, abs=1e-3)
        assert graze.adaptive_step_size(i) == pytest.approx(1.101342, abs=1e-3)
        q = graze.retry_steer(i, q_rand)
        assert q is not None
        np.testing.assert_allclose(q, [graze.adaptive_step_size(i), 0.0, 5.0], atol=1e-12)
        graze.sample = lambda: q_rand.copy()  # type: ignore[method-assign]
        n = graze.tree.n
        graze.iterate()
        assert graze.tree.n == n + 1 and graze.tree.parent[n] == i
        np.testing.assert_allclose(graze.tree.position(n), short, atol=2e-3)
        # toward the wall (−y) the full step ends inside it: no retry, no clearance query
        fresh = graze.tree.add(np.array([4.0, 0.5, 5.0]), 0, 9.0)
        assert graze.retry_steer(fresh, np.array([4.0, -9.0, 5.0])) is None
        assert math.isnan(graze.tree.clearance[fresh])
    finally:
        world.close()


def test_dasrrt_params_are_validated_and_recorded() -> None:
    with pytest.raises(ValueError, match=r"PlannerConfig.step_mode: 'always' is not one of"):
        PlannerConfig(step_mode="always")
    with pytest.raises(ValueError, match=r"planner.focus_out_of_box: 'wrap' is not one of"):
        override(Config(), {"planner": {"focus_out_of_box": "wrap"}})
    with pytest.raises(ValueError, match=r"PlannerConfig.prune_rule: 'g' is not one of"):
        PlannerConfig(prune_rule="g")
    s = DASRRTStar(PlannerConfig()).settings()
    assert s["focus_out_of_box"] == "resample" and s["step_mode"] == "graze"
    assert s["clearance_beyond_margin"] is False
    assert s["prune_rule"] == "phi" and s["prune_edges"] is True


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
@WALL_RUNS
def test_pruning_lowers_the_live_node_count(wall_runs: WallRuns) -> None:
    for seed in SEEDS:
        plain = wall_runs(PlannerConfig(**OFF), seed)
        pruned = wall_runs(PlannerConfig(**{**OFF, "module_d": True}), seed)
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


class CountingWorld:
    """The world's edge checks, counted (segments per call)."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.edges: list[tuple[tuple[float, ...], tuple[float, ...]]] = []

    def segment_free(self, a: np.ndarray, b: np.ndarray, margin: float) -> bool:
        self.edges.append((tuple(np.asarray(a).tolist()), tuple(np.asarray(b).tolist())))
        return self.world.segment_free(a, b, margin)

    def segment_status(self, a: np.ndarray, b: np.ndarray, margin: float) -> SegmentStatus:
        self.edges.append((tuple(np.asarray(a).tolist()), tuple(np.asarray(b).tolist())))
        return self.world.segment_status(a, b, margin)

    def segments_free(self, a: np.ndarray, b: np.ndarray, margin: float) -> np.ndarray:
        for x, y in zip(a, b, strict=True):
            self.edges.append((tuple(x.tolist()), tuple(y.tolist())))
        return self.world.segments_free(a, b, margin)

    def clearance(self, points: np.ndarray, radius: float) -> np.ndarray:
        return self.world.clearance(points, radius=radius)


def _pruning_planner(
    wall_problem: PlanningProblem, c_best: float, **cfg: object
) -> tuple[DASRRTStar, CountingWorld]:
    planner = DASRRTStar(PlannerConfig(**{**OFF, "module_d": True}, **cfg))  # type: ignore[arg-type]
    planner._begin(wall_problem, np.random.default_rng(0))
    planner.c_best = c_best  # as if a path of this cost had been found
    counting = CountingWorld(wall_problem.world)
    planner.world = counting  # type: ignore[assignment]
    return planner, counting


def test_choose_parent_skips_parents_that_cannot_beat_c_best(
    wall_problem: PlanningProblem,
) -> None:
    # q_new = (12, 17, 5) is 27 m from the goal (38, 10, 3): √(26² + 7² + 2²) = 27.
    # Through the nearest node A (cost 8, 2 m away) it costs 10; through B (cost 5, 2 m
    # away) 7. With c_best = 33 no parent can do better than 33 − 27 = 6 m: B is not even
    # checked and A stays the parent. With c_best = 40 the bound is 13 m: B is checked and
    # taken.
    q_new = np.array([12.0, 17.0, 5.0])
    for c_best, checked, parent, cost in ((33.0, 0, "A", 10.0), (40.0, 1, "B", 7.0)):
        planner, counting = _pruning_planner(wall_problem, c_best)
        tree = planner.tree
        a = tree.add(np.array([10.0, 17.0, 5.0]), 0, 8.0)
        b = tree.add(np.array([14.0, 17.0, 5.0]), 0, 5.0)
        near_idx, near_d = tree.near(q_new, planner.radius())
        got, c = planner.choose_parent(q_new, a, near_idx, near_d)
        assert len(counting.edges) == checked
        assert got == {"A": a, "B": b}[parent] and c == pytest.approx(cost)
    # without prune_edges B is checked even at c_best = 33
    planner, counting = _pruning_planner(wall_problem, 33.0, prune_edges=False)
    a = planner.tree.add(np.array([10.0, 17.0, 5.0]), 0, 8.0)
    b = planner.tree.add(np.array([14.0, 17.0, 5.0]), 0, 5.0)
    near_idx, near_d = planner.tree.near(q_new, planner.radius())
    assert planner.choose_parent(q_new, a, near_idx, near_d)[0] == b
    assert len(counting.edges) == 1


def test_rewire_skips_rewires_that_cannot_beat_c_best(wall_problem: PlanningProblem) -> None:
    # X = (6, 18, 4) is 33 m from the goal: √(32² + 8² + 1²) = 33. Rewired through the new
    # node (cost 20, 2 m away) it would cost 22 < its 30, and a path through it at least
    # 22 + 33 = 55 m. With c_best = 54 that cannot help: no edge check, X keeps its parent.
    # With c_best = 56 it is checked and rewired.
    for c_best, rewired in ((54.0, False), (56.0, True)):
        planner, counting = _pruning_planner(wall_problem, c_best)
        tree = planner.tree
        x = tree.add(np.array([6.0, 18.0, 4.0]), 0, 30.0)
        i_new = tree.add(np.array([6.0, 16.0, 4.0]), 0, 20.0)
        near_idx, near_d = tree.near(tree.position(i_new), planner.radius())
        planner.rewire(i_new, near_idx, near_d)
        assert (len(counting.edges) == 1) is rewired
        assert bool(tree.parent[x] == i_new) is rewired
        assert tree.cost[x] == pytest.approx(22.0 if rewired else 30.0)


def test_cost_rule_rejects_new_nodes_that_cannot_beat_c_best(
    wall_problem: PlanningProblem,
) -> None:
    q = np.array([12.0, 17.0, 5.0])  # 27 m from the goal
    planner, _ = _pruning_planner(wall_problem, 40.0, prune_rule="cost")
    assert planner.admit_connected(q, 12.9)  # 39.9 ≤ 40
    assert not planner.admit_connected(q, 13.1)  # 40.1 > 40
    phi, _ = _pruning_planner(wall_problem, 40.0)  # the paper's rule: Φ alone decides
    assert phi.admit_connected(q, 13.1)
    planner.c_best = math.inf  # before the first solution every node is admitted
    assert planner.admit_connected(q, 1e6)


# ------------------------------------------------------------------------------- module E


@pytest.mark.slow
@WALL_RUNS
def test_path_optimisation_lowers_the_turning_angle(
    wall_problem: PlanningProblem, wall_runs: WallRuns
) -> None:
    for seed in SEEDS:
        plain = wall_runs(PlannerConfig(**OFF), seed)
        smooth = wall_runs(PlannerConfig(**{**OFF, "module_e": True}), seed)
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


def _first_solution(problem: PlanningProblem, cfg: PlannerConfig, seed: int, cap: int) -> int:
    """``first_solution_iteration`` of a ``cap``-iteration run, from the search up to its first
    solution only: ``solve`` is ``_begin`` and then ``iterate`` until the budget, and an
    iteration does not depend on the budget, so the iterations after it change nothing."""
    planner = DASRRTStar(cfg, snapshots=False)
    planner._begin(problem, np.random.default_rng(seed))
    for it in range(1, cap + 1):
        planner.iterate()
        if math.isfinite(planner.c_best):
            return it
    return cap + 1


@pytest.mark.slow
def test_guided_sampling_finds_a_first_solution_sooner(wide_problem: PlanningProblem) -> None:
    cap = 1500
    plain_cfg, guided_cfg = PlannerConfig(**OFF), PlannerConfig(**{**OFF, "module_b": True})
    plain = [_first_solution(wide_problem, plain_cfg, seed, cap) for seed in range(30)]
    guided = [_first_solution(wide_problem, guided_cfg, seed, cap) for seed in range(30)]
    assert np.mean(guided) < 0.85 * np.mean(plain)
    for cfg, firsts in ((plain_cfg, plain), (guided_cfg, guided)):  # what solve() records
        r = _run(wide_problem, cfg, 0, cap)
        assert first_solution_iteration(r.best_cost_trace, cap) == firsts[0]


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
@WALL_RUNS
@pytest.mark.parametrize("group", GROUPS)
def test_every_ablation_group_runs_from_configuration(
    wall_problem: PlanningProblem, wall_runs: WallRuns, group: str
) -> None:
    res = wall_runs(group_config(group), 0)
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


UrbanRuns = Callable[[str, int], tuple[RRTStar, PlanResult]]

# the tests that read urban_runs share its runs (make test's --dist loadgroup: one worker)
URBAN_RUNS = pytest.mark.xdist_group("dasrrt_urban_runs")


@pytest.fixture(scope="module")
def urban_runs(urban_problem: PlanningProblem) -> UrbanRuns:
    """The planner ``name`` with the default configuration after its 7000-iteration solve of
    paper_urban on ``seed``, and its result; each (name, seed) solved once (DASRRT* on seed 2
    is both the analytic-geometry check's run and one of the paper budget's)."""
    done: dict[tuple[str, int], tuple[RRTStar, PlanResult]] = {}

    def run(name: str, seed: int) -> tuple[RRTStar, PlanResult]:
        if (name, seed) not in done:
            planner = make_planner(name, snapshots=False)
            assert isinstance(planner, RRTStar)
            res = planner.solve(urban_problem, Budget(iterations=7000), np.random.default_rng(seed))
            done[name, seed] = planner, res
        return done[name, seed]

    return run


@pytest.mark.slow
@URBAN_RUNS
@pytest.mark.parametrize("name", ["rrt_star", "dasrrt_star"])
def test_paper_urban_path_is_collision_free_by_analytic_geometry(
    urban_problem: PlanningProblem, urban_runs: UrbanRuns, name: str
) -> None:
    planner, res = urban_runs(name, 2)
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
@URBAN_RUNS
def test_dasrrt_solves_paper_urban_at_the_papers_iteration_budget(
    urban_problem: PlanningProblem, urban_runs: UrbanRuns
) -> None:
    # regression for issue 3: before the goal extension, the resampled focus samples and the
    # fallback step, DASRRT* solved 6 of seeds 0–19 (seeds 0 and 1 among the failures)
    for seed in range(4):
        _planner, res = urban_runs("dasrrt_star", seed)
        assert res.solved, f"seed {seed}"
        # the grid shortest path is 161.5 m (1.13 × the 143 m straight line), the paper's
        # 161.13 m; a run may settle in a longer corridor (up to 168 m measured)
        straight = float(np.linalg.norm(urban_problem.goal - urban_problem.start))
        assert res.cost < 1.2 * straight
        assert max_turning_angle_deg(res.path) < 10.0


# seeds of the statistical checks below: within the tuning seeds (100–149) of
# docs/results/dasrrt_notes.md, none of the reported tables' seeds (0–49)
STAT_SEEDS = range(100, 106)


def _counted(problem: PlanningProblem, name: str, cfg: PlannerConfig, seed: int) -> tuple[int, int]:
    """(live nodes, edge checks during the search) of one 7000-iteration run."""
    planner = make_planner(name, cfg, snapshots=False)
    assert isinstance(planner, RRTStar)
    counting = CountingWorld(problem.world)
    planner.post_process = lambda path: path  # type: ignore[method-assign]  # search only
    orig = planner._begin

    def begin(p: PlanningProblem, rng: np.random.Generator) -> None:
        orig(p, rng)
        planner.world = counting  # type: ignore[assignment]

    planner._begin = begin  # type: ignore[method-assign]
    res = planner.solve(problem, Budget(iterations=7000), np.random.default_rng(seed))
    return res.num_nodes, len(counting.edges)


@pytest.mark.slow
def test_module_d_lowers_nodes_and_edge_checks_on_paper_urban(
    urban_problem: PlanningProblem,
) -> None:
    # A and A+D draw the same samples; D can only discard nodes and skip edges. Measured on
    # these seeds: nodes 0.93-0.99 of A's, edge checks 0.90-0.98 (docs/results/paper_urban.md)
    a_cfg = PlannerConfig(**OFF)
    d_cfg = PlannerConfig(**{**OFF, "module_d": True})
    for seed in STAT_SEEDS:
        nodes_a, edges_a = _counted(urban_problem, "dasrrt_star", a_cfg, seed)
        nodes_d, edges_d = _counted(urban_problem, "dasrrt_star", d_cfg, seed)
        assert nodes_d <= nodes_a and edges_d <= edges_a, f"seed {seed}"


@pytest.mark.slow
def test_node_ratios_against_rrt_star_on_paper_urban(urban_problem: PlanningProblem) -> None:
    # Medians over a fixed seed set. B off, so that DASRRT* draws RRT*'s samples: on this map
    # B's samples are near-uniform and only change the stream, and the node counts of
    # unpaired streams differ by ±700 from run to run. The paper's Φ rule keeps the tree no
    # larger than RRT*'s (0.98 here; 0.92 over 200 seeds with B); the branch-and-bound option
    # brings it into the paper's range (0.67 here; 0.62 over 200 seeds; the paper 0.58).
    rrt, phi, cost = [], [], []
    for seed in range(100, 112):
        rrt.append(_counted(urban_problem, "rrt_star", PlannerConfig(), seed)[0])
        cfg = PlannerConfig(module_b=False)
        phi.append(_counted(urban_problem, "dasrrt_star", cfg, seed)[0])
        cfg = PlannerConfig(module_b=False, prune_rule="cost")
        cost.append(_counted(urban_problem, "dasrrt_star", cfg, seed)[0])
    assert np.median(phi) <= np.median(rrt)
    assert np.median(cost) <= 0.75 * np.median(rrt)


def gap_scene() -> Scene:
    """40 × 30 × 16 m: a full-height wall at x = 20 m with one 4 m × 4 m window (y 20–24,
    z 9–13; 2.4 m × 2.4 m of free space at the 0.8 m margin) off the start–goal line, and a
    block in front of it."""
    boxes = (
        Box((20.0, 10.0, 8.0), (1.0, 20.0, 16.0)),  # y 0–20
        Box((20.0, 27.0, 8.0), (1.0, 6.0, 16.0)),  # y 24–30
        Box((20.0, 22.0, 4.5), (1.0, 4.0, 9.0)),  # sill, z 0–9
        Box((20.0, 22.0, 14.5), (1.0, 4.0, 3.0)),  # lintel, z 13–16
        Box((12.0, 15.0, 6.0), (4.0, 8.0, 12.0)),  # block in front of the wall
    )
    return box_scene("gap", (0, 0, 0), (40, 30, 16), (3, 10, 4), (37, 10, 4), boxes)


@pytest.mark.slow
def test_dasrrt_threads_a_4_m_gap_at_the_papers_budget() -> None:
    # 30/30 seeds for both DASRRT* and RRT* at 7000 iterations (measured, seeds 0–29); at
    # 1500 iterations both solve about 80 % (seeds 0–499; the two rates differ by noise)
    scene = gap_scene()
    world = World(scene)
    try:
        problem = PlanningProblem.from_world(world)
        for seed in range(5):
            res = _run(problem, PlannerConfig(), seed, 7000)
            assert res.solved, f"seed {seed}"
            assert analytic_path_clearance(scene, res.path) >= problem.margin - 1e-2
    finally:
        world.close()


@pytest.mark.slow
def test_the_envs_default_plan_on_paper_urban_succeeds(urban_problem: PlanningProblem) -> None:
    # the mission layer's plan with every default (planner, seed, budget): on its first seed
    # (measured: 155.4 m, max turn 5.7° on the 1 m resampled path)
    from uav_env.guidance.mission import PathCache, mission_budget, plan_global_path

    cfg = Config()
    path, _key = plan_global_path(
        urban_problem.world,
        planner=cfg.mission.planner,
        planner_config=cfg.planner,
        budget=mission_budget(cfg),
        seed=cfg.mission.plan_seed,
        attempts=1,
        cache=PathCache(),  # empty: planned here, not read from the process's cache
    )
    np.testing.assert_allclose(path[0], urban_problem.start)
    np.testing.assert_allclose(path[-1], urban_problem.goal)
    assert np.all(urban_problem.world.segments_free(path[:-1], path[1:], cfg.planner.delta_safe))
    straight = float(np.linalg.norm(urban_problem.goal - urban_problem.start))
    assert path_length(path) < 1.12 * straight
    assert max_turning_angle_deg(metrics_resample(path, 1.0)) < 10.0
