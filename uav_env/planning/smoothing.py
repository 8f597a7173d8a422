"""Path post-processing of DASRRT* module E (docs/model.md §2.6, paper §3.1.4): prune,
resample, smooth.

Pure functions (resampling is :func:`uav_env.planning.metrics.resample_path`); the collision
world enters only through two callables, so the maths can be tested without PyBullet:

* ``segments_free(a, b) -> (M,) bool`` for (M, 3) segment ends (clearance margin included);
* ``points_free(p) -> (M,) bool`` for (M, 3) points (clearance margin included).

The smoothing problem is the paper's: with fixed endpoints ``q_0``, ``q_{N−1}``, minimise

    λ_s Σ_{i=1}^{N−2} ‖(q_{i−1} − 2 q_i + q_{i+1}) / h²‖² + λ_p Σ_{i=1}^{N−2} w_i ‖q_i − q_i^ref‖²,

with the second difference divided by ``h²`` as in the paper's operator ``A = (1/h²)
tridiag(1, −2, 1)`` (``h`` the resampling interval Δs_smooth, so ``λ_s`` weighs a discrete
curvature, not a spacing-dependent difference). The normal equations
``(λ_s AᵀA + λ_p W) π = λ_p W π_ref − λ_s Aᵀ b`` are pentadiagonal and symmetric positive
definite (``A`` is n × n, ``n = N − 2``; ``b`` holds the fixed-endpoint terms the paper's compact
form leaves implicit) and are solved with :func:`scipy.linalg.solveh_banded` (banded
Cholesky, the symmetric counterpart of ``solve_banded``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt
from scipy.linalg import solveh_banded

from uav_env.planning.metrics import resample_path

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
SegmentCheck = Callable[[FloatArray, FloatArray], BoolArray]
PointCheck = Callable[[FloatArray], BoolArray]


def prune_path(path: FloatArray, segments_free: SegmentCheck) -> FloatArray:
    """Maximum-leap pruning: from each kept point jump to the farthest visible later point.

    From ``q_i`` every later point ``q_j`` is tested in one batched call and the largest ``j``
    with a free segment is kept; repeat from ``q_j`` until the last point. If no later point
    is visible (only possible when the input itself collides) the next point is kept, so the
    result is never longer than the input and always ends at its last point.

    Args:
        path: (K, 3) waypoints, m.
        segments_free: the segment check.

    Returns:
        (K', 3) pruned waypoints with the same endpoints, K' ≤ K.
    """
    p = np.asarray(path, dtype=np.float64)
    k = p.shape[0]
    if k <= 2:
        return p.copy()
    keep = [0]
    i = 0
    while i < k - 1:
        cand = np.arange(i + 1, k)
        free = segments_free(np.repeat(p[i : i + 1], cand.size, axis=0), p[cand])
        ok = cand[np.asarray(free, dtype=bool)]
        i = int(ok.max()) if ok.size else i + 1
        keep.append(i)
    out = p[keep]
    # the triangle inequality makes the result no longer than the input; dropping collinear
    # points can still add a rounding ulp, so keep the contract exactly
    if _length(out) > _length(p):
        return p.copy()
    return out.copy()


def _length(p: FloatArray) -> float:
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def smooth_banded(
    ref: FloatArray, weights: FloatArray, lambda_s: float, lambda_p: float, h: float = 1.0
) -> FloatArray:
    """Solve the fixed-endpoint smoothing system once.

    Args:
        ref: (N, 3) reference points ``π_ref``, m; ``ref[0]`` and ``ref[-1]`` are kept.
        weights: (N,) fidelity weights ``w_i`` (> 0; entries 0 and N−1 unused).
        lambda_s: smoothness weight λ_s (≥ 0).
        lambda_p: fidelity weight λ_p (> 0).
        h: point spacing of ``A = (1/h²) tridiag(1, −2, 1)``, m (> 0).

    Returns:
        (N, 3) smoothed points, m, with the same endpoints.
    """
    q = np.asarray(ref, dtype=np.float64)
    n_pts = q.shape[0]
    if n_pts <= 2:
        return q.copy()
    n = n_pts - 2
    w = np.asarray(weights, dtype=np.float64)[1:-1]
    ls = lambda_s / h**4  # λ_s AᵀA with A = T / h² is (λ_s / h⁴) TᵀT
    # TᵀT of the tridiagonal T = tridiag(1, −2, 1): 4 + (j > 0) + (j < n−1) on the diagonal,
    # −4 on the first and 1 on the second off-diagonal.
    diag = np.full(n, 6.0)
    diag[0] -= 1.0
    diag[-1] -= 1.0
    ab = np.zeros((3, n))
    ab[2] = ls * diag + lambda_p * w
    ab[1, 1:] = -4.0 * ls
    ab[0, 2:] = ls
    b = np.zeros((n, 3))
    b[0] += q[0]
    b[-1] += q[-1]
    a_b = -2.0 * b
    a_b[1:] += b[:-1]
    a_b[:-1] += b[1:]
    rhs = lambda_p * w[:, None] * q[1:-1] - ls * a_b
    out = q.copy()
    out[1:-1] = solveh_banded(ab, rhs, lower=False, check_finite=False)
    return out


def smooth_path(
    path: FloatArray,
    segments_free: SegmentCheck,
    points_free: PointCheck,
    *,
    ds: float,
    lambda_s: float,
    lambda_p: float,
    iters: int,
    weight_gain: float,
    spread: int = 2,
) -> tuple[FloatArray, bool]:
    """Iterative collision-aware smoothing of a (pruned, collision-free) path.

    Steps (paper §3.1.4): resample at ``ds``; weights ``w = 1``; solve
    :func:`smooth_banded` with ``h = ds``; collect the points that collide (point check) and,
    once no point does, both ends of every colliding segment; multiply the weights of those
    points and of ``spread`` neighbours on each side by ``weight_gain``; repeat until nothing
    collides or ``iters`` solves were made.

    Args:
        path: (K, 3) collision-free path, m.
        segments_free: the segment check (margin included).
        points_free: the point check (margin included).
        ds: resampling interval Δs_smooth, m.
        lambda_s: smoothness weight λ_s.
        lambda_p: fidelity weight λ_p.
        iters: cap on solves (≥ 1).
        weight_gain: factor (> 1) applied to the weights of colliding points.
        spread: neighbours on each side of a colliding point whose weight is raised too
            (≥ 0).

    Returns:
        (the smoothed (M, 3) path, True) if a collision-free smooth path was found, else
        (``path`` unchanged, False).
    """
    if spread < 0:
        raise ValueError(f"smoothing: spread must be ≥ 0, got {spread}")
    p = np.asarray(path, dtype=np.float64)
    if p.shape[0] <= 2:
        return p.copy(), False
    ref = resample_path(p, ds)
    if ref.shape[0] <= 2:
        return p.copy(), False
    w = np.ones(ref.shape[0])
    for _ in range(iters):
        cand = smooth_banded(ref, w, lambda_s, lambda_p, h=ds)
        bad = ~np.asarray(points_free(cand), dtype=bool)
        if not np.any(bad):  # segments only once every point is clear
            bad = segment_ends(~np.asarray(segments_free(cand[:-1], cand[1:]), dtype=bool))
            if not np.any(bad):
                return cand, True
        w = raise_weights(w, bad, spread, weight_gain)
    return p.copy(), False


def segment_ends(seg_bad: BoolArray) -> BoolArray:
    """(N,) the points at either end of a flagged segment, from (N−1,) segment flags."""
    seg = np.asarray(seg_bad, dtype=bool)
    out = np.zeros(seg.size + 1, dtype=bool)
    out[:-1] |= seg
    out[1:] |= seg
    return out


def raise_weights(w: FloatArray, bad: BoolArray, spread: int, gain: float) -> FloatArray:
    """Step 4 of the paper's smoothing: raise the weights of flagged points and neighbours.

    Args:
        w: (N,) current weights.
        bad: (N,) flagged (colliding) points.
        spread: neighbours on each side of a flagged point that are raised too (≥ 0).
        gain: factor applied once to every raised weight (overlapping neighbourhoods do not
            compound).

    Returns:
        (N,) the new weights (``w`` is not modified).
    """
    n = w.size
    idx = np.flatnonzero(bad)
    lo = np.maximum(idx - spread, 0)
    hi = np.minimum(idx + spread, n - 1)
    mark = np.zeros(n + 1, dtype=np.int64)
    np.add.at(mark, lo, 1)
    np.add.at(mark, hi + 1, -1)
    out = np.asarray(w, dtype=np.float64).copy()
    out[np.cumsum(mark[:-1]) > 0] *= gain
    return out
