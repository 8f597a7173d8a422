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


# ------------------------------------------------------- module B: focus samples out of the box


def test_resampled_focus_samples_lie_in_the_box_and_in_the_ball() -> None:
    # paper_urban geometry: ρ = 1 makes the ball (r = 143 m) far bigger than the 20 m high box
    rng = np.random.default_rng(3)
    goal = np.array([145.0, 30.0, 5.0])
    radius = 143.0
    q = np.array(
        [
            sample_focus_sphere(rng, goal, radius, 1 / 3, LO, HI, out_of_box="resample")
            for _ in range(2000)
        ]
    )
    assert np.all(q >= LO) and np.all(q <= HI)
    assert np.all(np.linalg.norm(q - goal, axis=1) <= radius + 1e-9)
    # no pile-up on the faces: a continuous law puts no mass there (clamping sets a
    # coordinate exactly to the face value)
    on_face = np.any((q == LO) | (q == HI), axis=1)
    assert not np.any(on_face)


def test_clamped_focus_samples_pile_up_on_the_box_faces() -> None:
    # the paper's clamp with the same ball: most samples land on a face (the diagnosis)
    rng = np.random.default_rng(3)
    goal = np.array([145.0, 30.0, 5.0])
    q = np.array([sample_focus_sphere(rng, goal, 143.0, 1 / 3, LO, HI) for _ in range(2000)])
    on_face = np.any((q == LO) | (q == HI), axis=1)
    assert on_face.mean() > 0.9


def test_resampling_a_ball_that_holds_the_box_is_uniform_in_the_box() -> None:
    # the midpoint ball of radius 143 m contains the whole box (farthest corner 83.5 m away):
    # ball ∩ box = box and λ = 1/3 is uniform in the ball, so the samples are uniform in the box
    rng = np.random.default_rng(4)
    mid = np.array([73.5, 30.0, 5.0])
    q = np.array(
        [
            sample_focus_sphere(rng, mid, 143.0, 1 / 3, LO, HI, out_of_box="resample")
            for _ in range(3000)
        ]
    )
    for k in range(3):
        assert stats.kstest(q[:, k], stats.uniform(LO[k], HI[k] - LO[k]).cdf).pvalue > 1e-3


def test_a_ball_that_holds_the_box_is_sampled_as_the_box_itself() -> None:
    # the midpoint ball of paper_urban (r = 143 m) holds the whole box, so with λ = 1/3 every
    # uniform proposal is accepted: the focus sample is the first one, the same three
    # uniforms as sample_box draws (and no acceptance draw)
    mid = np.array([73.5, 30.0, 5.0])
    a, b = np.random.default_rng(11), np.random.default_rng(11)
    for _ in range(200):
        q = sample_focus_sphere(a, mid, 143.0, 1 / 3, LO, HI, out_of_box="resample")
        np.testing.assert_allclose(q, sample_box(b, LO, HI), rtol=0, atol=1e-12)
    # a ball that does not hold the box keeps the accept/reject test: the goal ball (the
    # farthest box corner is 148.8 m away) draws 4 numbers a proposal
    goal = np.array([145.0, 30.0, 5.0])
    c = np.random.default_rng(11)
    sample_focus_sphere(c, goal, 143.0, 1 / 3, LO, HI, out_of_box="resample")
    d = np.random.default_rng(11)
    d.random((8, 4))  # one batch of proposals
    assert c.random() == d.random()


def test_focus_radius_fraction_hand_values() -> None:
    # r = R ι^λ: P(r ≤ R/2) = (1/2)^(1/λ): 1/8 for λ = 1/3, 1/4 for λ = 1/2, 1/2 for λ = 1
    rng = np.random.default_rng(12)
    c = np.array([75.0, 30.0, 10.0])
    n = 20000
    for lam, p in ((1 / 3, 0.125), (0.5, 0.25), (1.0, 0.5)):
        q = np.array([sample_focus_sphere(rng, c, 8.0, lam, BIG_LO, BIG_HI) for _ in range(n)])
        frac = float(np.mean(np.linalg.norm(q - c, axis=1) <= 4.0))
        assert frac == pytest.approx(p, abs=4.0 * math.sqrt(p * (1 - p) / n))


def test_resampling_keeps_the_radial_law_inside_the_box() -> None:
    # a ball well inside the box is never cut: resample and clamp give the same law (λ = 1)
    rng = np.random.default_rng(5)
    c = np.array([75.0, 30.0, 10.0])
    q = np.array(
        [sample_focus_sphere(rng, c, 8.0, 1.0, LO, HI, out_of_box="resample") for _ in range(3000)]
    )
    r = np.linalg.norm(q - c, axis=1) / 8.0
    # r = ι^λ with λ = 1: r itself is U(0, 1)
    assert stats.kstest(r, stats.uniform(0, 1).cdf).pvalue > 1e-3


def test_resampling_falls_back_to_clamping_when_the_ball_misses_the_box() -> None:
    rng = np.random.default_rng(6)
    far = np.array([500.0, 30.0, 10.0])  # ball of radius 10 m never meets the box
    q = sample_focus_sphere(rng, far, 10.0, 1 / 3, LO, HI, out_of_box="resample", max_batches=2)
    assert np.all(q >= LO) and np.all(q <= HI)
    assert q[0] == pytest.approx(150.0)  # clamped onto the near face


def test_focus_sampling_rejects_bad_options() -> None:
    rng = np.random.default_rng(0)
    c = np.array([75.0, 30.0, 10.0])
    with pytest.raises(ValueError, match="out_of_box"):
        sample_focus_sphere(rng, c, 5.0, 1 / 3, LO, HI, out_of_box="wrap")
    with pytest.raises(ValueError, match="batch"):
        sample_focus_sphere(rng, c, 5.0, 1 / 3, LO, HI, out_of_box="resample", batch=0)
    with pytest.raises(ValueError, match="max_batches"):
        sample_focus_sphere(rng, c, 5.0, 1 / 3, LO, HI, out_of_box="resample", max_batches=0)


def test_hybrid_sampling_passes_the_out_of_box_rule() -> None:
    rng = np.random.default_rng(7)
    s, g = np.array([2.0, 30.0, 5.0]), np.array([145.0, 30.0, 5.0])
    q = np.array(
        [
            sample_hybrid_guided(
                rng, s, g, LO, HI, p_f=1.0, p_g=1.0, rho=1.0, lam=1 / 3, out_of_box="resample"
            )
            for _ in range(500)
        ]
    )
    assert not np.any((q == LO) | (q == HI))
    assert np.all(np.linalg.norm(q - g, axis=1) <= 143.0 + 1e-9)


@pytest.mark.parametrize("lam", [1 / 3, 0.25])
def test_resampled_focus_keeps_the_radial_law_for_small_lambda(lam: float) -> None:
    # λ ≤ 1/3 is drawn by rejection from a uniform proposal: the radius law must still be
    # r = R ι^λ, i.e. (r / R)^{1/λ} ~ U(0, 1), for a ball inside the box
    rng = np.random.default_rng(8)
    c = np.array([75.0, 30.0, 10.0])
    q = np.array(
        [sample_focus_sphere(rng, c, 8.0, lam, LO, HI, out_of_box="resample") for _ in range(3000)]
    )
    r = np.linalg.norm(q - c, axis=1) / 8.0
    assert np.all(r <= 1.0)
    assert stats.kstest(r ** (1.0 / lam), stats.uniform(0, 1).cdf).pvalue > 1e-3
    # and the direction is uniform: each coordinate of the unit vector is U(−1, 1)
    u = (q - c) / np.linalg.norm(q - c, axis=1)[:, None]
    assert stats.kstest(u[:, 2], stats.uniform(-1, 2).cdf).pvalue > 1e-3


def test_resampled_focus_for_small_lambda_falls_back_when_the_ball_misses_the_box() -> None:
    rng = np.random.default_rng(9)
    far = np.array([500.0, 30.0, 10.0])
    q = sample_focus_sphere(rng, far, 10.0, 1 / 3, LO, HI, out_of_box="resample")
    np.testing.assert_array_equal(q, [150.0, 30.0, 10.0])
