"""Module E maths: maximum-leap pruning, the banded smoothing solve, iterative re-weighting."""

from __future__ import annotations

import numpy as np
import pytest

from uav_env.config import PlannerConfig, override
from uav_env.planning.metrics import max_turning_angle_deg, path_length
from uav_env.planning.smoothing import (
    prune_path,
    raise_weights,
    segment_ends,
    smooth_banded,
    smooth_path,
)
from uav_env.sim.geometry import box_signed_distance

# an obstacle square [0.5, 1.9] × [0.3, 1.9] × [-1, 1] (z thick enough to block the plane)
OBST_C, OBST_S = np.array([1.2, 1.1, 0.0]), np.array([1.4, 1.6, 2.0])


def _seg_free_box(margin: float = 0.0):  # type: ignore[no-untyped-def]
    def check(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        t = np.linspace(0.0, 1.0, 401)
        out = np.empty(len(a), dtype=bool)
        for i in range(len(a)):
            p = a[i] + t[:, None] * (b[i] - a[i])
            out[i] = box_signed_distance(p, OBST_C, OBST_S).min() >= margin
        return out

    return check


def _pts_free_box(margin: float = 0.0):  # type: ignore[no-untyped-def]
    def check(p: np.ndarray) -> np.ndarray:
        return np.asarray(box_signed_distance(p, OBST_C, OBST_S) >= margin)

    return check


def _all_free(a: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
    return np.ones(len(a), dtype=bool)


L_PATH = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [2, 1, 0], [2, 2, 0]], dtype=float)


def test_prune_takes_the_farthest_visible_point_hand_case() -> None:
    # (0,0)→(2,2) and (0,0)→(2,1) cross the square; (0,0)→(2,0) does not
    out = prune_path(L_PATH, _seg_free_box())
    np.testing.assert_array_equal(out, L_PATH[[0, 2, 4]])


def test_prune_with_nothing_in_the_way_keeps_only_the_endpoints() -> None:
    out = prune_path(L_PATH, _all_free)
    np.testing.assert_array_equal(out, L_PATH[[0, 4]])
    assert path_length(out) <= path_length(L_PATH)


def test_prune_falls_back_to_the_next_point_when_nothing_is_visible() -> None:
    def never(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.zeros(len(a), dtype=bool)

    np.testing.assert_array_equal(prune_path(L_PATH, never), L_PATH)
    np.testing.assert_array_equal(prune_path(L_PATH[:2], never), L_PATH[:2])


def test_banded_solve_matches_the_hand_computed_three_point_case() -> None:
    # one free point x: minimise ‖q0 − 2x + q2‖² + ‖x − r‖²  ⇒  x = (2 (q0 + q2) + r) / 5
    ref = np.array([[0.0, 0.0, 0.0], [1.0, 3.0, 0.0], [2.0, 0.0, 0.0]])
    out = smooth_banded(ref, np.ones(3), lambda_s=1.0, lambda_p=1.0)
    np.testing.assert_allclose(out[1], [1.0, 0.6, 0.0])
    np.testing.assert_array_equal(out[[0, 2]], ref[[0, 2]])


def test_banded_solve_matches_a_dense_least_squares_solve() -> None:
    rng = np.random.default_rng(0)
    n_pts = 9
    ref = rng.normal(size=(n_pts, 3))
    w = rng.uniform(0.5, 5.0, n_pts)
    ls, lp, h = 2.0, 0.3, 0.5
    out = smooth_banded(ref, w, ls, lp, h=h)
    # dense: unknowns x_1..x_{N-2}; rows sqrt(ls) * second differences / h², sqrt(lp w) * fidelity
    n = n_pts - 2
    d = np.zeros((n_pts - 2, n_pts))
    for i in range(n_pts - 2):
        d[i, i : i + 3] = np.array([1.0, -2.0, 1.0]) / h**2
    a_int, a_end = d[:, 1:-1], d[:, [0, -1]]
    mat = np.vstack([np.sqrt(ls) * a_int, np.diag(np.sqrt(lp * w[1:-1]))])
    for k in range(3):
        rhs = np.concatenate(
            [-np.sqrt(ls) * a_end @ ref[[0, -1], k], np.sqrt(lp * w[1:-1]) * ref[1:-1, k]]
        )
        x = np.linalg.lstsq(mat, rhs, rcond=None)[0]
        np.testing.assert_allclose(out[1:-1, k], x, rtol=1e-9, atol=1e-12)
    assert n == out.shape[0] - 2


def test_banded_spacing_scales_the_smoothness_weight_by_h_to_the_fourth() -> None:
    rng = np.random.default_rng(1)
    ref, w = rng.normal(size=(12, 3)), rng.uniform(1.0, 2.0, 12)
    np.testing.assert_allclose(
        smooth_banded(ref, w, 1.0, 0.05, h=0.2), smooth_banded(ref, w, 1.0 / 0.2**4, 0.05)
    )


def test_banded_solve_keeps_a_straight_evenly_spaced_line() -> None:
    ref = np.linspace([0.0, 0.0, 0.0], [10.0, 5.0, 2.0], 30)
    np.testing.assert_allclose(smooth_banded(ref, np.ones(30), 1.0, 0.05), ref, atol=1e-10)
    np.testing.assert_array_equal(smooth_banded(ref[:2], np.ones(2), 1.0, 1.0), ref[:2])


def test_smoothing_lowers_the_turning_angle_and_keeps_the_endpoints() -> None:
    path = np.array([[0, 0, 0], [5, 0, 0], [5, 5, 0]], dtype=float)
    out, ok = smooth_path(
        path, _all_free, _all_free, ds=0.2, lambda_s=1.0, lambda_p=0.05, iters=5, weight_gain=10
    )
    assert ok
    np.testing.assert_array_equal(out[[0, -1]], path[[0, -1]])
    assert max_turning_angle_deg(path) == pytest.approx(90.0)
    assert max_turning_angle_deg(out) < 10.0
    assert path_length(out) < path_length(path)


def test_smoothing_reweights_around_an_obstacle_until_it_is_clear() -> None:
    # a corner hugging the square: plain smoothing cuts through it, re-weighting must not
    path = np.array([[0.0, -0.25, 0.0], [2.15, -0.25, 0.0], [2.15, 2.5, 0.0]])
    seg, pts = _seg_free_box(0.2), _pts_free_box(0.2)
    assert seg(path[:-1], path[1:]).all()
    one, ok1 = smooth_path(
        path, seg, pts, ds=0.2, lambda_s=1.0, lambda_p=0.05, iters=1, weight_gain=10
    )
    assert not ok1  # the first, unweighted solve collides, so one iteration is not enough
    np.testing.assert_array_equal(one, path)
    out, ok = smooth_path(
        path, seg, pts, ds=0.2, lambda_s=1.0, lambda_p=0.05, iters=30, weight_gain=10
    )
    assert ok
    assert pts(out).all() and seg(out[:-1], out[1:]).all()
    assert max_turning_angle_deg(out) < max_turning_angle_deg(path)


def test_smoothing_returns_the_input_when_it_cannot_clear() -> None:
    def never_pts(p: np.ndarray) -> np.ndarray:
        return np.zeros(len(p), dtype=bool)

    path = np.array([[0, 0, 0], [5, 0, 0], [5, 5, 0]], dtype=float)
    out, ok = smooth_path(
        path, _all_free, never_pts, ds=0.2, lambda_s=1.0, lambda_p=0.05, iters=3, weight_gain=10
    )
    assert not ok
    np.testing.assert_array_equal(out, path)
    two, ok2 = smooth_path(
        path[[0, 2]],
        _all_free,
        _all_free,
        ds=0.2,
        lambda_s=1.0,
        lambda_p=0.05,
        iters=3,
        weight_gain=10,
    )
    assert not ok2  # a single segment has nothing to smooth
    np.testing.assert_array_equal(two, path[[0, 2]])


def test_smoothing_spread_is_validated() -> None:
    assert PlannerConfig().smooth_spread == 2
    with pytest.raises(ValueError, match=r"planner.smooth_spread: -1 out of range"):
        override(PlannerConfig(), {"smooth_spread": -1}, where="planner.")
    path = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 0.0, 0.0]])
    free = _seg_free_box(0.2)
    with pytest.raises(ValueError, match="spread must be ≥ 0, got -1"):
        smooth_path(
            path,
            free,
            lambda p: np.ones(len(p), bool),
            ds=0.2,
            lambda_s=1.0,
            lambda_p=0.0016,
            iters=3,
            weight_gain=10.0,
            spread=-1,
        )


def test_segment_collisions_are_caught_when_every_point_is_clear() -> None:
    path = np.array([[0.0, -0.25, 0.0], [2.15, -0.25, 0.0], [2.15, 2.5, 0.0]])
    seg = _seg_free_box(0.2)
    out, ok = smooth_path(
        path, seg, _all_free, ds=0.2, lambda_s=1.0, lambda_p=0.05, iters=30, weight_gain=10
    )
    # the point check never complains, so only the segment check can keep the path clear
    assert seg(out[:-1], out[1:]).all()
    assert ok and len(out) > len(path)


def test_prune_is_never_longer_than_its_input_even_by_rounding() -> None:
    # collinear points: dropping them may not add even an ulp of length
    rng = np.random.default_rng(0)
    for _ in range(50):
        a, b = rng.uniform(-50, 50, 3), rng.uniform(-50, 50, 3)
        t = np.sort(rng.random(7))
        path = np.vstack([a, a + t[:, None] * (b - a), b])
        out = prune_path(path, _all_free)
        assert path_length(out) <= path_length(path)
        np.testing.assert_array_equal(out[0], a)
        np.testing.assert_array_equal(out[-1], b)


def test_raise_weights_raises_flagged_points_and_their_neighbours_once() -> None:
    w = np.ones(10)
    bad = np.zeros(10, dtype=bool)
    bad[[4, 5]] = True  # overlapping neighbourhoods 2..6 and 3..7
    out = raise_weights(w, bad, spread=2, gain=3.0)
    np.testing.assert_array_equal(out, [1, 1, 3, 3, 3, 3, 3, 3, 1, 1])
    np.testing.assert_array_equal(w, np.ones(10))  # the input is left alone
    edge = np.zeros(10, dtype=bool)
    edge[0] = True
    np.testing.assert_array_equal(raise_weights(w, edge, 1, 2.0), [2, 2, 1, 1, 1, 1, 1, 1, 1, 1])
    np.testing.assert_array_equal(raise_weights(w, bad, 0, 2.0), [1, 1, 1, 1, 2, 2, 1, 1, 1, 1])
    np.testing.assert_array_equal(raise_weights(w, np.zeros(10, dtype=bool), 2, 2.0), w)


def test_segment_ends_flags_both_ends_of_every_flagged_segment() -> None:
    seg = np.array([False, True, False, False, True])  # segments 1-2 and 4-5 of 6 points
    np.testing.assert_array_equal(segment_ends(seg), [False, True, True, False, True, True])
    np.testing.assert_array_equal(segment_ends(np.zeros(3, dtype=bool)), np.zeros(4, dtype=bool))
