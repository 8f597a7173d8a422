"""Batch Informed Trees (BIT*, Gammell, Srinivasa & Barfoot, ICRA 2015), the project's own copy.

The comparison planner of paper Table 1: batches of ``N_b = 150`` samples up to
``N_s = 7000`` in total, connection radius from ``η_BIT = 1.3`` clamped to
``[r_min, r_max] = [2, 20]`` m. OMPL's ``BITstar`` (:mod:`uav_env.planning.ompl_adapter`) is
the reference implementation; this one follows the ICRA 2015 pseudo-code step by step so the
paper can be read beside it:

- :meth:`_Search.prune` — drop samples and vertices that cannot beat ``c_best``
  (``f̂(x) = ‖x − x_start‖ + ‖x − x_goal‖``), recycle disconnected vertices as samples;
- :meth:`_Search.sample_batch` — ``N_b`` collision-free samples, uniform in the map box
  until a solution exists, then uniform in the informed prolate spheroid ∩ box;
- :meth:`_Search.connection_radius` —
  ``r(q) = 2η (1 + 1/d)^{1/d} (λ(X̂)/ζ_d)^{1/d} (log q / q)^{1/d}``;
- :meth:`_Search.expand_vertex` — queue edges to nearby samples (and, for vertices new in
  this batch, to nearby vertices) ordered by ``g_T(v) + ĉ(v, x) + ĥ(x)``; a vertex that
  existed before the batch is connected only to the samples new in this batch (its edges to
  older samples were queued in earlier batches with a larger radius — Gammell et al.,
  IJRR 2020);
- the main loop — pop the best edge, check it lazily with ``world.segments_free`` (results
  cached per state pair), add or rewire, propagate the new costs to the descendants.

Deviations, documented: the goal is the exact goal state (``goal_tolerance`` is not needed
because the goal is a sample); queue keys are not decreased when a vertex is rewired
(entries are re-evaluated with the current costs when popped), so the ordering is
approximate after a rewiring, as in a binary heap without decrease-key; one *iteration* of
:class:`~uav_env.planning.base.Budget` is one sample, the paper's alignment of ``N_s`` with
``N_max``.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from uav_env.config import BITStarConfig, PlannerConfig, override
from uav_env.planning.base import Budget, Planner, PlanningProblem, PlanResult

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

SAMPLE, VERTEX, DELETED = 0, 1, 2  # state status codes
START, GOAL = 0, 1  # indices of the start and goal states
PRUNE_TOL = 1e-9  # relative tolerance of the vertex pruning test f̂(v) > c_best
SNAPSHOT_FRACTIONS = (1 / 3, 2 / 3, 1.0)  # tree snapshots for growth pictures (paper Fig. 15)


class _Search:
    """The state of one BIT* search (one :meth:`BITStar.solve` call)."""

    def __init__(
        self,
        problem: PlanningProblem,
        cfg: BITStarConfig,
        rng: np.random.Generator,
        capacity: int,
    ) -> None:
        self.problem = problem
        self.cfg = cfg
        self.rng = rng
        self.lo = np.asarray(problem.bounds_min, dtype=np.float64)
        self.hi = np.asarray(problem.bounds_max, dtype=np.float64)
        self.start = np.asarray(problem.start, dtype=np.float64)
        self.goal = np.asarray(problem.goal, dtype=np.float64)
        self.c_min = float(np.linalg.norm(self.goal - self.start))
        cap = capacity + 2
        self.x = np.zeros((cap, 3))
        self.status = np.full(cap, DELETED, dtype=np.int8)
        self.parent = np.full(cap, -1, dtype=np.int64)
        self.g = np.full(cap, np.inf)  # cost-to-come through the tree, m
        self.h = np.zeros(cap)  # ĥ: straight-line cost-to-go, m
        self.gh = np.zeros(cap)  # ĝ: straight-line cost-to-come, m
        self.old = np.zeros(cap, dtype=bool)  # vertex existed when the batch started
        self.born = np.zeros(cap, dtype=np.int64)  # batch in which a state became a sample
        self.batch = 0
        self.started = False
        self.in_qv = np.zeros(cap, dtype=bool)
        self.children: dict[int, set[int]] = {}
        self.n = 0
        self._add_states(np.stack([self.start, self.goal]))
        self.status[START] = VERTEX
        self.g[START] = 0.0
        self.edge_cache: dict[tuple[int, int], bool] = {}
        self.collision_checks = 0
        self.qv: list[tuple[float, int]] = []
        self.qe: list[tuple[float, int, int, float]] = []  # (key, v, x, ĉ(v, x))
        self.radius = cfg.r_max
        self.kdtree: cKDTree | None = None
        self.kd_index = np.zeros(0, dtype=np.int64)
        self.pruned_c_best = math.inf

    # ---------------------------------------------------------------------------- states

    def _add_states(self, pts: FloatArray) -> None:
        k = len(pts)
        sl = slice(self.n, self.n + k)
        self.x[sl] = pts
        self.status[sl] = SAMPLE
        self.gh[sl] = np.linalg.norm(pts - self.start, axis=1)
        self.h[sl] = np.linalg.norm(pts - self.goal, axis=1)
        self.born[sl] = self.batch
        self.n += k

    @property
    def c_best(self) -> float:
        """Cost of the best solution so far, m (``inf`` before the first)."""
        return float(self.g[GOAL])

    def count(self, status: int) -> int:
        """Number of live states with ``status``."""
        return int(np.count_nonzero(self.status[: self.n] == status))

    # --------------------------------------------------------------------------- sampling

    def informed_measure(self, c_best: float) -> float:
        """Lebesgue measure of the informed set (box ∩ prolate spheroid bound), m³."""
        box = float(np.prod(self.hi - self.lo))
        if not math.isfinite(c_best):
            return box
        a = 0.5 * c_best
        b = 0.5 * math.sqrt(max(c_best**2 - self.c_min**2, 0.0))
        return min(box, 4.0 / 3.0 * math.pi * a * b * b)

    def _rotation_to_world(self) -> FloatArray:
        """(3, 3) rotation taking the unit x axis to the start → goal direction."""
        a1 = (self.goal - self.start) / self.c_min
        u, _, vt = np.linalg.svd(np.outer(a1, np.array([1.0, 0.0, 0.0])))
        d = np.array([1.0, 1.0, np.linalg.det(u) * np.linalg.det(vt)])
        return np.asarray(u @ np.diag(d) @ vt)

    def _draw(self, k: int, c_best: float) -> FloatArray:
        """(k', 3) candidates in the informed set ∩ box (before collision checks)."""
        box = float(np.prod(self.hi - self.lo))
        if not math.isfinite(c_best) or self.c_min <= 0.0 or self.informed_measure(c_best) >= box:
            pts = self.rng.uniform(self.lo, self.hi, size=(k, 3))
            if math.isfinite(c_best):  # box sampling with rejection on the informed set
                f = np.linalg.norm(pts - self.start, axis=1) + np.linalg.norm(
                    pts - self.goal, axis=1
                )
                pts = pts[f <= c_best]
            return pts
        a = 0.5 * c_best
        b = 0.5 * math.sqrt(max(c_best**2 - self.c_min**2, 0.0))
        ball = self.rng.normal(size=(k, 3))
        ball /= np.linalg.norm(ball, axis=1, keepdims=True)
        ball *= self.rng.uniform(size=(k, 1)) ** (1.0 / 3.0)
        pts = ball * np.array([a, b, b]) @ self._rotation_to_world().T
        pts += 0.5 * (self.start + self.goal)
        inside = np.all((pts >= self.lo) & (pts <= self.hi), axis=1)
        return np.asarray(pts[inside])

    def sample_batch(self, m: int) -> FloatArray:
        """Up to ``m`` collision-free samples (fewer only after the rejection-round cap)."""
        out: list[FloatArray] = []
        have = 0
        c_best = self.c_best
        for _ in range(self.cfg.max_rejection_rounds):
            if have >= m:
                break
            cand = self._draw(max(1, math.ceil((m - have) * self.cfg.oversample)), c_best)
            if len(cand) == 0:
                continue
            cand = cand[self.problem.world.is_free(cand, self.problem.margin)]
            out.append(cand[: m - have])
            have += len(out[-1])
        return np.concatenate(out) if out else np.zeros((0, 3))

    def connection_radius(self) -> float:
        """BIT*'s radius for the current number of states, clamped to [r_min, r_max], m."""
        q = self.count(SAMPLE) + self.count(VERTEX)
        if q < 2:
            return self.cfg.r_max
        d = 3.0
        zeta = 4.0 / 3.0 * math.pi
        lam = self.informed_measure(self.c_best)
        r = (
            2.0
            * self.cfg.eta
            * (1.0 + 1.0 / d) ** (1.0 / d)
            * (lam / zeta) ** (1.0 / d)
            * (math.log(q) / q) ** (1.0 / d)
        )
        return float(np.clip(r, self.cfg.r_min, self.cfg.r_max))

    # ---------------------------------------------------------------------------- pruning

    def prune(self) -> None:
        """Drop states with ``f̂ ≥ c_best``; recycle disconnected good vertices as samples."""
        c_best = self.c_best
        if not c_best < self.pruned_c_best:
            return
        self.pruned_c_best = c_best
        n = self.n
        f = self.gh[:n] + self.h[:n]
        st = self.status[:n]
        bad_sample = (st == SAMPLE) & (f >= c_best)
        # vertices on the best path have f̂ ≤ c_best exactly; the tolerance keeps rounding
        # from cutting the solution's own branch
        bad_vertex = (st == VERTEX) & (f > c_best + PRUNE_TOL * max(1.0, c_best))
        bad_vertex[GOAL] = bad_vertex[START] = False
        st[bad_sample] = DELETED
        st[bad_vertex] = DELETED
        # a vertex stays connected iff every ancestor is still a vertex
        connected = st == VERTEX
        parent = self.parent[:n]
        while True:
            has_parent = parent >= 0
            lost = connected & has_parent & ~connected[np.where(has_parent, parent, 0)]
            if not lost.any():
                break
            connected &= ~lost
        orphan = (st == VERTEX) & ~connected
        orphan[START] = False
        for idx in np.flatnonzero(bad_vertex | orphan):
            self._detach(int(idx))
            self.children.pop(int(idx), None)
        st[orphan] = SAMPLE
        self.born[:n][orphan] = self.batch
        self.g[:n][orphan | bad_vertex] = np.inf
        self.edge_cache = {
            k: v for k, v in self.edge_cache.items() if st[k[0]] != DELETED and st[k[1]] != DELETED
        }

    def _detach(self, idx: int) -> None:
        p = int(self.parent[idx])
        if p >= 0:
            self.children.get(p, set()).discard(idx)
        self.parent[idx] = -1

    # ----------------------------------------------------------------------------- batches

    def new_batch(self, m: int) -> int:
        """Prune, add ``m`` samples, refill the vertex queue; returns samples added."""
        if self.started:
            self.batch += 1
        self.started = True
        self.prune()
        pts = self.sample_batch(m)
        if len(pts) > self.x.shape[0] - self.n:
            pts = pts[: self.x.shape[0] - self.n]
        self._add_states(pts)
        n = self.n
        live = self.status[:n] != DELETED
        self.kd_index = np.flatnonzero(live)
        self.kdtree = cKDTree(self.x[self.kd_index])
        vertices = np.flatnonzero(self.status[:n] == VERTEX)
        self.old[:n] = False
        self.old[vertices] = True
        self.in_qv[:n] = False
        self.in_qv[vertices] = True
        keys = self.g[vertices] + self.h[vertices]
        self.qv = list(zip(keys.tolist(), vertices.tolist(), strict=True))
        heapq.heapify(self.qv)
        self.qe = []
        self.radius = self.connection_radius()
        return len(pts)

    def best_qv(self) -> float:
        """Smallest current key ``g_T(v) + ĥ(v)`` of the vertex queue (lazy), m."""
        while self.qv:
            _, v = self.qv[0]
            if self.in_qv[v] and self.status[v] == VERTEX:
                return float(self.g[v] + self.h[v])
            heapq.heappop(self.qv)
        return math.inf

    def best_qe(self) -> float:
        """Smallest stored key of the edge queue, m."""
        return self.qe[0][0] if self.qe else math.inf

    def expand_vertex(self) -> None:
        """Pop the best vertex and queue its promising outgoing edges."""
        _, v = heapq.heappop(self.qv)
        self.in_qv[v] = False
        assert self.kdtree is not None
        near = np.asarray(self.kdtree.query_ball_point(self.x[v], self.radius), dtype=np.int64)
        if len(near) == 0:
            return
        near = self.kd_index[near]
        near = near[near != v]
        c_best = self.c_best
        st = self.status[near]
        dist = np.linalg.norm(self.x[near] - self.x[v], axis=1)
        samples = st == SAMPLE
        if self.old[v]:  # its edges to older samples were queued in earlier batches
            samples &= self.born[near] == self.batch
        promising = self.gh[v] + dist + self.h[near] < c_best
        mask = samples & promising
        if not self.old[v]:
            g_near = self.g[near]
            not_edge = (self.parent[near] != v) & (near != self.parent[v])
            mask |= (st == VERTEX) & promising & not_edge & (self.g[v] + dist < g_near)
        d = dist[mask]
        keys = self.g[v] + d + self.h[near[mask]]
        for key, x, c in zip(keys.tolist(), near[mask].tolist(), d.tolist(), strict=True):
            heapq.heappush(self.qe, (key, v, x, c))

    def edge_free(self, v: int, x: int) -> bool:
        """Lazy, cached collision check of the edge v — x.

        On a cache miss the edge is checked in one ``segments_free`` call together with up to
        ``check_batch − 1`` still-promising, unchecked edges from the top of the edge queue
        (the ones most likely to be processed next); all results are cached.
        """
        key = (v, x) if v < x else (x, v)
        hit = self.edge_cache.get(key)
        if hit is not None:
            return hit
        pairs = [key]
        if self.cfg.check_batch > 1:
            c_best = self.c_best
            for _, a, b, c in self.qe[: 4 * self.cfg.check_batch]:
                if len(pairs) >= self.cfg.check_batch:
                    break
                k = (a, b) if a < b else (b, a)
                if (
                    k in self.edge_cache
                    or k in pairs
                    or self.status[a] != VERTEX
                    or self.status[b] == DELETED
                    or not self.g[a] + c + self.h[b] < c_best
                    or not self.g[a] + c < self.g[b]
                ):
                    continue
                pairs.append(k)
        idx = np.asarray(pairs, dtype=np.int64)
        free = self.problem.world.segments_free(
            self.x[idx[:, 0]], self.x[idx[:, 1]], self.problem.margin
        )
        for k, ok in zip(pairs, np.asarray(free, dtype=bool).tolist(), strict=True):
            self.edge_cache[k] = ok
        self.collision_checks += len(pairs)
        return bool(free[0])

    def process_best_edge(self) -> bool:
        """Pop and process the best edge; returns False when the batch is exhausted."""
        _, v, x, c_hat = heapq.heappop(self.qe)
        if self.status[v] != VERTEX or self.status[x] == DELETED:
            return True
        c_best = self.c_best
        if not self.g[v] + c_hat + self.h[x] < c_best:
            self.qe = []
            self.qv = []
            return False
        if not (self.gh[v] + c_hat + self.h[x] < c_best and self.g[v] + c_hat < self.g[x]):
            return True
        if not self.edge_free(v, x):
            return True
        new_g = float(self.g[v] + c_hat)
        if self.status[x] == VERTEX:
            if self._is_ancestor(x, v):  # never make a cycle
                return True
            self._detach(x)
        else:
            self.status[x] = VERTEX
            self.old[x] = False
            self.in_qv[x] = True
            heapq.heappush(self.qv, (new_g + float(self.h[x]), x))
        self.parent[x] = v
        self.children.setdefault(v, set()).add(x)
        self._set_cost(x, new_g)
        return True

    def _is_ancestor(self, a: int, b: int) -> bool:
        """Whether ``a`` is ``b`` or one of its ancestors."""
        while b >= 0:
            if b == a:
                return True
            b = int(self.parent[b])
        return False

    def _set_cost(self, x: int, g: float) -> None:
        """Set ``g_T(x)`` and propagate the change to all descendants."""
        self.g[x] = g
        stack = list(self.children.get(x, ()))
        while stack:
            c = stack.pop()
            p = int(self.parent[c])
            self.g[c] = self.g[p] + float(np.linalg.norm(self.x[c] - self.x[p]))
            stack.extend(self.children.get(c, ()))

    def run_batch(self, deadline: float, on_solution: Callable[[], None]) -> bool:
        """Process the current batch until its queues are exhausted.

        Args:
            deadline: ``time.perf_counter()`` value at which to stop, s.
            on_solution: called with no argument whenever ``c_best`` improves.

        Returns:
            True when the deadline stopped the batch.
        """
        steps = 0
        best = self.c_best
        while True:
            steps += 1
            if steps % 64 == 0 and time.perf_counter() >= deadline:
                return True
            while self.qv and self.best_qv() <= self.best_qe():
                self.expand_vertex()
            if not self.qe or not self.process_best_edge():
                return False
            if self.c_best < best:
                best = self.c_best
                on_solution()

    # ----------------------------------------------------------------------------- output

    def tree(self) -> tuple[FloatArray, IntArray]:
        """Compact (M, 3) vertex positions and (M,) parent indices (−1 for the root)."""
        idx = np.flatnonzero(self.status[: self.n] == VERTEX)
        remap = np.full(self.n, -1, dtype=np.int64)
        remap[idx] = np.arange(len(idx))
        par = self.parent[idx]
        return self.x[idx].copy(), np.where(par >= 0, remap[np.maximum(par, 0)], -1)

    def solution_path(self) -> FloatArray:
        """(K, 3) start → goal path through the tree (empty if unsolved), m."""
        if not math.isfinite(self.c_best):
            return np.zeros((0, 3))
        chain = [GOAL]
        while chain[-1] != START:
            chain.append(int(self.parent[chain[-1]]))
        return self.x[chain[::-1]].copy()


class BITStar(Planner):
    """Batch Informed Trees (BIT*) over a :class:`~uav_env.sim.world.World`.

    Args:
        config: the common planner parameters, kept for the registry's uniform signature and
            not read: the problem carries the margin, and the sample cap is
            ``min(budget.iterations, n_samples)``.
        **options: :class:`BITStarConfig` field overrides (e.g. ``batch_size=100``), or
            ``bit=BITStarConfig(...)``.

    Raises:
        ValueError: unknown option or out-of-range value (the message names the key).
    """

    name = "bit_star"

    def __init__(self, config: PlannerConfig, **options: Any) -> None:
        base = options.pop("bit", BITStarConfig())
        if not isinstance(base, BITStarConfig):
            raise ValueError(f"bit_star.bit: expected a BITStarConfig, got {type(base).__name__}")
        self.config = config
        self.bit = override(base, options, where="bit_star.")

    def _solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator
    ) -> PlanResult:
        cfg = self.bit
        t0 = time.perf_counter()
        n_total = (
            cfg.n_samples if budget.iterations is None else min(budget.iterations, cfg.n_samples)
        )
        deadline = math.inf if budget.seconds is None else t0 + budget.seconds
        search = _Search(problem, cfg, rng, capacity=n_total)
        trace = np.full(n_total, np.inf)
        snap_at = sorted({max(1, math.ceil(f * n_total)) for f in SNAPSHOT_FRACTIONS})
        snapshots: dict[int, tuple[FloatArray, IntArray]] = {}
        t_first = math.nan
        used = 0
        batches = 0
        out_of_time = False

        def on_solution() -> None:
            nonlocal t_first
            if math.isnan(t_first):
                t_first = time.perf_counter() - t0

        for batch_end in _batch_ends(n_total, cfg.batch_size):
            if time.perf_counter() >= deadline:
                out_of_time = True
                break
            search.new_batch(batch_end - used)
            batches += 1
            out_of_time = search.run_batch(deadline, on_solution)
            trace[used:batch_end] = search.c_best
            used = batch_end
            for k in snap_at:
                if k <= used and k not in snapshots:
                    snapshots[k] = search.tree()
            if out_of_time:
                break
        nodes, parents = search.tree()
        path = search.solution_path()
        solved = len(path) > 0
        settings: dict[str, object] = {
            **asdict(cfg),
            "sample_cap": n_total,
            "stop": "time" if out_of_time else "samples",
            "batches": batches,
            "final_radius": search.radius,
            "collision_checks": search.collision_checks,
            "margin": problem.margin,
        }
        return PlanResult(
            planner=self.name,
            solved=solved,
            path=path,
            cost=search.c_best,
            iterations=used,
            num_nodes=len(nodes),
            time_first_solution=t_first,
            total_time=time.perf_counter() - t0,
            tree_nodes=nodes,
            tree_parents=parents,
            best_cost_trace=trace[:used],
            raw_path=path.copy(),
            settings=settings,
            tree_snapshots=snapshots,
        )


def _batch_ends(total: int, batch: int) -> Iterator[int]:
    """Cumulative sample counts at the end of each batch: batch, 2·batch, ..., total.

    A zero total still gives one (empty) batch, in which only start → goal is tried.
    """
    if total == 0:
        yield 0
        return
    end = 0
    while end < total:
        end = min(end + batch, total)
        yield end


__all__ = ["BITStar"]
