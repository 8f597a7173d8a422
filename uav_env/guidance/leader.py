"""Virtual leader and local-target selection (docs/model.md §4.1–§4.2, paper §3.3).

:class:`GlobalPath` wraps the planner's polyline (arc length, Menger curvature per vertex,
nearest point, point at arc length). :func:`lookahead_step` is the curvature-driven step
``Δs``. :class:`VirtualLeader` integrates the damped leader::

    v̇_0 = −γ1 v_0 + F_att + F_rep + F_form
    F_att  = k_att (s_local − p_0)
    F_rep  = Σ_o −∇U_o  (improved APF of :mod:`uav_env.control.forces`, gain k_rep)
    F_form = k_form (c − p_0),  c = (1/N) Σ_i (p_i − d_i)                      [reconstruction]
    k_form = k_form0 exp(−γ2 / ‖p_0 − p_goal‖) while ‖p_0 − p_goal‖ > δ_goal, else 0

with ``u = F_att + F_rep + F_form`` saturated to ``u_max`` and ``v_0`` to ``v_max`` (eq. 3 with
γ1 in place of γ). ``F_form`` vanishes on a perfect formation and pulls the leader back when
followers lag, so the leader waits for them (the paper's "waiting stage").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np
import numpy.typing as npt
from scipy.special import expit

from uav_env.config import ControllerConfig, DynamicsConfig, LeaderConfig
from uav_env.control.checks import check_obstacle_slots
from uav_env.control.forces import apf_gradient_force
from uav_env.sim.dynamics import step_double_integrator

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


class SegmentChecker(Protocol):
    """What answers straight-segment queries (:class:`uav_env.sim.world.World` does)."""

    def segments_free(
        self, a: npt.ArrayLike, b: npt.ArrayLike, margin: float
    ) -> npt.NDArray[np.bool_]:
        """(M,) whether each segment ``a[i] → b[i]`` keeps ``margin`` from obstacles."""
        ...


def _vec3(x: npt.ArrayLike, name: str) -> FloatArray:
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected a finite (3,) vector, got shape {a.shape}")
    return a


#: the most elements one array of :meth:`GlobalPath.project_windows` holds (128 KB)
_BLOCK_ELEMENTS = 16_384


class GlobalPath:
    """A polyline path with arc-length parametrisation.

    Args:
        points: (K, 3) vertices, m, world frame, K ≥ 2, no zero-length segment.

    Raises:
        ValueError: fewer than 2 points, non-finite values or a zero-length segment (index).
    """

    def __init__(self, points: npt.ArrayLike) -> None:
        pts = np.array(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 2:
            raise ValueError(f"points: expected shape (K ≥ 2, 3), got {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("points: contains NaN or inf")
        seg = np.diff(pts, axis=0)
        seg_len = np.linalg.norm(seg, axis=1)
        zero = np.flatnonzero(seg_len <= 0.0)
        if zero.size:
            raise ValueError(
                f"points: zero-length segment between vertices {zero[0]} and {zero[0] + 1}"
            )
        pts.setflags(write=False)
        self._points = pts
        self._seg = seg
        self._seg_len = seg_len
        self._s = np.concatenate([[0.0], np.cumsum(seg_len)])
        self._curv = self._menger(pts)
        # precomputed for the per-step queries
        self._starts = pts[:-1]
        # (3, K−1) segment starts and vectors, one row per axis, for :meth:`_project`
        self._starts_t = np.ascontiguousarray(self._starts.T)
        self._seg_t = np.ascontiguousarray(seg.T)
        # per segment: start (3), vector (3), start arc length, length — one row per segment
        self._seg_rows = np.concatenate(
            [self._starts, seg, self._s[:-1, None], seg_len[:, None]], axis=1
        )
        self._seg_len2 = seg_len**2
        self._seg_lo, self._seg_hi = self._s[:-1], self._s[1:]
        self._columns = tuple(np.ascontiguousarray(pts[:, k]) for k in range(3))
        self._length = float(self._s[-1])

    @staticmethod
    def _menger(pts: FloatArray) -> FloatArray:
        """Menger curvature ``4·Area / (|a||b||c|)`` at interior vertices; 0 at both ends."""
        k = np.zeros(len(pts))
        if len(pts) >= 3:
            a = pts[1:-1] - pts[:-2]
            b = pts[2:] - pts[1:-1]
            c = pts[2:] - pts[:-2]
            cross = np.linalg.norm(np.cross(a, b), axis=1)  # 2·Area
            den = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1) * np.linalg.norm(c, axis=1)
            k[1:-1] = np.divide(2.0 * cross, den, out=np.zeros_like(den), where=den > 0.0)
        return k

    @property
    def points(self) -> FloatArray:
        """(K, 3) vertices, m (read-only)."""
        return self._points

    @property
    def arc_lengths(self) -> FloatArray:
        """(K,) arc length of each vertex from the start, m."""
        return self._s

    @property
    def length(self) -> float:
        """Total length, m."""
        return self._length

    @property
    def curvature(self) -> FloatArray:
        """(K,) Menger curvature per vertex, 1/m (0 at the end points)."""
        return self._curv

    def nearest(
        self, p: npt.ArrayLike, s_range: tuple[float, float] | None = None
    ) -> tuple[int, FloatArray, float]:
        """Closest point of the path to ``p``.

        Args:
            p: (3,) query point, m.
            s_range: optional ``(s_lo, s_hi)`` arc-length window to search in, m.

        Returns:
            ``(index, point, s)``: the vertex nearest to the closest point (the one whose
            curvature applies), the (3,) closest point on the polyline, its arc length, m.
        """
        return self._nearest(_vec3(p, "p"), s_range)

    def _nearest(
        self, q: FloatArray, s_range: tuple[float, float] | None
    ) -> tuple[int, FloatArray, float]:
        """:meth:`nearest` of a checked finite (3,) point."""
        index, point, s = self._project(q[None, :], s_range)
        return int(index[0]), point[0], float(s[0])

    def nearest_points(
        self, points: npt.ArrayLike, s_range: tuple[float, float] | None = None
    ) -> FloatArray:
        """The closest point of the path to each of ``points``.

        Args:
            points: (M, 3) query points, m (finite).
            s_range: optional ``(s_lo, s_hi)`` arc-length window to search in, m.

        Returns:
            (M, 3) closest points on the polyline (within the window), m.
        """
        q = np.asarray(points, dtype=np.float64)
        if q.ndim != 2 or q.shape[1] != 3 or not np.all(np.isfinite(q)):
            raise ValueError(f"points: expected finite (M, 3) points, got shape {q.shape}")
        return self._project(q, s_range)[1]

    def reachable_from(
        self,
        points: FloatArray,
        near: FloatArray,
        s_range: tuple[float, float],
        world: SegmentChecker,
        *,
        clearance: FloatArray | None = None,
        spacing: float = 1.0,
    ) -> FloatArray:
        """Each point's nearest path point *in line of sight* within the arc window.

        The nearest point ``near`` (of the window: :meth:`project_windows` computes them for
        many windows at once) when the straight segment to it is free; else the nearest free
        one of the window's points every ``spacing`` m of arc; else (nothing in sight) the
        nearest point. This is the paper's "nearest reachable path point" of the Mode 2
        attraction (docs/model.md §4.4): through a wall, the nearest point is not the one to
        steer to.

        Args:
            points: (M, 3) finite query points, m.
            near: (M, 3) their nearest path points in the window, m.
            s_range: ``(s_lo, s_hi)`` arc-length window, m.
            world: what answers ``segments_free(a, b, margin)`` (the collision world).
            clearance: optional (M,) lengths below which a segment from a point is free
                without a query (its obstacle-free ball), m.
            spacing: arc-length step of the fallback candidates, m, > 0.

        Returns:
            (M, 3) path points, m.
        """
        if clearance is None:
            free = world.segments_free(points, near, 0.0)
        else:
            d = near - points
            free = np.sqrt(np.add.reduce(d * d, axis=1)) < clearance
            if not free.all():
                ask = ~free
                free[ask] = world.segments_free(points[ask], near[ask], 0.0)
        if free.all():
            return near
        lo = min(max(s_range[0], 0.0), self._length)
        hi = min(max(s_range[1], lo), self._length)
        arcs = np.append(np.arange(lo, hi, spacing), hi)
        cand = np.stack([np.interp(arcs, self._s, col) for col in self._columns], axis=1)
        out = near.copy()
        # every blocked point's candidates, nearest first, in one segment query
        blocked = np.flatnonzero(~free)
        q = points[blocked]
        order = np.argsort(np.linalg.norm(cand[None] - q[:, None], axis=2), axis=1, kind="stable")
        ends = cand[order]  # (F, C, 3)
        c = len(cand)
        ok = world.segments_free(np.repeat(q, c, axis=0), ends.reshape(-1, 3), 0.0)
        ok = ok.reshape(len(blocked), c)
        seen = ok.any(axis=1)
        first = ok.argmax(axis=1)
        out[blocked[seen]] = ends[seen, first[seen]]
        return out

    def _project(
        self, q: FloatArray, s_range: tuple[float, float] | None
    ) -> tuple[npt.NDArray[np.int64], FloatArray, FloatArray]:
        """Closest path points of the (M, 3) points ``q``: (M,) vertex index (the one whose
        curvature applies), (M, 3) points and (M,) arc lengths.

        With a window, only the segments overlapping it (a contiguous run, found by binary
        search on the arc lengths) are projected on; when none overlaps, all are. The
        per-segment arithmetic is the same either way, so the result does not depend on
        how many segments are searched.

        Each of the S segments ``a + t (b − a)``, t ∈ [0, 1], is projected on with
        ``t = clip((q − a)·(b − a) / ‖b − a‖², 0, 1)``; the nearest projection wins (the
        first on a tie). The arrays are (M, 3, S), one row per axis, so that every NumPy
        loop runs along the S segments (an (M, S, 3) layout runs S·M loops of 3), and are
        updated in place. The dot product adds its terms in the order x + z + y, the order
        of ``np.einsum("mij,ij->mi")`` (NumPy 2.4), which computed it before: the results
        are bit for bit those of that version (~15 % faster, 100 µs → 85 µs a call at M = 5).
        """
        lo_seg, hi_seg = 0, len(self._seg_len)
        if s_range is not None:
            lo, hi = s_range
            if not (math.isnan(lo) or math.isnan(hi)):  # NaN bounds overlap nothing
                # overlapping segments i: s_hi[i] >= lo and s_lo[i] <= hi (both monotone in i)
                first = int(self._seg_hi.searchsorted(lo, side="left"))
                last = int(self._seg_lo.searchsorted(hi, side="right"))
                if first < last:
                    lo_seg, hi_seg = first, last
        window = slice(lo_seg, hi_seg)
        starts, seg = self._starts_t[:, window], self._seg_t[:, window]  # (3, S)
        qc = q[:, :, None]  # (M, 3, 1)
        terms = qc - starts  # (M, 3, S): the terms of (q − a)·(b − a)
        terms *= seg
        t = terms[:, 0] + terms[:, 2]  # (M, S)
        t += terms[:, 1]
        t /= self._seg_len2[window]
        np.maximum(t, 0.0, out=t)  # clip to [0, 1], without np.clip's Python layer
        np.minimum(t, 1.0, out=t)
        diff = t[:, None, :] * seg  # (M, 3, S): projection − q, in place
        diff += starts
        diff -= qc
        diff *= diff
        dist = np.sqrt(np.add.reduce(diff, axis=1))  # (M, S), as np.linalg.norm
        j = dist.argmin(axis=1)
        tj = t.ravel()[j + np.arange(0, t.size, t.shape[1])]  # t[m, j[m]]
        i = lo_seg + j
        # the chosen projections again, from the same operands (so the same values)
        rows = self._seg_rows[i]
        point = rows[:, 0:3] + tj[:, None] * rows[:, 3:6]
        index = i + (tj >= 0.5)  # the nearer end of the segment
        return index, point, rows[:, 6] + tj * rows[:, 7]

    def project_windows(
        self, q: FloatArray, lo: FloatArray, hi: FloatArray
    ) -> tuple[npt.NDArray[np.int64], FloatArray, FloatArray]:
        """:meth:`_project` of points each in its window, all at once, bit for bit.

        Either (M, 3) points ``q``, each in its own arc-length window ``[lo[m], hi[m]]``
        (m; (M,) each, finite): the same (M,) vertex index, (M, 3) points and (M,) arc
        lengths as :meth:`_project`; or (G, N, 3) points with (G,) windows, one per group
        of N (a formation's UAVs share theirs): (G, N), (G, N, 3) and (G, N).

        Each window's run of segments is gathered once into a (3, G, 1, W) table padded to
        the longest run (the padding is never chosen) and shared by its group's points; the
        per-segment arithmetic is :meth:`_project`'s, in the same order.
        """
        grouped = q.ndim == 3
        qg = q if grouped else q[:, None, :]  # (G, N, 3)
        g, n = qg.shape[:2]
        if g == 1 or ((lo == lo[0]).all() and (hi == hi[0]).all()):  # one window: its slice
            index, point, arc = self._project(qg.reshape(-1, 3), (float(lo[0]), float(hi[0])))
            if grouped:
                return index.reshape(g, n), point.reshape(g, n, 3), arc.reshape(g, n)
            return index, point, arc
        first = self._seg_hi.searchsorted(lo, side="left")
        last = self._seg_lo.searchsorted(hi, side="right")
        none = first >= last  # no segment overlaps: search them all, as _project does
        first = np.where(none, 0, first)
        last = np.where(none, len(self._seg_len), last)
        index = np.empty((g, n), dtype=np.int64)
        point = np.empty((g, n, 3))
        arc = np.empty((g, n))
        # blocks of windows whose tables stay within _BLOCK_ELEMENTS (cache-sized: large
        # temporaries cost page faults on every call)
        per_window = 3 * n * int((last - first).max())
        step = max(1, _BLOCK_ELEMENTS // max(per_window, 1))
        for a in range(0, g, step):
            b = slice(a, a + step)
            index[b], point[b], arc[b] = self._project_block(qg[b], first[b], last[b])
        if grouped:
            return index, point, arc
        return index[:, 0], point[:, 0], arc[:, 0]

    def _project_block(
        self, qg: FloatArray, first: npt.NDArray[np.int64], last: npt.NDArray[np.int64]
    ) -> tuple[npt.NDArray[np.int64], FloatArray, FloatArray]:
        """:meth:`project_windows` of the (G, N, 3) points on the (G,) segment runs
        ``first[g]:last[g]``: (G, N) indices, (G, N, 3) points, (G, N) arc lengths."""
        width = int((last - first).max())
        cols = first[:, None] + np.arange(width)  # (G, W)
        valid = cols < last[:, None]
        cols = np.where(valid, cols, first[:, None])  # padding repeats a real segment
        # laid out (3, G, N, W), axis first, so every array is contiguous; np.take gathers
        # (advanced indexing of a (3, S) table is several times slower)
        starts = np.take(self._starts_t, cols, axis=1)[:, :, None, :]
        seg = np.take(self._seg_t, cols, axis=1)[:, :, None, :]
        qc = qg.transpose(2, 0, 1)[..., None]
        terms = qc - starts
        terms *= seg
        t = terms[0] + terms[2]  # (G, N, W)
        t += terms[1]
        t /= np.take(self._seg_len2, cols)[:, None, :]
        np.maximum(t, 0.0, out=t)  # clip to [0, 1], without np.clip's Python layer
        np.minimum(t, 1.0, out=t)
        diff = t[None] * seg
        diff += starts
        diff -= qc
        diff *= diff
        dist = np.sqrt(np.add.reduce(diff, axis=0))  # (G, N, W)
        dist[~np.broadcast_to(valid[:, None, :], dist.shape)] = np.inf
        j = dist.argmin(axis=2)  # (G, N)
        tj = np.take_along_axis(t, j[..., None], axis=2)[..., 0]
        i = first[:, None] + j
        rows = self._seg_rows[i]
        point = rows[..., 0:3] + tj[..., None] * rows[..., 3:6]
        return i + (tj >= 0.5), point, rows[..., 6] + tj * rows[..., 7]

    def points_at(self, s: FloatArray) -> FloatArray:
        """(M, 3) :meth:`point_at` of each finite arc length of ``s``, m (the same values)."""
        sc = np.minimum(np.maximum(s, 0.0), self._length)
        return np.stack([np.interp(sc, self._s, col) for col in self._columns], axis=1)

    def point_at(self, s: float) -> FloatArray:
        """(3,) point at arc length ``s`` (clipped to ``[0, length]``), m."""
        if not math.isfinite(s):
            raise ValueError(f"s: must be finite, got {s!r}")
        return self._point_at(float(s))

    def _point_at(self, s: float) -> FloatArray:
        """:meth:`point_at` of a finite ``s``."""
        sc = min(max(s, 0.0), self._length)
        return np.array([np.interp(sc, self._s, col) for col in self._columns])

    def arc_positions(
        self, points: FloatArray, s_range: tuple[float, float] | None = None
    ) -> FloatArray:
        """(M,) arc length of the path point closest to each of the (M, 3) finite
        ``points``, m, searched in the optional arc-length window ``s_range`` (m).

        The per-UAV progress of ``urban_formation_v2`` (docs/model.md §7.5) is measured
        with it.
        """
        return self._project(points, s_range)[2]


def lookahead_step(kappa: float, cfg: LeaderConfig) -> float:
    """Curvature-driven look-ahead ``Δs`` (docs/model.md §4.2).

    ``Δs = Δs_min + (Δs_max − Δs_min)(1 − 1/(1 + exp(−α(κ − κ_th))))``: sharper turn, shorter
    step; always within ``[Δs_min, Δs_max]``.

    Args:
        kappa: path curvature at the nearest path point, 1/m, ≥ 0.
        cfg: Δs_min, Δs_max, α, κ_th.

    Returns:
        Δs, m.
    """
    if not (math.isfinite(kappa) and kappa >= 0.0):
        raise ValueError(f"kappa: must be a finite number ≥ 0, got {kappa!r}")
    # 1/(1 + exp(−x)) = expit(x); stable for large |x|.
    sig = float(expit(cfg.alpha * (kappa - cfg.kappa_th)))
    return cfg.ds_min + (cfg.ds_max - cfg.ds_min) * (1.0 - sig)


def _lookahead_steps(kappa: FloatArray, cfg: LeaderConfig) -> FloatArray:
    """:func:`lookahead_step` of every entry of a finite, ≥ 0 curvature array (same values:
    the same ufunc and arithmetic, elementwise)."""
    sig = expit(cfg.alpha * (kappa - cfg.kappa_th))
    return np.asarray(cfg.ds_min + (cfg.ds_max - cfg.ds_min) * (1.0 - sig))


class LeaderBatch:
    """The state of B virtual leaders as arrays, and the one step that advances them (module
    doc): the core's leaders, one per mission (:class:`uav_env.core.MissionBatch`).

    Leaders on one path (the same :class:`GlobalPath` object) are stepped as one array
    computation; leaders on B different paths cost B of them.

    Args:
        num_leaders: B ≥ 1.
        cfg: leader gains.
        dyn: ``u_max`` and ``v_max`` (``γ`` and ``Δt`` are not used: γ1 and the step's ``dt``
            are).
        rho_min: obstacle distance clamp of the repulsion, m (default ``controller.rho_min``,
            the one clamp of every APF).

    Attributes:
        p, v: (B, 3) positions, m, and velocities, m/s.
        target: (B, 3) local targets ``s_local``, m.
        nearest: (B, 3) the path points nearest to the leaders, m.
        goal: (B, 3) mission goals, m.
        s: (B,) arc lengths of ``nearest``, m (the progress measure).
        index: (B,) the path vertex whose curvature sets the next Δs.
        att, rep, form: (B, 3) the force terms of the last step; k_form: (B,) its gain.
        paths: each leader's :class:`GlobalPath` (``None`` before its first :meth:`reset`).
    """

    def __init__(
        self,
        num_leaders: int,
        cfg: LeaderConfig,
        dyn: DynamicsConfig,
        rho_min: float | None = None,
    ) -> None:
        if rho_min is None:
            rho_min = ControllerConfig().rho_min
        if not (math.isfinite(rho_min) and rho_min > 0.0):
            raise ValueError(f"rho_min: must be a finite number > 0, got {rho_min!r}")
        b = num_leaders
        self.num_leaders = b
        self.cfg = cfg
        self.dyn = dyn
        self.rho_min = float(rho_min)
        self.p = np.zeros((b, 3))
        self.v = np.zeros((b, 3))
        self.target = np.zeros((b, 3))
        self.nearest = np.zeros((b, 3))
        self.goal = np.zeros((b, 3))
        self.s = np.zeros(b)
        self.index = np.zeros(b, dtype=np.int64)
        self.att = np.zeros((b, 3))
        self.rep = np.zeros((b, 3))
        self.form = np.zeros((b, 3))
        self.k_form = np.zeros(b)
        #: (B,) whether a leader has been reset, and has stepped since
        self.ready = np.zeros(b, dtype=bool)
        self.stepped = np.zeros(b, dtype=bool)
        self.paths: list[GlobalPath | None] = [None] * b
        # Δs of every path vertex, looked up by the nearest vertex each step
        self._ds: list[FloatArray] = [np.zeros(0)] * b

    def reset(
        self,
        b: int,
        path: GlobalPath,
        goal: npt.ArrayLike,
        p0: npt.ArrayLike,
        v0: npt.ArrayLike | None = None,
    ) -> None:
        """Put leader ``b`` on ``path`` towards ``goal`` (3,) m, at ``p0`` (m) with velocity
        ``v0`` (m/s, default 0)."""
        goal_, p = _vec3(goal, "goal"), _vec3(p0, "p0")
        v = np.zeros(3) if v0 is None else _vec3(v0, "v0")
        if self.paths[b] is not path:
            self.paths[b] = path
            self._ds[b] = _lookahead_steps(path.curvature, self.cfg)
        self.goal[b], self.p[b], self.v[b] = goal_, p, v
        self.index[b], self.nearest[b], self.s[b] = path._nearest(p, None)
        ds = float(self._ds[b][self.index[b]])  # lookahead_step(κ of the nearest vertex)
        s = float(self.s[b])
        self.target[b] = goal_ if path.length - s < ds else path._point_at(s + ds)
        self.ready[b], self.stepped[b] = True, False

    def goal_distances(
        self, rows: Sequence[int] | npt.NDArray[np.int64] | slice = slice(None)
    ) -> FloatArray:
        """‖p_0 − goal‖ of the leaders ``rows``, m (the sum of squares in the order x, y, z,
        as ``math.sqrt(diff.dot(diff))`` computes it for one leader)."""
        diff = self.p[rows] - self.goal[rows]
        return np.sqrt(
            (diff[..., 0] * diff[..., 0] + diff[..., 1] * diff[..., 1])
            + diff[..., 2] * diff[..., 2]
        )

    def k_forms(
        self, rows: Sequence[int] | npt.NDArray[np.int64] | slice = slice(None)
    ) -> FloatArray:
        """The formation-centre gains ``k_form0 exp(−γ2/‖p_0 − goal‖)`` of the leaders
        ``rows``, 0 within ``δ_goal``."""
        d = self.goal_distances(rows)
        far = (d > self.cfg.delta_goal) & (d != 0.0)
        safe = np.where(far, d, 1.0)
        return np.where(far, self.cfg.k_form0 * np.exp(-self.cfg.gamma2 / safe), 0.0)

    def step(
        self,
        rows: npt.ArrayLike,
        follower_p: FloatArray,
        offsets: FloatArray,
        flying: BoolArray,
        obs_points: FloatArray,
        obs_vel: FloatArray,
        obs_mask: BoolArray,
        dt: float,
        *,
        groups: list[list[int]] | None = None,
    ) -> None:
        """Advance the leaders ``rows`` (R indices, each reset) by ``dt`` s at once, on
        checked inputs: each as its :meth:`VirtualLeader.step` with ``check=False`` would, to
        the bit (tests/guidance/test_leader.py).

        Args:
            rows: (R,) the leaders to step.
            follower_p: (R, N, 3) follower positions, m.
            offsets: (R, N, 3) their offsets d_i, m.
            flying: (R, N) bool, the followers that count for F_form (none: F_form = 0).
            obs_points: (R, K, 3) the obstacle points each leader senses, m (finite).
            obs_vel: (R, K, 3) their velocities, m/s (finite).
            obs_mask: (R, K) bool, the valid points.
            dt: step, s, finite > 0.
            groups: the positions in ``rows`` of the leaders on one path, if the caller
                keeps them (:meth:`uav_env.core.MissionBatch.groups`).
        """
        r = np.asarray(rows, dtype=np.int64).reshape(-1)
        if groups is None:
            found: dict[int, list[int]] = {}
            for j, b in enumerate(r.tolist()):
                found.setdefault(id(self.paths[b]), []).append(j)
            groups = list(found.values())
        if len(groups) == 1:
            self._step_group(r, follower_p, offsets, flying, obs_points, obs_vel, obs_mask, dt)
            return
        for js in groups:
            self._step_group(r[js], follower_p[js], offsets[js], flying[js], obs_points[js],
                             obs_vel[js], obs_mask[js], dt)  # fmt: skip

    def _step_group(
        self,
        r: npt.NDArray[np.int64],
        follower_p: FloatArray,
        offsets: FloatArray,
        flying: BoolArray,
        obs_points: FloatArray,
        obs_vel: FloatArray,
        obs_mask: BoolArray,
        dt: float,
    ) -> None:
        """:meth:`step` of the leaders ``r`` (G,), which share one path."""
        cfg = self.cfg
        path = self.paths[int(r[0])]
        assert path is not None, "LeaderBatch.step: a leader was not reset"
        p, v, target, goal = self.p[r], self.v[r], self.target[r], self.goal[r]
        f_rep, _ = apf_gradient_force(
            p, obs_points, obs_vel, obs_mask, goal, k2o=cfg.k_rep, k3o=cfg.k3_rep,
            n=cfg.n_rep, r_u=cfg.r_rep, rho_min=self.rho_min, check=False,
        )  # fmt: skip
        k_form = self.k_forms(r)
        att = cfg.k_att * (target - p)
        # the centre of the flying followers as np.mean(axis=0) computes it (sum, then
        # divide); a finished follower adds +0.0, which changes no sum
        if follower_p.shape[1] == 0:  # no follower: no F_form
            form = np.zeros_like(p)
        elif flying.all():
            centre = np.add.reduce(follower_p - offsets, axis=1) / follower_p.shape[1]
            form = k_form[:, None] * (centre - p)
        else:
            count = np.add.reduce(flying, axis=1)
            rel = np.where(flying[..., None], follower_p - offsets, 0.0)
            centre = np.add.reduce(rel, axis=1) / np.maximum(count, 1)[:, None]
            form = np.where((count > 0)[:, None], k_form[:, None] * (centre - p), 0.0)
        u = att + f_rep + form
        p_new, v_new = step_double_integrator(
            p, v, u, dt=dt, gamma=cfg.gamma1, u_max=self.dyn.u_max, v_max=self.dyn.v_max,
            check=False,
        )  # fmt: skip
        w = cfg.search_window
        s_old = self.s[r]
        index, nearest, s_new = path.project_windows(p_new, s_old - w, s_old + w)
        ds = self._ds[int(r[0])][index]
        goal_next = path.length - s_new < ds
        ahead = path.points_at(s_new + ds)
        self.att[r], self.rep[r], self.form[r], self.k_form[r] = att, f_rep, form, k_form
        self.p[r], self.v[r] = p_new, v_new
        self.index[r], self.nearest[r], self.s[r] = index, nearest, s_new
        self.target[r] = np.where(goal_next[:, None], goal, ahead)
        self.stepped[r] = True


class VirtualLeader:
    """The damped virtual leader that the formation follows (docs/model.md §4.1): one row of
    a :class:`LeaderBatch` (its own, or a mission's row of the core's).

    Args:
        path: the global path.
        goal: (3,) mission goal, m.
        cfg: leader gains.
        dyn: ``u_max`` and ``v_max`` (``γ`` and ``Δt`` are not used: γ1 and the step's ``dt``
            are).
        rho_min: obstacle distance clamp of the repulsion, m (default ``controller.rho_min``,
            the one clamp of every APF).
    """

    def __init__(
        self,
        path: GlobalPath,
        goal: npt.ArrayLike,
        cfg: LeaderConfig,
        dyn: DynamicsConfig,
        rho_min: float | None = None,
    ) -> None:
        self._batch = LeaderBatch(1, cfg, dyn, rho_min)
        self._row = 0
        self.path = path
        self.goal = _vec3(goal, "goal")

    @classmethod
    def row_of(
        cls, batch: LeaderBatch, b: int, path: GlobalPath, goal: npt.ArrayLike
    ) -> VirtualLeader:
        """The leader of row ``b`` of ``batch`` (its state is the batch's), on ``path``."""
        leader = cls.__new__(cls)
        leader._batch, leader._row = batch, b
        leader.path, leader.goal = path, _vec3(goal, "goal")
        return leader

    @property
    def cfg(self) -> LeaderConfig:
        """The leader gains."""
        return self._batch.cfg

    @property
    def dyn(self) -> DynamicsConfig:
        """``u_max`` and ``v_max``."""
        return self._batch.dyn

    @property
    def rho_min(self) -> float:
        """The repulsion's obstacle distance clamp, m."""
        return self._batch.rho_min

    # ---------------------------------------------------------------------------- state
    def reset(self, p0: npt.ArrayLike, v0: npt.ArrayLike | None = None) -> None:
        """Place the leader at ``p0`` (m) with velocity ``v0`` (m/s, default 0)."""
        self._batch.reset(self._row, self.path, self.goal, p0, v0)

    @property
    def p(self) -> FloatArray:
        """(3,) position, m."""
        return self._batch.p[self._row].copy()

    @property
    def v(self) -> FloatArray:
        """(3,) velocity, m/s."""
        return self._batch.v[self._row].copy()

    @property
    def local_target(self) -> FloatArray:
        """(3,) current local target ``s_local``, m."""
        return self._batch.target[self._row].copy()

    @property
    def nearest_point(self) -> FloatArray:
        """(3,) path point nearest to the leader, m."""
        return self._batch.nearest[self._row].copy()

    @property
    def arc_position(self) -> float:
        """Arc length of :attr:`nearest_point` along the path, m (progress measure)."""
        return float(self._batch.s[self._row])

    @property
    def last_forces(self) -> dict[str, FloatArray]:
        """The (3,) terms ``att``, ``rep``, ``form`` and the gain ``k_form`` of the last step."""
        batch, b = self._batch, self._row
        if not batch.stepped[b]:
            return {}
        return {
            "att": batch.att[b].copy(),
            "rep": batch.rep[b].copy(),
            "form": batch.form[b].copy(),
            "k_form": np.array(batch.k_form[b]),
        }

    def k_form(self) -> float:
        """Formation-centre gain ``k_form0 exp(−γ2/‖p_0 − goal‖)``, 0 within ``δ_goal``."""
        return float(self._batch.k_forms([self._row])[0])

    def reached_goal(self, tol: float) -> bool:
        """Whether the leader is within ``tol`` m of the goal."""
        return bool(self._batch.goal_distances([self._row])[0] <= tol)

    # ---------------------------------------------------------------------------- step
    def step(
        self,
        follower_p: npt.ArrayLike,
        offsets: npt.ArrayLike,
        obs_points: npt.ArrayLike,
        obs_vel: npt.ArrayLike,
        obs_mask: npt.ArrayLike,
        dt: float,
        *,
        check: bool = True,
    ) -> None:
        """Advance the leader by ``dt`` s.

        Args:
            follower_p: (N, 3) positions of the (alive) followers, m; N = 0 disables F_form.
            offsets: (N, 3) their desired offsets ``d_i`` from the leader, m, world frame.
            obs_points: (K, 3) obstacle points sensed by the leader, m (NaN where masked).
            obs_vel: (K, 3) their velocities, m/s.
            obs_mask: (K,) bool, True where valid.
            dt: step, s.
            check: validate the inputs; ``False`` for finite float64 arrays of the shapes
                above — masked obstacle entries finite too — and a finite ``dt > 0`` (the
                env's step).

        Raises:
            RuntimeError: :meth:`reset` was not called.
            ValueError: bad shapes or values (named).
        """
        if not self._batch.ready[self._row]:
            raise RuntimeError("VirtualLeader.step: call reset() first")
        if check:
            follower_p, offsets, obs_points, obs_vel, obs_mask = self._checked(
                follower_p, offsets, obs_points, obs_vel, obs_mask, dt
            )
        fp = np.asarray(follower_p)
        self._batch.step(
            [self._row], fp[None], np.asarray(offsets)[None], np.ones((1, len(fp)), dtype=bool),
            np.asarray(obs_points)[None], np.asarray(obs_vel)[None], np.asarray(obs_mask)[None],
            dt,
        )  # fmt: skip

    def _checked(
        self,
        follower_p: npt.ArrayLike,
        offsets: npt.ArrayLike,
        obs_points: npt.ArrayLike,
        obs_vel: npt.ArrayLike,
        obs_mask: npt.ArrayLike,
        dt: float,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, BoolArray]:
        """The inputs of :meth:`step` checked (``ValueError`` naming them); non-finite
        obstacle entries become masked, finite ones."""
        fp = np.asarray(follower_p, dtype=np.float64)
        d = np.asarray(offsets, dtype=np.float64)
        fp = fp.reshape(0, 3) if fp.size == 0 else fp
        d = d.reshape(0, 3) if d.size == 0 else d
        if fp.ndim != 2 or fp.shape[1] != 3:
            raise ValueError(f"follower_p: expected shape (N, 3), got {fp.shape}")
        if d.shape != fp.shape:
            raise ValueError(f"offsets: expected shape {fp.shape}, got {d.shape}")
        if not (np.all(np.isfinite(fp)) and np.all(np.isfinite(d))):
            raise ValueError("follower_p/offsets: contain NaN or inf")
        pts = np.asarray(obs_points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"obs_points: expected shape (K, 3), got {pts.shape}")
        _, pts3, vel3, mask2, _ = check_obstacle_slots(
            self._batch.p[self._row][None, :],
            pts[None],
            np.asarray(obs_vel, dtype=np.float64)[None],
            np.asarray(obs_mask)[None],
            self.goal,
        )
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt: must be a finite number > 0, got {dt!r}")
        # points or velocities that are not finite do not act (as masked ones)
        valid = (
            mask2[0] & np.all(np.isfinite(pts3[0]), axis=1) & np.all(np.isfinite(vel3[0]), axis=1)
        )
        pts_ok = np.where(valid[:, None], pts3[0], 0.0)
        vel_ok = np.where(valid[:, None], vel3[0], 0.0)
        return fp, d, pts_ok, vel_ok, valid


def stack_rows(arrays: list[FloatArray]) -> FloatArray:
    """``np.stack(arrays)``, as a view of the one array when there is one (a batch of one
    mission is the parallel env's every step)."""
    return arrays[0][None] if len(arrays) == 1 else np.stack(arrays)


__all__ = ["GlobalPath", "LeaderBatch", "VirtualLeader", "lookahead_step", "stack_rows"]
