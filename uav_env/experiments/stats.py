"""Sample statistics of the experiments: mean, std, t-based confidence interval, Welch test."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from scipy import stats

CONFIDENCE = 0.95


@dataclass(frozen=True)
class Summary:
    """Sample statistics of one metric: mean, std (ddof = 1), t-based confidence interval."""

    n: int
    mean: float
    std: float
    ci_low: float
    ci_high: float


def summarize(
    values: Iterable[float],
    confidence: float = CONFIDENCE,
    *,
    lower: float | None = None,
    upper: float | None = None,
) -> Summary:
    """Mean, sample std and the two-sided Student-t confidence interval of the mean.

    ``CI = mean ± t_{(1+confidence)/2, n−1} · std / √n``, its low end raised to ``lower``
    when given: the mean of a quantity that cannot be below ``lower`` (a distance, a count,
    a time: 0) cannot be either, however few and spread the values; likewise its high end
    lowered to ``upper`` (the order parameter: 1). Non-finite values
    (unsolved runs) are left out. With n = 1 the std and the interval are ``nan``; with n = 0
    everything is.

    Raises:
        ValueError: ``confidence`` outside (0, 1).
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence: must be in (0, 1), got {confidence}")
    x = np.asarray([v for v in values if math.isfinite(v)], dtype=np.float64)
    n = len(x)
    nan = math.nan
    if n == 0:
        return Summary(0, nan, nan, nan, nan)
    mean = float(x.mean())
    if n == 1:
        return Summary(1, mean, nan, nan, nan)
    std = float(x.std(ddof=1))
    half = float(stats.t.ppf(0.5 + 0.5 * confidence, n - 1)) * std / math.sqrt(n)
    low = mean - half if lower is None else max(mean - half, lower)
    high = mean + half if upper is None else min(mean + half, upper)
    return Summary(n, mean, std, low, high)


def welch_p_value(a: Iterable[float], b: Iterable[float]) -> float:
    """Two-sided Welch t-test p-value (``scipy.stats.ttest_ind(equal_var=False)``).

    Non-finite values are left out; ``nan`` when either side has fewer than two values.
    When both samples are constant (the t statistic is undefined) the limit is returned:
    1.0 for the same constant (no difference, e.g. ablation groups whose paths are
    identical), 0.0 for different ones.
    """
    x = np.asarray([v for v in a if math.isfinite(v)], dtype=np.float64)
    y = np.asarray([v for v in b if math.isfinite(v)], dtype=np.float64)
    if len(x) < 2 or len(y) < 2:
        return math.nan
    if np.ptp(x) == 0 and np.ptp(y) == 0:
        return 0.0 if x[0] != y[0] else 1.0
    return float(stats.ttest_ind(x, y, equal_var=False).pvalue)


def wilson_interval(successes: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The Wilson score interval of a success rate ``successes / n``.

    ``(p̂ + z²/2n ± z √(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n)`` with ``z`` the two-sided normal
    quantile: unlike p̂ ± z·se it stays inside [0, 1] and is not empty at 0 or n successes.
    Its low end at 0 successes is 0 and its high end at n successes 1, exactly (as in exact
    arithmetic; the floating-point difference of the two equal terms is not). ``(nan, nan)``
    when ``n = 0``.

    Raises:
        ValueError: ``successes`` outside ``[0, n]`` or ``confidence`` outside (0, 1).
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence: must be in (0, 1), got {confidence}")
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"successes: must be in [0, n = {n}], got {successes}")
    if n == 0:
        return math.nan, math.nan
    z = float(stats.norm.ppf(0.5 + 0.5 * confidence))
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return low, high


__all__ = ["CONFIDENCE", "Summary", "summarize", "welch_p_value", "wilson_interval"]
