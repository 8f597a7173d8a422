"""Shared array checks of the control laws: each error names the argument."""

from __future__ import annotations

import numpy as np
import pytest

from uav_env.control.checks import (
    check_mask,
    check_obstacle_slots,
    check_positive,
    check_rows,
    check_slots,
    check_values,
    check_weights,
    valid_slots,
)


def test_check_positive() -> None:
    assert check_positive(2, "x") == 2.0
    for bad in (0.0, -1.0, float("nan"), float("inf"), "3", None):
        with pytest.raises(ValueError, match="x: must be a finite number > 0"):
            check_positive(bad, "x")  # type: ignore[arg-type]


def test_check_rows_names_the_first_bad_entry() -> None:
    np.testing.assert_array_equal(check_rows([[1, 2, 3]], "p"), [[1.0, 2.0, 3.0]])
    with pytest.raises(ValueError, match=r"p: expected shape \(N, 3\), got \(3,\)"):
        check_rows(np.zeros(3), "p")
    with pytest.raises(ValueError, match="p: expected 2 rows, got 1"):
        check_rows(np.zeros((1, 3)), "p", 2)
    with pytest.raises(ValueError, match=r"p: contains NaN or inf \(first at index \(1, 2\)\)"):
        check_rows(np.array([[0, 0, 0], [0, 0, np.inf]]), "p")


def test_check_values_mask_weights_slots() -> None:
    with pytest.raises(ValueError, match="w: expected shape"):
        check_values(np.zeros(2), "w", (3,))
    with pytest.raises(ValueError, match=r"w: entries must be ≥ 0\.0, got -1\.0"):
        check_values(np.array([1.0, -1.0]), "w", (2,), lo=0.0)
    with pytest.raises(ValueError, match="m: expected a bool array"):
        check_mask(np.zeros(2), "m", (2,))
    with pytest.raises(ValueError, match="a: weights must be finite and ≥ 0"):
        check_weights(np.array([np.nan]), "a", (1,))
    with pytest.raises(ValueError, match=r"s: expected shape \(2, 4, 3\)"):
        check_slots(np.zeros((2, 3, 3)), "s", 2, 4)


def test_valid_slots_strict_and_lenient() -> None:
    used = np.array([[True, False]])
    a = np.array([[[1.0, 2, 3], [np.nan, 0, 0]]])
    valid, (clean,) = valid_slots(used, (a,), ("a",), strict=True)  # NaN only where unused
    np.testing.assert_array_equal(valid, used)
    np.testing.assert_array_equal(clean, [[[1, 2, 3], [0, 0, 0]]])
    bad = np.array([[[np.nan, 2, 3], [0, 0, 0]]])
    with pytest.raises(ValueError, match=r"a: slot \[0, 0\] is in use but contains NaN"):
        valid_slots(used, (bad,), ("a",), strict=True)
    valid, (clean,) = valid_slots(used, (bad,), ("a",), strict=False)  # dropped instead
    np.testing.assert_array_equal(valid, [[False, False]])
    np.testing.assert_array_equal(clean, 0.0)


def test_check_obstacle_slots_drops_non_finite_points_and_takes_per_uav_goals() -> None:
    p = np.zeros((2, 3))
    pts = np.array([[[1.0, 0, 0]], [[np.nan, 0, 0]]])
    vel = np.zeros((2, 1, 3))
    mask = np.ones((2, 1), dtype=bool)
    _, pts_c, _, valid, g = check_obstacle_slots(p, pts, vel, mask, np.ones((2, 3)))
    np.testing.assert_array_equal(valid, [[True], [False]])
    np.testing.assert_array_equal(pts_c[1], 0.0)
    assert g.shape == (2, 3)
    with pytest.raises(ValueError, match=r"goal: expected a finite \(3,\) or \(2, 3\)"):
        check_obstacle_slots(p, pts, vel, mask, np.array([0.0, np.nan, 0.0]))
