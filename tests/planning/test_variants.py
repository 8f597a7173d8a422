"""Informed RRT*, RRT*-APF and RRT*-PRIME: parameters, their building blocks, and search."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.planning.conftest import analytic_path_clearance, wall_scene
from uav_env.config import APFParams, InformedParams, PlannerConfig, PRIMEParams
from uav_env.planning import make_planner
from uav_env.planning.base import Budget, PlanningProblem, PlanResult
from uav_env.planning.rrt_star import RRTStar
from uav_env.planning.sampling import sample_box
from uav_env.planning.variants import (
    InformedRRTStar,
    RRTStarAPF,
    RRTStarPRIME,
    apf_correction,
    cone_directions,
    rrt_star_radius_constant,
)

VARIANTS = ["informed_rrt_star", "rrt_star_apf", "rrt_star_prime"]


def test_registry_builds_each_variant_with_table1_defaults() -> None:
    inf = make_planner("informed_rrt_star")
    apf = make_planner("rrt_star_apf")
    prime = make_planner("rrt_star_prime")
    assert isinstance(inf, InformedRRTStar) and inf.params == InformedParams()
    assert isinstance(apf, RRTStarAPF) and apf.params == APFParams()
    assert isinstance(prime, RRTStarPRIME) and prime.params == PRIMEParams()
    assert (inf.params.p_g, inf.params.gamma_irrt) == (0.3, 1.1)
    assert (apf.params.k_apf, apf.params.r_u, apf.params.alpha_apf) == (1.5, 8.0, 0.3)
    p = prime.params
    assert (p.w1, p.w2, p.w3, p.p_tar, p.k_cand) == (0.5, 0.2, 0.3, 0.6, 10)
    assert p.theta_bias == pytest.approx(math.pi / 3)
    assert (p.w4, p.w5, p.w6, p.c_th, p.e_th) == (2.0, 3.0, 1.0, 20.0, 60)
    assert (p.gamma1, p.gamma2, p.kappa) == (0.6, 0.4, 5.0)


def test_variant_parameters_can_be_overridden_by_keyword() -> None:
    apf = make_planner("rrt_star_apf", k_apf=2.0)
    assert isinstance(apf, RRTStarAPF) and apf.params.k_apf == 2.0
    assert apf.settings()["k_apf"] == 2.0 and apf.settings()["r_u"] == 8.0
    prime = RRTStarPRIME(PlannerConfig(), PRIMEParams(k_cand=4), e_th=5)
    assert (prime.params.k_cand, prime.params.e_th) == (4, 5)


def test_unknown_or_out_of_range_variant_parameters_are_value_errors() -> None:
    with pytest.raises(ValueError, match="k_apff: unknown key"):
        make_planner("rrt_star_apf", k_apff=2.0)
    with pytest.raises(ValueError, match=r"p_g.*out of range"):
        make_planner("informed_rrt_star", p_g=1.5)
    with pytest.raises(ValueError, match="k_cand"):
        make_planner("rrt_star_prime", k_cand=0)


# ------------------------------------------------------------------------------ building blocks


def test_rrt_star_radius_constant_hand_value() -> None:
    # unit-ball volume in 3-D is 4π/3: γ* = 2 (4/3)^(1/3) for μ(X) = 4π/3
    assert rrt_star_radius_constant(4 * math.pi / 3) == pytest.approx(2 * (4 / 3) ** (1 / 3))
    # 2-D: ζ = π, γ* = 2 (3/2)^(1/2) (μ/π)^(1/2)
    assert rrt_star_radius_constant(4 * math.pi, 2) == pytest.approx(2 * 1.5**0.5 * 2.0)


def test_apf_correction_hand_values() -> None:
    q, goal = np.zeros(3), np.array([10.0, 0.0, 0.0])
    prm = APFParams()  # scale α r_u = 2.4 m
    np.testing.assert_allclose(
        apf_correction(q, goal, math.inf, np.full(3, np.nan), prm), [2.4, 0.0, 0.0]
    )
    # d = 4 m: push k (1 − 4/8) = 0.75 → 2.4 · 0.75 = 1.8 m along the normal
    np.testing.assert_allclose(
        apf_correction(q, goal, 4.0, np.array([0.0, 1.0, 0.0]), prm), [2.4, 1.8, 0.0]
    )
    # inside an obstacle the push is the largest, k α r_u = 3.6 m
    np.testing.assert_allclose(
        apf_correction(q, goal, -0.5, np.array([0.0, 0.0, 1.0]), prm), [2.4, 0.0, 3.6]
    )
    # at the goal only the repulsion acts
    np.testing.assert_allclose(
        apf_correction(goal, goal, 8.0, np.array([0.0, 1.0, 0.0]), prm), [0.0, 0.0, 0.0]
    )


def test_cone_directions_are_unit_vectors_within_the_cone() -> None:
    rng = np.random.default_rng(0)
    axis = np.array([1.0, 2.0, -0.5])
    u = cone_directions(rng, axis, math.pi / 3, 2000)
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0)
    cos = u @ (axis / np.linalg.norm(axis))
    assert cos.min() >= 0.5 - 1e-12  # cos(π/3)
    # uniform on the cap: cos θ ~ U(cos θ_bias, 1)
    assert abs(cos.mean() - 0.75) < 0.02


def test_informed_sampling_switches_to_the_ellipsoid(wall_problem: PlanningProblem) -> None:
    planner = InformedRRTStar(PlannerConfig(), p_g=1.0)
    planner._begin(wall_problem, np.random.default_rng(0))
    np.testing.assert_array_equal(planner.sample(), wall_problem.goal)  # goal bias, unsolved
    planner.c_best = 40.0
    q = np.array([planner.sample() for _ in range(300)])
    phi = np.linalg.norm(q - wall_problem.start, axis=1) + np.linalg.norm(
        q - wall_problem.goal, axis=1
    )
    assert np.all(phi <= 40.0 + 1e-9)


def test_informed_radius_shrinks_with_the_tree(wall_problem: PlanningProblem) -> None:
    planner = InformedRRTStar(PlannerConfig(r_rewire=100.0))
    planner._begin(wall_problem, np.random.default_rng(0))
    radii = []
    for _ in range(3):
        for _ in range(500):
            planner.tree.add(np.array([5.0, 5.0, 5.0]), 0, 1.0)
        radii.append(planner.radius())
    assert radii[0] > radii[1] > radii[2]
    n = planner.tree.n
    expected = 1.1 * rrt_star_radius_constant(40 * 20 * 10) * (math.log(n) / n) ** (1 / 3)
    assert radii[2] == pytest.approx(expected)
    assert InformedRRTStar(PlannerConfig(r_rewire=1.0)).config.r_rewire == 1.0


def test_apf_samples_are_pushed_and_clamped(wall_problem: PlanningProblem) -> None:
    planner = RRTStarAPF(PlannerConfig())
    planner._begin(wall_problem, np.random.default_rng(0))
    q = np.array([planner.sample() for _ in range(1000)])
    assert np.all(q >= wall_problem.bounds_min) and np.all(q <= wall_problem.bounds_max)
    # each sample is the uniform draw of the same generator, pushed: the attraction moves it
    # α_APF r_u = 2.4 m toward the goal, the repulsion and the clamp take some of that back
    # (measured: 1.98-2.07 m on average over seeds 0-4; 0 without the field)
    rng = np.random.default_rng(0)
    raw = np.array([sample_box(rng, planner.lo, planner.hi) for _ in range(1000)])
    before = np.linalg.norm(raw - wall_problem.goal, axis=1)
    after = np.linalg.norm(q - wall_problem.goal, axis=1)
    assert np.mean(before - after) > 1.5


def test_prime_density_and_emergency_mode(wall_problem: PlanningProblem) -> None:
    planner = RRTStarPRIME(PlannerConfig(), e_th=3)
    planner._begin(wall_problem, np.random.default_rng(0))
    rho0 = planner.density(0)
    d0 = planner.node_clearance(0)
    assert rho0 == pytest.approx(0.6 * math.exp(-d0 / 5.0))
    planner.failures = 3
    assert planner.density(0) == pytest.approx(rho0 + 0.4)
    assert 0.0 <= planner.density(0) <= 1.0


# ------------------------------------------------------------------------------ search


@pytest.fixture(scope="module", params=VARIANTS)
def variant_result(request: pytest.FixtureRequest, wall_problem: PlanningProblem) -> PlanResult:
    return make_planner(request.param).solve(
        wall_problem, Budget(iterations=1200), np.random.default_rng(0)
    )


def test_each_variant_finds_a_collision_free_path(
    wall_problem: PlanningProblem, variant_result: PlanResult
) -> None:
    r = variant_result
    assert r.solved and r.planner in VARIANTS
    np.testing.assert_array_equal(r.path[0], wall_problem.start)
    np.testing.assert_array_equal(r.path[-1], wall_problem.goal)
    assert analytic_path_clearance(wall_scene(), r.path) >= wall_problem.margin - 1e-2
    assert r.iterations == 1200 and set(r.tree_snapshots) == {400, 800, 1200}


@pytest.mark.parametrize("name", VARIANTS)
def test_each_variant_is_deterministic_per_seed(wall_problem: PlanningProblem, name: str) -> None:
    a, b = (
        make_planner(name, snapshots=False).solve(
            wall_problem, Budget(iterations=300), np.random.default_rng(4)
        )
        for _ in range(2)
    )
    np.testing.assert_array_equal(a.tree_nodes, b.tree_nodes)
    c = make_planner(name, snapshots=False).solve(
        wall_problem, Budget(iterations=300), np.random.default_rng(5)
    )
    assert not np.array_equal(a.tree_nodes, c.tree_nodes)
    np.testing.assert_array_equal(a.path, b.path)


@pytest.mark.parametrize("name", VARIANTS)
def test_each_variant_reports_an_unreachable_goal(
    enclosed_problem: PlanningProblem, name: str
) -> None:
    r = make_planner(name).solve(enclosed_problem, Budget(iterations=200), np.random.default_rng(0))
    assert not r.solved and r.path.shape == (0, 3)


def test_prime_picks_the_goal_path_by_its_table1_score(wall_problem: PlanningProblem) -> None:
    planner = RRTStarPRIME(PlannerConfig())
    planner.solve(wall_problem, Budget(iterations=1200), np.random.default_rng(1))
    links = list(zip(planner._goal_nodes, planner._goal_edges, strict=True))
    assert len(links) >= 2
    scores = [planner.path_score(n, e) for n, e in links]
    assert planner.select_goal_link(planner.goal_link_costs()) == int(np.argmin(scores))
    # the length term alone: a w4-only score is the length ratio
    only_length = RRTStarPRIME(PlannerConfig(), w5=0.0, w6=0.0)
    only_length.tree, only_length._goal_nodes = planner.tree, planner._goal_nodes
    only_length.goal, only_length.c_min = planner.goal, planner.c_min
    n, e = links[0]
    assert only_length.path_score(n, e) == pytest.approx(
        2.0 * (planner.tree.cost[n] + e) / planner.c_min
    )


@pytest.mark.parametrize("name", VARIANTS)
def test_each_variant_takes_the_core_goal_connection(name: str) -> None:
    planner = make_planner(name, PlannerConfig(goal_connect_radius=0.0, goal_bias=0.1))
    assert isinstance(planner, RRTStar)
    s = planner.settings()
    assert s["goal_connect_radius"] == 0.0 and s["goal_bias"] == 0.1


@pytest.mark.parametrize("name", VARIANTS)
def test_a_goal_within_the_goal_connect_radius_is_reached_at_once(name: str) -> None:
    # the core already extends to the goal while resetting, before any iteration: every
    # variant's own state must exist by then (Informed RRT*'s radius constant did not)
    from uav_env.scenario.scene import Formation, Scene
    from uav_env.sim.world import World

    start, goal = (2.0, 15.0, 5.0), (9.0, 15.0, 5.0)
    scene = Scene(
        name="open",
        bounds_min=(0.0, 0.0, 0.0),
        bounds_max=(30.0, 30.0, 10.0),
        start=start,
        goal=goal,
        formation=Formation((start,), ((0.0, 0.0, 0.0),)),
    )
    world = World(scene)
    try:
        prob = PlanningProblem.from_world(world)
        res = make_planner(name).solve(prob, Budget(iterations=0), np.random.default_rng(0))
        assert res.solved and res.cost == pytest.approx(7.0)
        np.testing.assert_allclose(res.path[[0, -1]], [start, goal])
    finally:
        world.close()
