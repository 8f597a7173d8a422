"""Path metrics of paper Table 2: length, nodes, Menger curvature, turning angle.

Pure functions over (K, 3) polylines in metres (world frame). Curvature and turning angle
depend on how densely a path is sampled, so :func:`path_metrics` reports them twice: on the
path as the planner returned it and on the path resampled by arc length at a fixed spacing
(1 m by default), which compares planners fairly (docs/model.md §2.8).

Degenerate input is handled explicitly: consecutive duplicate waypoints (zero-length
segments) are dropped before any angle or curvature is computed, collinear vertices have
curvature 0, and an exact reversal (``a → b → a``) counts as a 180° turn with the curvature
``2 / |ab|`` of the smallest circle through the three points.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np
import numpy.typing as npt

from uav_env.planning.base import PlanResult

FloatArray = npt.NDArray[np.float64]

DUPLICATE_TOL = 1e-9  # m; consecutive waypoints closer than this are one waypoint


class SegmentChecker(Protocol):
    """What :func:`check_path` needs from a world (:class:`uav_env.sim.world.World` has it)."""

    def segments_free(
        self, a: FloatArray, b: FloatArray, margin: float
    ) -> npt.NDArray[np.bool_]:  # pragma: no cover - protocol
        """(M,) whether each segment a[i] → b[i] keeps ``margin`` from every obstacle."""
        ...

    def is_free(
        self, points: FloatArray, margin: float
    ) -> npt.NDArray[np.bool_]:  # pragma: no cover - protocol
        """(M,) whether each point is in the bounds and keeps ``margin``."""
        ...


class PathMetrics(NamedTuple):
    """Metrics of one path (paper Table 2), ``nan`` where undefined.

    Attributes:
        length: polyline length, m.
        waypoints: number of waypoints of the returned path.
        nodes: the planner's live tree size (``PlanResult.num_nodes``), or ``waypoints`` when
            computed from a bare path.
        mean_curvature: mean Menger curvature over interior vertices, 1/m (as returned).
        max_turn_deg: largest turning angle between consecutive segments, degrees.
        mean_curvature_resampled: the same on the path resampled every ``spacing`` m, 1/m.
        max_turn_deg_resampled: the same on the resampled path, degrees.
        spacing: the resampling spacing, m.
    """

    length: float
    waypoints: int
    nodes: int
    mean_curvature: float
    max_turn_deg: float
    mean_curvature_resampled: float
    max_turn_deg_resampled: float
    spacing: float


def _as_path(path: npt.ArrayLike, name: str = "path") -> FloatArray:
    """Validate a polyline and return it as a (K, 3) float array."""
    p = np.asarray(path, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{name}: expected shape (K, 3), got {p.shape}")
    if not np.all(np.isfinite(p)):
        bad = int(np.argwhere(~np.isfinite(p))[0, 0])
        raise ValueError(f"{name}: waypoint {bad} is not finite: {p[bad].tolist()}")
    return p


def dedupe(path: npt.ArrayLike, tol: float = DUPLICATE_TOL) -> FloatArray:
    """Drop waypoints that repeat the previous kept one (zero-length segments).

    Args:
        path: (K, 3) waypoints, m.
        tol: waypoints closer than this to the previous kept one are dropped, m.

    Returns:
        (K', 3) waypoints, K' ≤ K; the first waypoint is always kept.
    """
    p = _as_path(path)
    if len(p) < 2:
        return p.copy()
    keep = [0]
    for i in range(1, len(p)):
        if np.linalg.norm(p[i] - p[keep[-1]]) > tol:
            keep.append(i)
    return p[keep]


def path_length(path: npt.ArrayLike) -> float:
    """Length of a polyline, m (0 for fewer than two waypoints).

    Args:
        path: (K, 3) waypoints, m.
    """
    p = _as_path(path)
    if len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def menger_curvatures(path: npt.ArrayLike) -> FloatArray:
    """Menger curvature ``4·Area/(|a||b||c|)`` at every interior vertex, 1/m.

    Zero-length segments are dropped first (:func:`dedupe`). Collinear vertices give 0; an
    exact reversal (``|c| = 0``) gives ``2/|a|``, the curvature of the smallest circle through
    the three points.

    Args:
        path: (K, 3) waypoints, m.

    Returns:
        (K' - 2,) curvatures of the K' de-duplicated waypoints (empty if K' < 3), 1/m.
    """
    p = dedupe(path)
    if len(p) < 3:
        return np.zeros(0)
    u = p[1:-1] - p[:-2]  # a: previous segment
    v = p[2:] - p[1:-1]  # b: next segment
    w = p[2:] - p[:-2]  # c: chord
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (u, v, w))
    area2 = np.linalg.norm(np.cross(u, v), axis=1)  # twice the triangle area
    out = np.zeros(len(u))
    ok = lc > DUPLICATE_TOL
    out[ok] = 2.0 * area2[ok] / (la[ok] * lb[ok] * lc[ok])  # 4·Area = 2·area2
    out[~ok] = 2.0 / la[~ok]
    return out


def mean_curvature(path: npt.ArrayLike) -> float:
    """Mean Menger curvature over interior vertices, 1/m (0 for fewer than three)."""
    k = menger_curvatures(path)
    return float(k.mean()) if len(k) else 0.0


def turning_angles_deg(path: npt.ArrayLike) -> FloatArray:
    """Angle between each pair of consecutive segments, degrees in [0, 180].

    Zero-length segments are dropped first (:func:`dedupe`).

    Args:
        path: (K, 3) waypoints, m.

    Returns:
        (K' - 2,) angles of the K' de-duplicated waypoints (empty if K' < 3), degrees.
    """
    p = dedupe(path)
    if len(p) < 3:
        return np.zeros(0)
    seg = np.diff(p, axis=0)
    u, v = seg[:-1], seg[1:]
    cos = np.einsum("ij,ij->i", u, v) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
    return np.asarray(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def max_turning_angle_deg(path: npt.ArrayLike) -> float:
    """Largest turning angle between consecutive segments, degrees (0 for a straight path)."""
    a = turning_angles_deg(path)
    return float(a.max()) if len(a) else 0.0


def resample_path(path: npt.ArrayLike, spacing: float) -> FloatArray:
    """Resample a polyline by arc length every ``spacing`` m, keeping both endpoints.

    Points are placed at arc lengths ``0, spacing, 2·spacing, ...`` and the end point is
    appended (the last gap may be shorter than ``spacing``, but never shorter than
    ``1e-9`` m).

    Args:
        path: (K, 3) waypoints, m (K ≥ 1).
        spacing: arc-length spacing, m (> 0).

    Returns:
        (L, 3) points on the polyline, m; a single point if the path has zero length.

    Raises:
        ValueError: bad shape, non-finite waypoint, empty path or ``spacing`` ≤ 0.
    """
    if not (np.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing: must be finite and > 0, got {spacing}")
    p = dedupe(path)
    if len(p) == 0:
        raise ValueError("path: empty, nothing to resample")
    if len(p) == 1:
        return p.copy()
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    total = s[-1]
    targets = np.arange(0.0, total, spacing)
    if total - targets[-1] > DUPLICATE_TOL:
        targets = np.append(targets, total)
    else:
        targets[-1] = total
    out = np.stack([np.interp(targets, s, p[:, k]) for k in range(3)], axis=1)
    out[0], out[-1] = p[0], p[-1]
    return out


def path_metrics(result_or_path: PlanResult | npt.ArrayLike, spacing: float = 1.0) -> PathMetrics:
    """All Table 2 path metrics of a plan result or a bare path.

    Args:
        result_or_path: a :class:`PlanResult` (its ``path`` and ``num_nodes`` are used) or a
            (K, 3) path, m.
        spacing: resampling spacing for the fair curvature / turning-angle figures, m.

    Returns:
        The metrics. For an unsolved result or an empty path the path metrics are ``nan``
        and ``waypoints`` is 0, while ``nodes`` stays the result's tree size (the search
        still built a tree; 0 for an empty bare path).

    Raises:
        ValueError: bad path shape, non-finite waypoint or ``spacing`` ≤ 0.
    """
    if not (np.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing: must be finite and > 0, got {spacing}")
    if isinstance(result_or_path, PlanResult):
        path = _as_path(result_or_path.path, "result.path")
        nodes = int(result_or_path.num_nodes)
        if not result_or_path.solved:
            path = np.zeros((0, 3))
    else:
        path = _as_path(result_or_path)
        nodes = len(path)
    if len(path) == 0:
        nan = float("nan")
        return PathMetrics(nan, 0, nodes, nan, nan, nan, nan, spacing)
    resampled = resample_path(path, spacing)
    return PathMetrics(
        length=path_length(path),
        waypoints=len(path),
        nodes=nodes,
        mean_curvature=mean_curvature(path),
        max_turn_deg=max_turning_angle_deg(path),
        mean_curvature_resampled=mean_curvature(resampled),
        max_turn_deg_resampled=max_turning_angle_deg(resampled),
        spacing=spacing,
    )


def check_path(world: SegmentChecker, path: npt.ArrayLike, margin: float) -> bool:
    """Whether every waypoint is in the map and every segment keeps ``margin`` from obstacles.

    Waypoints go through ``world.is_free`` (bounds and clearance), segments through
    ``world.segments_free``. An empty path is not a path (False).

    Args:
        world: a collision world (``segments_free`` and ``is_free``).
        path: (K, 3) waypoints, m.
        margin: required clearance, m (≥ 0).

    Raises:
        ValueError: bad path shape, non-finite waypoint or negative margin.
    """
    if not (np.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin: must be finite and ≥ 0, got {margin}")
    p = _as_path(path)
    if len(p) == 0:
        return False
    if not np.all(world.is_free(p, margin)):
        return False
    if len(p) == 1:
        return True
    return bool(np.all(world.segments_free(p[:-1], p[1:], margin)))


__all__ = [
    "PathMetrics",
    "check_path",
    "dedupe",
    "max_turning_angle_deg",
    "mean_curvature",
    "menger_curvatures",
    "path_length",
    "path_metrics",
    "resample_path",
    "turning_angles_deg",
]


def ellipse_share(
    lo: npt.ArrayLike,
    hi: npt.ArrayLike,
    start: npt.ArrayLike,
    goal: npt.ArrayLike,
    c_best: float,
    samples: int = 20000,
    seed: int = 0,
) -> float:
    """Share of the map box inside DASRRT* module D's ellipsoid ``Φ(q) ≤ c_best``.

    ``Φ(q) = ‖q − q_start‖ + ‖q − q_goal‖`` (docs/model.md §2.5): the region module D keeps
    once a path of cost ``c_best`` exists; what it can retire is the rest of the box. A
    Monte Carlo estimate on ``samples`` uniform points of its own generator (``seed``), so
    the same arguments give the same share (standard error ≤ 0.5 / √samples).

    Args:
        lo: (3,) lower corner of the map box, m.
        hi: (3,) upper corner, m.
        start: (3,) ``q_start``, m.
        goal: (3,) ``q_goal``, m.
        c_best: best path cost, m (``inf``: the whole box).
        samples: Monte Carlo points (≥ 1).
        seed: their generator's seed.

    Returns:
        The share in [0, 1].

    Raises:
        ValueError: ``samples`` < 1 or ``c_best`` NaN.
    """
    if samples < 1:
        raise ValueError(f"ellipse share: samples must be ≥ 1, got {samples}")
    if np.isnan(c_best):
        raise ValueError("ellipse share: c_best is NaN")
    if not np.isfinite(c_best):
        return 1.0
    lo_, hi_ = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    q = lo_ + (hi_ - lo_) * np.random.default_rng(seed).random((samples, 3))
    phi = np.linalg.norm(q - np.asarray(start), axis=1) + np.linalg.norm(
        q - np.asarray(goal), axis=1
    )
    return float(np.mean(phi <= c_best))
