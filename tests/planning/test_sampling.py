"""Sampling strategies: supports, distributions (KS tests against the exact laws), determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from uav_env.planning.sampling import (
    informed_frame,
    sample_box,
    sample_focus_sphere,
    sample_hybrid_guided,
    sample_informed,
    unit_sphere_direction,
)

LO = np.array([0.0, 0.0, 0.0])
HI = np.array([150.0, 60.0, 20.0])
BIG_LO = np.full(3, -1e6)
BIG_HI = np.full(3, 1e6)


def test_box_samples_are_uniform_in_the_box() -> None:
    rng = np.random.default_rng(0)
    q = np.array([sample_box(rng, LO, HI) for _ in range(4000)])
    assert np.all(q >= LO) and np.all(q <= HI)
    for k in range(3):
        assert stats.kstest(q[:, k], stats.uniform(LO[k], HI[k] - LO[k]).cdf).pvalue > 1e-3


def test_unit_sphere_direction_hand_values() -> None:
    np.testing.assert_allclose(unit_sphere_direction(0.0, 1.0), [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(unit_sphere_direction(0.0, 0.5), [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(unit_sphere_direction(math.pi / 2, 0.5), [0.0, 1.0, 0.0], atol=1e-12)


def _focus_radii(lam: float, n: int = 3000) -> np.ndarray:
    rng = np.random.default_rng(1)
    c = np.array([1.0, 2.0, 3.0])
    q = np.array([sample_focus_sphere(rng, c, 10.0, lam, BIG_LO, BIG_HI) for _ in range(n)])
    return np.asarray(q - c)


def test_focus_sphere_with_lambda_one_third_is_uniform_in_the_ball() -> None:
    d = _focus_radii(1 / 3)
    r = np.linalg.norm(d, axis=1)
    assert r.max() <= 10.0 + 1e-9
    # uniform in the ball: P(r ≤ x R) = x³, so (r/R)³ ~ U(0, 1)
    assert stats.kstest((r / 10.0) ** 3, "uniform").pvalue > 1e-3
    # isotropic: each coordinate of the unit direction is U(-1, 1) (Archimedes)
    u = d / r[:, None]
    for k in range(3):
        assert stats.kstest(u[:, k], stats.uniform(-1, 2).cdf).pvalue > 1e-3


def test_focus_sphere_with_lambda_one_concentrates_at_the_centre() -> None:
    r = np.linalg.norm(_focus_radii(1.0), axis=1)
    assert stats.kstest(r / 10.0, "uniform").pvalue > 1e-3  # r = R ι
    r3 = np.linalg.norm(_focus_radii(1 / 3), axis=1)
    # medians of r/R: 0.5 for λ = 1, 0.5^(1/3) ≈ 0.794 for λ = 1/3
    assert np.median(r) == pytest.approx(5.0, abs=0.3)
    assert np.median(r3) == pytest.approx(10.0 * 0.5 ** (1 / 3), abs=0.3)


def test_focus_sphere_points_are_clamped_into_the_box() -> None:
    rng = np.random.default_rng(2)
    lo, hi = np.zeros(3), np.array([4.0, 3.0, 2.0])
    q = np.array([sample_focus_sphere(rng, hi, 20.0, 1 / 3, lo, hi) for _ in range(500)])
    assert np.all(q >= lo) and np.all(q <= hi)
    on_face = np.any(np.isclose(q, lo) | np.isclose(q, hi), axis=1)
    assert on_face.mean() > 0.5  # a 20 m ball around a corner mostly lands on the faces


def test_hybrid_sampling_mixes_focus_and_uniform_with_the_given_probabilities() -> None:
    rng = np.random.default_rng(3)
    start, goal = np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])  # focus radius 1 m
    lo, hi = np.full(3, -500.0), np.full(3, 500.0)
    n = 6000
    q = np.array(
        [
            sample_hybrid_guided(rng, start, goal, lo, hi, p_f=0.3, p_g=0.25, rho=1.0, lam=1 / 3)
            for _ in range(n)
        ]
    )
    near_goal = np.linalg.norm(q - goal, axis=1) <= 1.0
    near_mid = np.linalg.norm(q - 0.5 * (start + goal), axis=1) <= 1.0
    focus = near_goal | near_mid  # uniform samples land there with probability ~1e-8
    assert abs(focus.mean() - 0.3) < 0.03
    # goal-centred balls: P_g of the focus samples; the midpoint ball overlaps half of it
    only_goal = near_goal & ~near_mid
    frac_goal_centred = only_goal.sum() / focus.sum()
    # a goal-centred sample avoids the midpoint ball with the probability computed by Monte Carlo
    rng2 = np.random.default_rng(4)
    ball = np.array([sample_focus_sphere(rng2, goal, 1.0, 1 / 3, lo, hi) for _ in range(20000)])
    p_out = np.mean(np.linalg.norm(ball - 0.5 * (start + goal), axis=1) > 1.0)
    assert abs(frac_goal_centred - 0.25 * p_out) < 0.04


def test_hybrid_sampling_without_focus_stays_uniform() -> None:
    rng = np.random.default_rng(5)
    s, g = np.array([2.0, 30.0, 5.0]), np.array([145.0, 30.0, 5.0])
    q = np.array(
        [
            sample_hybrid_guided(rng, s, g, LO, HI, p_f=0.0, p_g=1.0, rho=1.0, lam=1.0)
            for _ in range(3000)
        ]
    )
    for k in range(3):
        assert stats.kstest(q[:, k], stats.uniform(LO[k], HI[k] - LO[k]).cdf).pvalue > 1e-3


def test_samplers_are_deterministic_per_seed() -> None:
    s, g = np.array([2.0, 30.0, 5.0]), np.array([145.0, 30.0, 5.0])

    def draw(seed: int) -> np.ndarray:
        rng = np.random.default_rng(seed)
        return np.array(
            [
                sample_hybrid_guided(rng, s, g, LO, HI, p_f=0.5, p_g=0.3, rho=1.0, lam=1 / 3)
                for _ in range(50)
            ]
            + [sample_informed(rng, s, g, 160.0, LO, HI) for _ in range(50)]
        )

    np.testing.assert_array_equal(draw(7), draw(7))
    assert not np.array_equal(draw(7), draw(8))


def test_informed_frame_is_a_rotation_onto_the_start_goal_axis() -> None:
    s, g = np.array([1.0, 2.0, 3.0]), np.array([4.0, -2.0, 3.0])
    rot = informed_frame(s, g)
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    np.testing.assert_allclose(rot[:, 0], (g - s) / 5.0)
    with pytest.raises(ValueError, match="coincide"):
        informed_frame(s, s)


def test_informed_samples_fill_the_ellipsoid_and_stay_in_the_box() -> None:
    rng = np.random.default_rng(6)
    s, g = np.array([2.0, 30.0, 5.0]), np.array([145.0, 30.0, 5.0])
    c_best = 160.0
    q = np.array([sample_informed(rng, s, g, c_best, LO, HI) for _ in range(3000)])
    phi = np.linalg.norm(q - s, axis=1) + np.linalg.norm(q - g, axis=1)
    assert np.all(phi <= c_best + 1e-9)
    assert np.all(q >= LO) and np.all(q <= HI)
    # in a box that does not cut the ellipsoid, the major-axis coordinate of a uniform sample
    # in an ellipsoid has the density of a uniform ball's coordinate: 3/4 (1 − x²)
    q2 = np.array([sample_informed(rng, s, g, c_best, BIG_LO, BIG_HI) for _ in range(3000)])
    x = (q2[:, 0] - 73.5) / 80.0
    assert stats.kstest(x, lambda t: 0.25 * (2 + 3 * t - t**3)).pvalue > 1e-3


def test_informed_without_a_solution_is_uniform_in_the_box() -> None:
    rng = np.random.default_rng(7)
    s, g = np.array([2.0, 30.0, 5.0]), np.array([145.0, 30.0, 5.0])
    q = np.array([sample_informed(rng, s, g, math.inf, LO, HI) for _ in range(2000)])
    assert stats.kstest(q[:, 0], stats.uniform(0, 150).cdf).pvalue > 1e-3
