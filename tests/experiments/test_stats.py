"""Sample statistics: confidence intervals and Welch p-values."""

from __future__ import annotations

import math

import pytest
from scipy import stats

from uav_env.experiments.stats import summarize, welch_p_value


def test_summary_matches_hand_computed_ci() -> None:
    s = summarize([1.0, 2.0, 3.0, 4.0, 5.0])
    t975_4 = 2.7764451051977987  # Student t quantile, 4 degrees of freedom
    half = t975_4 * math.sqrt(2.5) / math.sqrt(5)  # = 1.96324...
    assert (s.n, s.mean, s.std) == (5, 3.0, pytest.approx(math.sqrt(2.5)))
    assert s.ci_low == pytest.approx(3.0 - half) and s.ci_high == pytest.approx(3.0 + half)
    assert half == pytest.approx(1.963243, abs=1e-6)
    lo, hi = stats.t.interval(0.95, 4, loc=3.0, scale=stats.sem([1, 2, 3, 4, 5]))
    assert (s.ci_low, s.ci_high) == (pytest.approx(lo), pytest.approx(hi))


def test_summary_ignores_unsolved_and_small_samples() -> None:
    s = summarize([2.0, math.nan, 4.0, math.inf])
    assert s.n == 2 and s.mean == 3.0
    one = summarize([7.0])
    assert one.n == 1 and one.mean == 7.0 and math.isnan(one.std) and math.isnan(one.ci_low)
    assert summarize([]).n == 0 and math.isnan(summarize([]).mean)
    with pytest.raises(ValueError, match="confidence"):
        summarize([1.0, 2.0], confidence=1.0)


def test_summary_clips_the_interval_at_the_lower_bound() -> None:
    # one collision in five episodes: the t interval 0.2 ± 0.555 reaches below zero collisions
    free = summarize([0.0, 0.0, 1.0, 0.0, 0.0])
    clipped = summarize([0.0, 0.0, 1.0, 0.0, 0.0], lower=0.0)
    assert free.ci_low < 0.0 and clipped.ci_low == 0.0
    assert (clipped.mean, clipped.std, clipped.ci_high) == (free.mean, free.std, free.ci_high)
    # an interval above the bound is left alone
    assert summarize([4.0, 5.0, 6.0], lower=0.0) == summarize([4.0, 5.0, 6.0])


def test_summary_clips_the_interval_at_the_upper_bound() -> None:
    # an order parameter (≤ 1) of five episodes: mean 0.846, the t interval reaches 1.07
    values = [0.6, 1.0, 0.95, 0.7, 0.98]
    free = summarize(values)
    clipped = summarize(values, lower=0.0, upper=1.0)
    assert free.ci_high > 1.0 and clipped.ci_high == 1.0
    assert (clipped.mean, clipped.std, clipped.ci_low) == (free.mean, free.std, free.ci_low)
    assert summarize([0.4, 0.5, 0.6], upper=1.0) == summarize([0.4, 0.5, 0.6])


def test_welch_against_scipy_and_hand() -> None:
    a, b = [1.0, 2.0, 3.0, 4.0, 5.0], [2.0, 4.0, 6.0, 8.0, 10.0]
    p = welch_p_value(a, b)
    assert p == pytest.approx(stats.ttest_ind(a, b, equal_var=False).pvalue)
    # by hand: se² = 2.5/5 + 10/5 = 2.5, t = −3/√2.5, ν = 2.5² / (0.5²/4 + 2²/4)
    t = -3.0 / math.sqrt(2.5)
    nu = 2.5**2 / (0.5**2 / 4 + 2.0**2 / 4)
    assert p == pytest.approx(2 * stats.t.sf(abs(t), nu))
    assert math.isnan(welch_p_value([1.0], b))
    assert welch_p_value([1.0, 1.0], [1.0, 1.0]) == 1.0
    assert welch_p_value([1.0, 1.0], [2.0, 2.0]) == 0.0
