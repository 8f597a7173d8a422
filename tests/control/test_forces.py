"""Force laws of the local controller (docs/model.md §3): improved APF, barrier, consensus."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uav_env.config import ControllerConfig
from uav_env.control.forces import (
    apf_gradient_force,
    apf_potential,
    barrier_force,
    barrier_force_slots,
    consensus_force,
    consensus_force_slots,
    obstacle_force,
    velocity_adaptive_gain,
)

CFG = ControllerConfig()
R_U = 5.0
GOAL = np.array([100.0, 0.0, 0.0])


def _one(
    point: np.ndarray, vel: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(1, 1, 3) point, velocity and (1, 1) mask for a single UAV and obstacle point."""
    v = np.zeros(3) if vel is None else vel
    return point.reshape(1, 1, 3), v.reshape(1, 1, 3), np.ones((1, 1), dtype=bool)


# ---------------------------------------------------------------------------- obstacle (APF)


def test_velocity_adaptive_gain_by_hand() -> None:
    np.testing.assert_allclose(velocity_adaptive_gain(0.0, 2.0, 1.0), 2.0 * (1 + math.exp(-1)))
    np.testing.assert_allclose(
        velocity_adaptive_gain(1.0, 2.0, 0.5), 2.0 * (1 + 0.5 * math.exp(-0.5))
    )


def test_repulsion_by_hand_without_goal_factor() -> None:
    cfg = dataclasses.replace(CFG, n=0.0)
    p = np.zeros((1, 3))
    pts, vel, mask = _one(np.array([2.0, 0.0, 0.0]))
    f = obstacle_force(p, np.zeros((1, 3)), pts, vel, mask, GOAL, cfg, R_U)
    k1o = cfg.k2o * (1 + cfg.k3o * math.exp(-1.0))
    # k1o (1/ρ − 1/r_u) / ρ² along p − p_o = −x
    np.testing.assert_allclose(f, [[-k1o * (0.5 - 0.2) / 4.0, 0.0, 0.0]])


def test_repulsion_points_along_p_minus_p_o() -> None:
    cfg = dataclasses.replace(CFG, n=0.0)
    rng = np.random.default_rng(3)
    p = rng.uniform(-10, 10, size=(50, 3))
    direction = rng.normal(size=(50, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    rho = rng.uniform(0.2, 4.9, size=(50, 1))
    pts = (p + rho * direction)[:, None, :]
    f = obstacle_force(
        p, np.zeros((50, 3)), pts, np.zeros_like(pts), np.ones((50, 1), bool), GOAL, cfg, R_U
    )
    away = p - pts[:, 0]
    np.testing.assert_allclose(np.cross(f, away), 0.0, atol=1e-9)
    assert np.all(np.einsum("ij,ij->i", f, away) > 0.0)


def test_zero_beyond_r_u_and_for_masked_points() -> None:
    p, v = np.zeros((1, 3)), np.array([[1.0, 2.0, 0.0]])
    pts, vel, mask = _one(np.array([R_U + 1e-6, 0.0, 0.0]))
    np.testing.assert_array_equal(obstacle_force(p, v, pts, vel, mask, GOAL, CFG, R_U), 0.0)
    pts, vel, _ = _one(np.array([1.0, 0.0, 0.0]))
    masked = np.zeros((1, 1), dtype=bool)
    np.testing.assert_array_equal(obstacle_force(p, v, pts, vel, masked, GOAL, CFG, R_U), 0.0)
    # masked entries may be NaN (World pads with NaN)
    nan_pts = np.full((1, 1, 3), np.nan)
    np.testing.assert_array_equal(
        obstacle_force(p, v, nan_pts, nan_pts, masked, GOAL, CFG, R_U), 0.0
    )


def test_potential_and_force_continuous_at_r_u() -> None:
    p = np.zeros((1, 3))
    eps = 1e-7
    inside = np.array([[R_U - eps, 0.0, 0.0]])
    u_in = apf_potential(p, inside, np.zeros((1, 3)), GOAL, k2o=2.0, k3o=1.0, n=1.0, r_u=R_U)
    assert 0.0 <= u_in[0] < 1e-10
    pts, vel, mask = _one(inside[0])
    f = obstacle_force(p, np.zeros((1, 3)), pts, vel, mask, GOAL, CFG, R_U)
    assert np.linalg.norm(f) < 1e-4
    # and grows smoothly from there
    near = np.linalg.norm(
        obstacle_force(p, np.zeros((1, 3)), *_one(np.array([R_U - 0.1, 0, 0])), GOAL, CFG, R_U)
    )
    nearer = np.linalg.norm(
        obstacle_force(p, np.zeros((1, 3)), *_one(np.array([R_U - 0.5, 0, 0])), GOAL, CFG, R_U)
    )
    assert 0.0 < near < nearer


def test_gain_grows_with_obstacle_speed() -> None:
    p = np.zeros((1, 3))
    norms = []
    for speed in (0.0, 0.5, 2.0, 10.0):
        pts, vel, mask = _one(np.array([0.0, 2.0, 0.0]), np.array([speed, 0.0, 0.0]))
        norms.append(
            np.linalg.norm(obstacle_force(p, np.zeros((1, 3)), pts, vel, mask, GOAL, CFG, R_U))
        )
    assert all(a < b for a, b in itertools.pairwise(norms))
    # k1o → k2o (1 + k3o) as ‖v_o‖ → ∞, so the ratio to a static obstacle stays below that limit
    assert norms[-1] / norms[0] < (1 + CFG.k3o) / (1 + CFG.k3o * math.exp(-1))


@pytest.mark.parametrize("n", [1.0, 2.0])
def test_force_vanishes_at_the_goal(n: float) -> None:
    cfg = dataclasses.replace(CFG, n=n)
    goal = np.array([1.0, 1.0, 1.0])
    pts, vel, mask = _one(np.array([2.0, 1.0, 1.0]))
    f = obstacle_force(goal[None], np.zeros((1, 3)), pts, vel, mask, goal, cfg, R_U)
    np.testing.assert_array_equal(f, 0.0)


def test_attractive_part_tends_to_zero_near_goal_for_n_above_one() -> None:
    cfg = dataclasses.replace(CFG, n=2.0)
    goal = np.zeros(3)
    norms = []
    for r in (1e-1, 1e-2, 1e-3):
        p = np.array([[0.0, r, 0.0]])
        pts, vel, mask = _one(np.array([2.0, r, 0.0]))
        norms.append(
            np.linalg.norm(obstacle_force(p, np.zeros((1, 3)), pts, vel, mask, goal, cfg, R_U))
        )
    assert norms[0] > norms[1] > norms[2] and norms[2] < 1e-3


def test_attractive_part_pulls_toward_goal() -> None:
    # obstacle straight "below" in y; goal ahead in x: the x-component is pure attraction.
    cfg = dataclasses.replace(CFG, n=1.0)
    p = np.zeros((1, 3))
    pts, vel, mask = _one(np.array([0.0, -2.0, 0.0]))
    f = obstacle_force(p, np.zeros((1, 3)), pts, vel, mask, GOAL, cfg, R_U)
    k1o = cfg.k2o * (1 + cfg.k3o * math.exp(-1.0))
    np.testing.assert_allclose(f[0, 0], 0.5 * k1o * (0.5 - 0.2) ** 2)  # ½ n k1o gap² ρ_g^0
    np.testing.assert_allclose(f[0, 1], k1o * (0.5 - 0.2) / 4.0 * 100.0)  # × ρ_g^n
    assert f[0, 0] > 0.0 and f[0, 1] > 0.0


@pytest.mark.parametrize("n", [0.0, 1.0, 2.0, 0.5])
def test_force_is_minus_gradient_of_potential(n: float) -> None:
    rng = np.random.default_rng(int(10 * n))
    m, k = 20, 3
    p = rng.uniform(-3, 3, size=(m, 3))
    pts = p[:, None, :] + rng.uniform(-3.0, 3.0, size=(m, k, 3))
    vel = rng.normal(size=(m, k, 3))
    goal = np.array([4.0, -1.0, 2.0])
    kw = {"k2o": 1.3, "k3o": 0.7, "n": n, "r_u": R_U}
    force, _ = apf_gradient_force(p, pts, vel, np.ones((m, k), bool), goal, **kw, rho_min=0.05)

    def total_u(q: np.ndarray) -> np.ndarray:
        return np.sum(
            [apf_potential(q, pts[:, j], vel[:, j], goal, **kw) for j in range(k)], axis=0
        )

    h = 1e-6
    grad = np.zeros((m, 3))
    for axis in range(3):
        e = np.zeros(3)
        e[axis] = h
        grad[:, axis] = (total_u(p + e) - total_u(p - e)) / (2 * h)
    np.testing.assert_allclose(force, -grad, rtol=1e-5, atol=1e-6)


def test_damping_once_per_sensed_point() -> None:
    p = np.zeros((1, 3))
    v = np.array([[1.0, -2.0, 0.5]])
    pts = np.array([[[3.0, 0.0, 0.0], [0.0, 4.0, 0.0], [9.0, 0.0, 0.0]]])  # third beyond r_u
    vel = np.zeros_like(pts)
    mask = np.ones((1, 3), bool)
    f = obstacle_force(p, v, pts, vel, mask, GOAL, CFG, R_U)
    grad, count = apf_gradient_force(
        p, pts, vel, mask, GOAL, k2o=CFG.k2o, k3o=CFG.k3o, n=CFG.n, r_u=R_U, rho_min=CFG.rho_min
    )
    assert count.tolist() == [2]
    np.testing.assert_allclose(f - grad, -CFG.k4o * 2 * v)


def test_force_finite_on_the_obstacle_point() -> None:
    p = np.ones((1, 3))
    pts, vel, mask = _one(np.ones(3))
    f = obstacle_force(p, np.zeros((1, 3)), pts, vel, mask, GOAL, CFG, R_U)
    assert np.all(np.isfinite(f))


def test_obstacle_force_rejects_bad_input() -> None:
    p, v = np.zeros((2, 3)), np.zeros((2, 3))
    pts, mask = np.zeros((2, 1, 3)), np.ones((2, 1), bool)
    with pytest.raises(ValueError, match="obs_points"):
        obstacle_force(p, v, np.zeros((1, 1, 3)), pts, mask, GOAL, CFG, R_U)
    with pytest.raises(ValueError, match="obs_vel"):
        obstacle_force(p, v, pts, np.zeros((2, 2, 3)), mask, GOAL, CFG, R_U)
    with pytest.raises(ValueError, match="obs_mask: expected a bool"):
        obstacle_force(p, v, pts, pts, np.ones((2, 1)), GOAL, CFG, R_U)
    with pytest.raises(ValueError, match="obs_mask: expected shape"):
        obstacle_force(p, v, pts, pts, np.ones((2, 2), bool), GOAL, CFG, R_U)
    with pytest.raises(ValueError, match="goal"):
        obstacle_force(p, v, pts, pts, mask, np.zeros(2), CFG, R_U)
    with pytest.raises(ValueError, match="r_u"):
        obstacle_force(p, v, pts, pts, mask, GOAL, CFG, 0.0)
    with pytest.raises(ValueError, match="v: expected shape"):
        obstacle_force(p, np.zeros((3, 3)), pts, pts, mask, GOAL, CFG, R_U)


# ---------------------------------------------------------------------------- barrier


def test_barrier_pair_by_hand() -> None:
    p = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    f = barrier_force(p, np.zeros((2, 3)), CFG, r_s=0.3)
    mag = CFG.k1c / 0.7**3
    np.testing.assert_allclose(f, [[-mag, 0, 0], [mag, 0, 0]])


def test_barrier_grows_toward_r_s_and_is_capped() -> None:
    r_s = 0.3
    cfg = dataclasses.replace(CFG, k1c=0.02)  # below the cap down to d = 0.45 m (0.02/0.15³)
    mags = []
    for d in (2.0, 1.0, 0.5, 0.45, r_s + 1e-4, r_s, 0.1, 0.0):
        p = np.array([[0.0, 0.0, 0.0], [0.0, d, 0.0]])
        mags.append(np.linalg.norm(barrier_force(p, np.zeros((2, 3)), cfg, r_s)[0]))
    assert all(np.isfinite(mags))
    assert mags[0] < mags[1] < mags[2] < mags[3] < mags[4]
    np.testing.assert_allclose(mags[4:7], cfg.barrier_cap)  # k1c/(1e-4)³ ≫ cap; d ≤ r_s: cap
    assert mags[7] == 0.0  # coincident: no direction, no spring force


def test_barrier_newton_third_law_and_zero_sum() -> None:
    rng = np.random.default_rng(7)
    p = rng.uniform(0, 3, size=(8, 3))
    v = rng.normal(size=(8, 3))
    f = barrier_force(p, v, CFG, 0.3)
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-9)
    pair = p[:2]
    spring = barrier_force(pair, np.zeros((2, 3)), CFG, 0.3)
    np.testing.assert_allclose(spring[0], -spring[1])


def test_barrier_damping_and_range() -> None:
    p = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [10.0, 0.0, 0.0]])
    v = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [5.0, 5.0, 5.0]])
    f = barrier_force(p, v, CFG, 0.3)
    spring = CFG.k1c / 1.7**3
    np.testing.assert_allclose(f[0], [-spring, 0, 0] - CFG.k2c * (v[0] - v[1]))
    np.testing.assert_array_equal(f[2], 0.0)  # beyond r_interact of everyone


@settings(max_examples=50, deadline=None)
@given(n=st.integers(1, 8), seed=st.integers(0, 2**31 - 1), spread=st.floats(0.0, 1e4))
def test_forces_finite_and_barrier_zero_sum_on_random_input(
    n: int, seed: int, spread: float
) -> None:
    rng = np.random.default_rng(seed)
    p = rng.uniform(-1, 1, size=(n, 3)) * spread
    v = rng.normal(size=(n, 3)) * 3
    k = int(rng.integers(0, 4))
    pts = p[:, None, :] + rng.normal(size=(n, k, 3)) * rng.choice([0.0, 1.0, 10.0])
    mask = rng.uniform(size=(n, k)) < 0.7
    f_o = obstacle_force(p, v, pts, rng.normal(size=(n, k, 3)), mask, GOAL, CFG, R_U)
    f_b = barrier_force(p, v, CFG, 0.3)
    assert np.all(np.isfinite(f_o)) and np.all(np.isfinite(f_b))
    np.testing.assert_allclose(f_b.sum(axis=0), 0.0, atol=1e-9 * (1 + np.abs(f_b).max()))


def test_barrier_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="r_s"):
        barrier_force(np.zeros((2, 3)), np.zeros((2, 3)), CFG, CFG.r_interact)
    with pytest.raises(ValueError, match="v: expected 2 rows"):
        barrier_force(np.zeros((2, 3)), np.zeros((3, 3)), CFG, 0.3)


# ---------------------------------------------------------------------------- consensus


def test_consensus_three_uavs_by_hand() -> None:
    a = np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]], dtype=float)
    e_p = np.array([[1.0, 0, 0], [0, 0, 0], [-1.0, 0, 0]])
    e_v = np.array([[0, 1.0, 0], [0, 0, 0], [0, 0, 0]])
    cfg = dataclasses.replace(CFG, k1f=1.0, k2f=1.5)
    f = consensus_force(e_p, e_v, a, np.ones(3), cfg)
    # (L + I) = [[2,−1,0],[−1,3,−1],[0,−1,2]]: x: −[2, 0, −2]; y: −1.5·[2, −1, 0]
    np.testing.assert_allclose(f, np.array([[-2, -3, 0], [0, 1.5, 0], [2, 0, 0]]))


def test_consensus_ignores_diagonal_and_uses_h() -> None:
    e_p = np.array([[1.0, 2.0, 3.0]])
    cfg = dataclasses.replace(CFG, k1f=2.0, k2f=0.0)
    f = consensus_force(e_p, np.zeros((1, 3)), np.array([[7.0]]), np.array([0.5]), cfg)
    np.testing.assert_allclose(f, -2.0 * 0.5 * e_p)


def test_consensus_rejects_bad_adjacency() -> None:
    z = np.zeros((2, 3))
    h = np.ones(2)
    with pytest.raises(ValueError, match="adjacency: expected shape"):
        consensus_force(z, z, np.zeros((3, 3)), h, CFG)
    with pytest.raises(ValueError, match="adjacency: weights"):
        consensus_force(z, z, -np.ones((2, 2)), h, CFG)
    with pytest.raises(ValueError, match="e_v"):
        consensus_force(z, np.zeros((3, 3)), np.zeros((2, 2)), h, CFG)


def test_consensus_leader_weight_is_per_follower() -> None:
    # U1 on station, U3 1 m off and linked to U1 only: (L + H) row of U3 is [−1, 0, 1], so
    # F_3 = −k1f (e_3 − e_1) = −k1f · 1 m (a scalar a_i0 = 1 on every follower gave −2 k1f)
    cfg = dataclasses.replace(CFG, k1f=1.0, k2f=1.5)
    e_p = np.array([[0.0, 0, 0], [0, 0, 0], [1.0, 0, 0]])
    a = np.zeros((3, 3))
    a[1, 0] = a[2, 0] = 1.0
    f = consensus_force(e_p, np.zeros((3, 3)), a, np.array([1.0, 0.0, 0.0]), cfg)
    np.testing.assert_allclose(f, [[0, 0, 0], [0, 0, 0], [-1.0, 0, 0]])


def test_consensus_slots_by_hand() -> None:
    cfg = dataclasses.replace(CFG, k1f=2.0, k2f=0.5)
    e_p, e_v = np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]])
    slot_e_p = np.array([[[0.5, 0, 0], [np.nan, np.nan, np.nan]]])  # second slot empty
    slot_e_v = np.array([[[0.0, 0, 0], [np.nan, 0, 0]]])
    w = np.array([[2.0, 0.0]])
    f = consensus_force_slots(e_p, e_v, slot_e_p, slot_e_v, w, np.array([1.0]), cfg)
    # x: −k1f (2·0.5 + 1·1) = −4; y: −k2f (2·1 + 1·1) = −1.5
    np.testing.assert_allclose(f, [[-4.0, -1.5, 0.0]])


@pytest.mark.parametrize("seed", range(5))
def test_consensus_slots_equal_all_pairs(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 8))
    e_p, e_v = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    a = rng.uniform(size=(n, n)) * (rng.uniform(size=(n, n)) < 0.6)  # directed, weighted
    h = rng.uniform(size=n) * (rng.uniform(size=n) < 0.5)
    want = consensus_force(e_p, e_v, a, h, CFG)
    # per-agent slots: every other UAV in a random order, plus two empty slots holding NaN
    k = n + 1
    slot_e_p = np.full((n, k, 3), np.nan)
    slot_e_v = np.full((n, k, 3), np.nan)
    w = np.zeros((n, k))
    for i in range(n):
        others = rng.permutation([j for j in range(n) if j != i])
        slot_e_p[i, : n - 1], slot_e_v[i, : n - 1] = e_p[others], e_v[others]
        w[i, : n - 1] = a[i, others]
    got = consensus_force_slots(e_p, e_v, slot_e_p, slot_e_v, w, h, CFG)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_consensus_slots_reject_bad_input() -> None:
    z, s, w, h = np.zeros((2, 3)), np.zeros((2, 1, 3)), np.ones((2, 1)), np.ones(2)
    with pytest.raises(ValueError, match="e_p: expected shape"):
        consensus_force_slots(np.zeros(3), z, s, s, w, h, CFG)
    with pytest.raises(ValueError, match="slot_e_p: expected shape"):
        consensus_force_slots(z, z, np.zeros((3, 1, 3)), s, w, h, CFG)
    with pytest.raises(ValueError, match="slot_e_v: expected shape"):
        consensus_force_slots(z, z, s, np.zeros((2, 2, 3)), w, h, CFG)
    with pytest.raises(ValueError, match="slot_weight: expected shape"):
        consensus_force_slots(z, z, s, s, np.ones((2, 2)), h, CFG)
    with pytest.raises(ValueError, match="slot_weight: weights"):
        consensus_force_slots(z, z, s, s, -w, h, CFG)
    with pytest.raises(ValueError, match="h: expected shape"):
        consensus_force_slots(z, z, s, s, w, np.ones(3), CFG)
    with pytest.raises(ValueError, match="h: weights"):
        consensus_force_slots(z, z, s, s, w, np.array([1.0, np.nan]), CFG)
    with pytest.raises(ValueError, match=r"slot_e_p: slot \[1, 0\] is in use"):
        consensus_force_slots(z, z, np.array([[[0.0, 0, 0]], [[np.nan, 0, 0]]]), s, w, h, CFG)
    with pytest.raises(ValueError, match=r"e_v: contains NaN or inf \(first at index \(0, 2\)\)"):
        consensus_force_slots(z, np.array([[0, 0, np.inf], [0, 0, 0]]), s, s, w, h, CFG)
    with pytest.raises(ValueError, match="h: expected shape"):
        consensus_force(z, z, np.zeros((2, 2)), np.ones((2, 1)), CFG)


# ---------------------------------------------------------------------------- barrier slots


def test_barrier_slots_by_hand() -> None:
    rel_p = np.array([[[1.0, 0, 0], [np.nan, 0, 0], [0, 5.0, 0]]])  # used, empty, out of range
    rel_v = np.array([[[0, 1.0, 0], [0, 0, np.nan], [1.0, 1.0, 1.0]]])
    mask = np.array([[True, False, True]])
    f = barrier_force_slots(rel_p, rel_v, mask, CFG, 0.3)
    # spring k1c/0.7³ along p_i − p_j = −x; damper −k2c (v_i − v_j) = +k2c · rel_v
    np.testing.assert_allclose(f, [[-CFG.k1c / 0.7**3, CFG.k2c, 0.0]])


@pytest.mark.parametrize("seed", range(5))
def test_barrier_slots_equal_all_pairs(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 9))
    p = rng.uniform(0, 4, size=(n, 3))
    v = rng.normal(size=(n, 3))
    want = barrier_force(p, v, CFG, 0.3)
    k = n + 2  # every other UAV in a random order, then empty NaN slots
    rel_p = np.full((n, k, 3), np.nan)
    rel_v = np.full((n, k, 3), np.nan)
    mask = np.zeros((n, k), dtype=bool)
    for i in range(n):
        others = rng.permutation([j for j in range(n) if j != i])
        rel_p[i, : n - 1] = p[others] - p[i]
        rel_v[i, : n - 1] = v[others] - v[i]
        mask[i, : n - 1] = True
    got = barrier_force_slots(rel_p, rel_v, mask, CFG, 0.3)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_barrier_slots_reject_bad_input() -> None:
    s, m = np.zeros((2, 1, 3)), np.ones((2, 1), dtype=bool)
    with pytest.raises(ValueError, match="rel_p: expected shape"):
        barrier_force_slots(np.zeros((2, 3)), s, m, CFG, 0.3)
    with pytest.raises(ValueError, match="rel_v: expected shape"):
        barrier_force_slots(s, np.zeros((2, 2, 3)), m, CFG, 0.3)
    with pytest.raises(ValueError, match="mask: expected a bool"):
        barrier_force_slots(s, s, np.ones((2, 1)), CFG, 0.3)
    with pytest.raises(ValueError, match="mask: expected shape"):
        barrier_force_slots(s, s, np.ones((2, 2), dtype=bool), CFG, 0.3)
    with pytest.raises(ValueError, match=r"rel_v: slot \[0, 0\] is in use"):
        barrier_force_slots(s, np.array([[[np.nan, 0, 0]], [[0, 0, 0]]]), m, CFG, 0.3)
    with pytest.raises(ValueError, match="r_s"):
        barrier_force_slots(s, s, m, CFG, -0.1)
    with pytest.raises(ValueError, match="p: contains NaN"):
        barrier_force(np.array([[0.0, 0, np.nan]]), np.zeros((1, 3)), CFG, 0.3)


# ------------------------------------------------ APF: one function, relative form, check=False


def test_apf_relative_form_equals_absolute() -> None:
    rng = np.random.default_rng(11)
    m, k = 30, 4
    p = rng.uniform(-20, 20, size=(m, 3))
    pts = p[:, None, :] + rng.uniform(-4, 4, size=(m, k, 3))
    vel = rng.normal(size=(m, k, 3))
    mask = rng.uniform(size=(m, k)) < 0.7
    goal = np.array([50.0, 3.0, -2.0])
    kw = {"k2o": 1.3, "k3o": 0.7, "n": 1.0, "r_u": R_U, "rho_min": 0.05}
    want, count = apf_gradient_force(p, pts, vel, mask, goal, **kw)
    got, got_count = apf_gradient_force(
        np.zeros((m, 3)), pts - p[:, None, :], vel, mask, goal - p, **kw
    )  # per agent: obstacle points and goal relative to the UAV, (N, 3) goal
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(got_count, count)
    with pytest.raises(ValueError, match="goal"):
        apf_gradient_force(p, pts, vel, mask, np.zeros((m + 1, 3)), **kw)


@pytest.mark.parametrize("k", [0, 1, 4, 7, 8, 9, 13])
def test_apf_unchecked_and_single_row_equal_the_checked_batch(k: int) -> None:
    # the leader calls the law for one position with check=False on cleaned arrays; that
    # must give exactly what the checked call gives, and what the same row gives in a batch
    rng = np.random.default_rng(k)
    for trial in range(400):
        p = rng.normal(scale=5.0, size=(3, 3))
        goal = np.zeros(3) if trial % 40 == 0 else rng.normal(scale=20.0, size=3)
        if trial % 40 == 1:
            goal = p[0].copy()  # at the goal
        pts = p[:, None, :] + rng.normal(scale=3.0, size=(3, k, 3))
        if k and trial % 7 == 0:
            pts[0, 0] = p[0]  # an obstacle point exactly at p
        vel = rng.normal(size=(3, k, 3)) * (rng.uniform(size=(3, k, 1)) < 0.5)
        mask = rng.uniform(size=(3, k)) < 0.7
        n = float(rng.choice([0.0, 0.5, 1.0, 1.7, 2.0, 3.0]))
        kw = {"k2o": 1.3, "k3o": 0.7, "n": n, "r_u": float(rng.uniform(1.0, 6.0)), "rho_min": 0.05}
        batch, batch_count = apf_gradient_force(p, pts, vel, mask, goal, **kw)
        one = (p[:1], pts[:1], vel[:1], mask[:1], goal)
        want, count = apf_gradient_force(*one, **kw)
        got, got_count = apf_gradient_force(*one, **kw, check=False)
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(got_count, count)
        np.testing.assert_array_equal(want[0], batch[0])
        assert count[0] == batch_count[0]


def test_masked_obstacle_slots_change_nothing() -> None:
    rng = np.random.default_rng(5)
    p = rng.normal(size=(4, 3))
    v = rng.normal(size=(4, 3))
    pts = p[:, None, :] + rng.normal(scale=2.0, size=(4, 3, 3))
    vel = rng.normal(size=(4, 3, 3))
    mask = np.ones((4, 3), dtype=bool)
    want = obstacle_force(p, v, pts, vel, mask, GOAL, CFG, R_U)
    pad = np.full((4, 2, 3), np.nan)
    got = obstacle_force(
        p, v, np.concatenate([pts, pad], axis=1), np.concatenate([vel, pad], axis=1),
        np.concatenate([mask, np.zeros((4, 2), dtype=bool)], axis=1), GOAL, CFG, R_U,
    )  # fmt: skip
    np.testing.assert_array_equal(got, want)
