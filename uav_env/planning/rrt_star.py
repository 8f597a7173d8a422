"""RRT* (Karaman & Frazzoli 2011): the core every planner of the family is built on.

The methods follow the algorithm's steps, as in PythonRobotics' ``RRTStar``, so the code reads
beside the paper (docs/model.md §2.2, module A)::

    for k in 1..N_max:
        q_rand  = sample()
        i_near  = nearest(q_rand)
        q_new   = steer(i_near, q_rand)            # step δ = step_size(i_near)
        if not admit(q_new): continue              # module D rejects inefficient nodes
        if edge i_near → q_new collides:           # extension_free, before any other edge
            q_new = retry_steer(i_near, q_rand)    # once more, if the planner has a retry
        near    = near_nodes(q_new)                # live nodes within radius()
        parent  = choose_parent(q_new, i_near, near)   # cheapest free parent (else i_near)
        if not admit_connected(q_new, cost): continue  # module D's cost rule (an option)
        i_new   = add node; rewire(i_new, near)    # propagate_cost_to_leaves on every rewire
        connect_goal(i_new); update_best()         # a node within ε_goal with a free edge;
                                                   # a node within r_goal: goal extension
    path = post_process(extract_path())            # module E; then re-checked collision-free

Subclasses (DASRRT*, Informed RRT*, RRT*-APF, RRT*-PRIME) override the hooks ``prepare``,
``sample``, ``step_size``, ``steer``, ``extension_free``, ``retry_steer``, ``admit``,
``admit_connected``, ``radius``, ``cost_bound``, ``on_best_improved``, ``select_goal_link``
and ``post_process``.

Goal connection (``PlannerConfig.goal_connect_radius`` and ``goal_bias``): the paper's rule
links a node within ``ε_goal`` of the goal by a free edge. On its own this leaves runs whose
tree ends 3–6 m short of the goal with a free line to it. **[reconstruction]** A new node
within ``goal_connect_radius`` (default the paper's r_rewire, 10 m) of the goal whose straight
segment to the goal is free and would lower the best cost also gets a *goal extension*: the
segment is inserted as a chain of tree nodes at most ``min(δ_max, ε_goal)`` apart (each one an
ordinary RRT* insertion: cheapest parent among the near nodes, then rewire), so that the last
one is within ε_goal and links to the goal by the paper's rule. This is RRT-Connect's CONNECT
step toward the goal (Kuffner & LaValle 2000), the same as steering toward the goal
repeatedly; it applies to the whole family.
``goal_connect_radius = 0`` restores the paper's rule alone.

Performance: nodes live in :class:`uav_env.planning.tree.Tree` (numpy arrays, vectorised
distances); candidate parents are tried in cost order in small batches through
:meth:`World.segments_free`; only neighbours whose cost would drop are rewire-checked (one
batched call); cost changes go down the subtree through child lists.

Conventions: the problem's ``goal_tolerance`` (ε_goal) and ``margin`` (δ_safe) are used — the
config's ``eps_goal`` / ``delta_safe`` are the values callers build the problem with
(:meth:`PlanningProblem.from_world`). The :class:`Budget` bounds the run; ``config.n_max`` is
the default callers put in it. Plain RRT* ignores the ``module_*`` switches (see
:class:`uav_env.planning.dasrrt.DASRRTStar`). A planner instance holds the state of the solve in
progress, so one instance must not run two solves at once.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np
import numpy.typing as npt

from uav_env.config import PlannerConfig
from uav_env.planning.base import Budget, Planner, PlanningProblem, PlanResult
from uav_env.planning.metrics import path_length
from uav_env.planning.sampling import sample_box
from uav_env.planning.tree import Tree

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: candidate parents checked per batched ``segments_free`` call in :meth:`choose_parent`.
PARENT_BATCH = 8
#: cost decrease below which a rewire is not worth doing, m.
COST_EPS = 1e-9
#: fractions of the iteration budget at which tree snapshots are taken.
SNAPSHOT_FRACTIONS = (1 / 3, 2 / 3, 1.0)


class RRTStar(Planner):
    """Baseline RRT* (DASRRT* module A alone).

    Args:
        config: the common parameters (δ_max, r_rewire, …; docs/model.md §2.1).
        snapshots: record tree snapshots at 1/3, 2/3 and 3/3 of the iteration budget (for
            growth pictures).
        **unknown: rejected: any other keyword raises ``ValueError`` naming it.
    """

    name = "rrt_star"

    def __init__(
        self,
        config: PlannerConfig | None = None,
        *,
        snapshots: bool = True,
        **unknown: Any,
    ) -> None:
        if unknown:
            fields = {f.name for f in dataclasses.fields(PlannerConfig)}
            hint = (
                " (parameters of the RRT* family are PlannerConfig fields: the planner: group)"
                if fields & set(unknown)
                else ""
            )
            raise ValueError(f"{self.name}: unknown option(s): {', '.join(sorted(unknown))}{hint}")
        if not isinstance(snapshots, bool):
            raise ValueError(f"{self.name}: snapshots: expected a boolean, got {snapshots!r}")
        self.config = config if config is not None else PlannerConfig()
        self.snapshots = snapshots

    # ========================================================================================
    # public entry
    # ========================================================================================

    def settings(self) -> dict[str, Any]:
        """The settings of this planner (config fields plus variant parameters)."""
        return {"planner": self.name, **dataclasses.asdict(self.config)}

    def _solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator
    ) -> PlanResult:
        t0 = time.perf_counter()
        self._begin(problem, rng)
        n_iter = budget.iterations if budget.iterations is not None else -1
        deadline = t0 + budget.seconds if budget.seconds is not None else math.inf
        snap_at: set[int] = set()
        if self.snapshots and n_iter > 0:
            snap_at = {max(1, round(f * n_iter)) for f in SNAPSHOT_FRACTIONS}
        trace: list[float] = []
        snapshots: dict[int, tuple[FloatArray, IntArray]] = {}
        t_first = math.nan if not math.isfinite(self.c_best) else 0.0
        it = 0
        while it != n_iter and time.perf_counter() < deadline:
            self.iterate()
            it += 1
            trace.append(self.c_best)
            if math.isnan(t_first) and math.isfinite(self.c_best):
                t_first = time.perf_counter() - t0
            if it in snap_at:
                snapshots[it] = self.tree.live_view()
        raw = self.extract_path()
        path, solved = raw, False
        if raw.shape[0] >= 2:
            path = self.post_process(raw)
            solved = self.path_free(path)  # independent re-check of the final path
            if not solved and path is not raw:
                path = raw
                solved = self.path_free(raw)
        if not solved:
            path = np.zeros((0, 3))
            t_first = math.nan
        nodes, parents = self.tree.live_view()
        settings = self.settings()
        settings.update(margin=self.margin, goal_tolerance=self.eps_goal)
        return PlanResult(
            planner=self.name,
            solved=solved,
            path=path,
            cost=path_length(path) if solved else math.inf,
            iterations=it,
            num_nodes=self.tree.num_live,
            time_first_solution=t_first,
            total_time=time.perf_counter() - t0,
            tree_nodes=nodes,
            tree_parents=parents,
            best_cost_trace=np.asarray(trace, dtype=np.float64),
            raw_path=raw if solved else np.zeros((0, 3)),
            settings=settings,
            tree_snapshots=snapshots,
        )

    # ========================================================================================
    # state
    # ========================================================================================

    def _begin(self, problem: PlanningProblem, rng: np.random.Generator) -> None:
        """Reset the search state for a new solve."""
        self.problem = problem
        self.world = problem.world
        self.rng = rng
        self.lo = np.asarray(problem.bounds_min, dtype=np.float64)
        self.hi = np.asarray(problem.bounds_max, dtype=np.float64)
        self.start = np.asarray(problem.start, dtype=np.float64)
        self.goal = np.asarray(problem.goal, dtype=np.float64)
        self.margin = float(problem.margin)
        self.eps_goal = float(problem.goal_tolerance)
        self.c_min = float(np.linalg.norm(self.goal - self.start))
        self.tree = Tree(self.start, capacity=1024)
        self.c_best = math.inf
        self._goal_nodes: list[int] = []
        self._goal_edges: list[float] = []
        self._goal_idx = np.zeros(0, dtype=np.int64)  # array copies of the two lists
        self._goal_len = np.zeros(0)
        self.prepare()
        self.connect_goal(0)
        self.update_best()

    def prepare(self) -> None:
        """Per-solve set-up of a subclass's own state, once the problem is in place.

        Runs before the start is linked to the goal: a goal within ``goal_connect_radius`` is
        already extended to here, through the subclass's hooks.
        """

    # ========================================================================================
    # one iteration
    # ========================================================================================

    def iterate(self) -> None:
        """One sample → extend → rewire step."""
        q_rand = self.sample()
        tree = self.tree
        i_near = tree.nearest(q_rand)
        q_new = self.steer(i_near, q_rand)
        if q_new is None or not self.admit(q_new):
            return
        # The edge from the nearest node first: in cluttered scenes most extensions fail
        # here, and then neither the near search nor any other edge is worth doing.
        q_near = tree.position(i_near)
        if not self.extension_free(q_near, q_new):
            q_new = self.retry_steer(i_near, q_rand)
            if q_new is None or not self.admit(q_new) or not self.edge_free(q_near, q_new):
                return
        near_idx, near_d = tree.near(q_new, self.radius())
        parent, cost = self.choose_parent(q_new, i_near, near_idx, near_d)
        if not self.admit_connected(q_new, cost):
            return
        i_new = tree.add(q_new, parent, cost)
        self.rewire(i_new, near_idx, near_d)
        self.connect_goal(i_new)
        self.update_best()

    # ---------------------------------------------------------------------------- hooks

    def sample(self) -> FloatArray:
        """(3,) random sample, m: uniform in the map box (goal-biased, :meth:`goal_sample`)."""
        if self.goal_sample():
            return self.goal.copy()
        return sample_box(self.rng, self.lo, self.hi)

    def goal_sample(self) -> bool:
        """Whether this iteration samples the goal: w.p. ``goal_bias`` until a solution exists.

        Draws one number from the generator only while no solution exists and
        ``goal_bias > 0``.
        """
        if math.isfinite(self.c_best) or self.config.goal_bias <= 0.0:
            return False
        return bool(self.rng.random() < self.config.goal_bias)

    def step_size(self, i_near: int) -> float:
        """Extension step from node ``i_near``, m: the fixed δ_max."""
        return self.config.delta_max

    def steer(self, i_near: int, q_rand: FloatArray) -> FloatArray | None:
        """(3,) point at most :meth:`step_size` from node ``i_near`` toward ``q_rand``.

        Returns ``None`` when ``q_rand`` coincides with the node (nothing to add).
        """
        q_near = self.tree.position(i_near)
        d = q_rand - q_near
        dist = math.sqrt(float(d @ d))
        if dist == 0.0:
            return None
        step = self.step_size(i_near)
        if dist <= step:
            return np.asarray(q_rand, dtype=np.float64).copy()
        return np.asarray(q_near + d * (step / dist))

    def retry_steer(self, i_near: int, q_rand: FloatArray) -> FloatArray | None:
        """A second, different ``q_new`` after the edge to :meth:`steer`'s point collided.

        ``None`` (no retry) for plain RRT*; DASRRT* module C uses it in its ``"graze"`` and
        ``"fallback"`` modes.
        """
        return None

    def admit(self, q_new: FloatArray) -> bool:
        """Whether a new node at ``q_new`` may join the tree (always, for plain RRT*)."""
        return True

    def admit_connected(self, q_new: FloatArray, cost: float) -> bool:
        """Whether ``q_new`` joins the tree once its parent gives it ``cost`` (cost-to-come,
        m): always, for plain RRT*."""
        return True

    def radius(self) -> float:
        """Near-neighbour / rewire radius, m: the fixed r_rewire."""
        return self.config.r_rewire

    def cost_bound(self) -> float:
        """Bound on useful path costs, m: an edge is not checked in :meth:`choose_parent` or
        :meth:`rewire` when the cost-to-come it gives plus the straight distance on to the
        goal reaches it. ``inf`` (every edge is checked) for plain RRT*; DASRRT* module D
        returns ``c_best``."""
        return math.inf

    def on_best_improved(self, c_best: float) -> None:
        """Called whenever the best cost drops (to ``c_best``, m). No-op here."""

    def select_goal_link(self, costs: FloatArray) -> int:
        """Which goal link gives the path: the cheapest. ``costs`` (L,) total costs, m."""
        return int(np.argmin(costs))

    def post_process(self, path: FloatArray) -> FloatArray:
        """Post-process the (K, 3) tree path (identity for plain RRT*)."""
        return path

    # ---------------------------------------------------------------------------- steps

    def edge_free(self, a: FloatArray, b: FloatArray) -> bool:
        """Whether the single segment ``a → b`` ((3,) each) is free (margin included)."""
        return self.world.segment_free(a, b, self.margin)

    def extension_free(self, q_near: FloatArray, q_new: FloatArray) -> bool:
        """Whether the extension edge ``q_near → q_new`` is free: :meth:`edge_free`.

        A hook, so that a planner whose :meth:`retry_steer` needs more than a yes or no
        (DASRRT*'s ``"graze"`` mode: is ``q_new`` itself clear?) gets it from the same check.
        """
        return self.edge_free(q_near, q_new)

    def edges_free(self, a: FloatArray, b: FloatArray) -> npt.NDArray[np.bool_]:
        """(M,) whether each segment ``a[i] → b[i]`` ((M, 3), broadcastable) is free."""
        a2 = a if a.ndim == 2 else a[None, :]
        b2 = b if b.ndim == 2 else b[None, :]
        if a2.shape[0] != b2.shape[0]:
            m = max(a2.shape[0], b2.shape[0])
            if a2.shape[0] == 1:
                a2 = np.repeat(a2, m, axis=0)
            else:
                b2 = np.repeat(b2, m, axis=0)
        return self.world.segments_free(a2, b2, self.margin)

    def choose_parent(
        self, q_new: FloatArray, i_near: int, near_idx: IntArray, near_d: FloatArray
    ) -> tuple[int, float]:
        """Cheapest collision-free parent of ``q_new`` among the near nodes.

        The caller has checked that the edge from the nearest node ``i_near`` is free (the
        extension exists only then, as in RRT*), so ``i_near`` is the fallback parent.
        Candidates cheaper than going through it are tried in increasing cost-to-come order
        until one is free: the cheapest alone, then :data:`PARENT_BATCH` per batched call.

        Args:
            q_new: (3,) new node position, m.
            i_near: the nearest node, its edge to ``q_new`` known free.
            near_idx: (k,) live nodes within :meth:`radius` of ``q_new``.
            near_d: (k,) their distances to ``q_new``, m.

        Returns:
            (parent index, cost-to-come of ``q_new``).
        """
        tree = self.tree
        q_near = tree.position(i_near)
        d_near = math.dist(q_new, q_near)
        c_near = float(tree.cost[i_near]) + d_near
        total = tree.cost[near_idx] + near_d
        # a parent whose cost plus the straight rest to the goal reaches the bound cannot give
        # a better solution: not worth an edge check (cost_bound() is inf for plain RRT*)
        limit = c_near - COST_EPS
        bound = self.cost_bound()
        if bound < math.inf:
            limit = min(limit, bound - math.dist(q_new, self.goal) - COST_EPS)
        cheaper = np.flatnonzero((total < limit) & (near_idx != i_near))
        if cheaper.size == 0:
            return i_near, c_near
        order = cheaper[np.argsort(total[cheaper], kind="stable")]
        pos = tree.xyz  # (3, capacity)
        # the cheapest alone first: its edge is free in most extensions (83 % on paper_urban)
        k = int(order[0])
        if self.edge_free(pos[:, near_idx[k]], q_new):
            return int(near_idx[k]), float(total[k])
        order = order[1:]
        for s in range(0, order.size, PARENT_BATCH):
            chunk = order[s : s + PARENT_BATCH]
            free = self.edges_free(pos[:, near_idx[chunk]].T, q_new)
            if np.any(free):
                k = chunk[int(np.argmax(free))]  # the cheapest free one: chunk is sorted
                return int(near_idx[k]), float(total[k])
        return i_near, c_near

    def rewire(self, i_new: int, near_idx: IntArray, near_d: FloatArray) -> None:
        """Give near nodes ``i_new`` as parent where that lowers their cost.

        Only neighbours whose cost would drop are edge-checked (one batched call); each
        accepted rewire pushes its cost change down the subtree
        (:meth:`Tree.propagate_cost_to_leaves`).
        """
        tree = self.tree
        c_new = float(tree.cost[i_new])
        mask = c_new + near_d < tree.cost[near_idx] - COST_EPS
        if not np.any(mask):
            return
        cand = near_idx[mask]
        dist = near_d[mask]
        q_new = tree.position(i_new)
        bound = self.cost_bound()
        if bound < math.inf:
            # a rewire whose new cost plus the straight rest to the goal reaches the bound
            # cannot give a better solution, now or later (the bound only falls)
            rest = tree.xyz[:, cand] - self.goal[:, None]
            useful = c_new + dist + np.sqrt(np.einsum("ij,ij->j", rest, rest)) < bound
            if not np.any(useful):
                return
            cand, dist = cand[useful], dist[useful]
        free = self.edges_free(q_new, tree.xyz[:, cand].T)
        for j, dj in zip(cand[free].tolist(), dist[free].tolist(), strict=True):
            c = c_new + dj
            if c < tree.cost[j] - COST_EPS:  # earlier rewires in this loop may have lowered it
                tree.reparent(j, i_new, c)

    def connect_goal(self, i: int) -> None:
        """Link node ``i`` to the goal if it is within ε_goal and the edge is free.

        Otherwise, if ``i`` is within ``goal_connect_radius`` of the goal, its cost plus the
        distance to the goal is below the best cost and the segment to the goal is free, run
        the goal extension (:meth:`extend_to_goal`).
        """
        q = self.tree.position(i)
        d = math.dist(self.goal, q)
        if d <= self.eps_goal:
            if self.edge_free(q, self.goal):
                self._add_goal_link(i, d)
            return
        if d > self.config.goal_connect_radius:
            return
        if float(self.tree.cost[i]) + d >= self.c_best - COST_EPS:
            return
        if self.edge_free(q, self.goal):
            self.extend_to_goal(i)

    def _add_goal_link(self, i: int, d: float) -> None:
        self._goal_nodes.append(i)
        self._goal_edges.append(d)
        self._goal_idx = np.asarray(self._goal_nodes, dtype=np.int64)
        self._goal_len = np.asarray(self._goal_edges, dtype=np.float64)

    def extend_to_goal(self, i: int) -> None:
        """Insert the (free) segment node ``i`` → goal as a chain of tree nodes.

        The chain points are evenly spaced at most ``min(δ_max, ε_goal)`` apart, up to the
        last one before the goal (within ε_goal of it). Each is an ordinary RRT* insertion
        (:meth:`choose_parent` with the previous chain node as the nearest, :meth:`rewire`),
        then the last one is linked to the goal. The caller has checked that the segment is
        free, so every chain edge is too (a sub-segment of a free segment); each is still
        checked, because the capsule test rounds lengths up, and the chain stops if one fails.
        """
        tree = self.tree
        q = tree.position(i)
        d = math.dist(self.goal, q)
        spacing = min(self.config.delta_max, self.eps_goal)
        n_seg = max(1, math.ceil(d / spacing - 1e-12))
        prev = i
        for j in range(1, n_seg):
            p = q + (self.goal - q) * (j / n_seg)
            if not self.edge_free(tree.position(prev), p):
                return
            near_idx, near_d = tree.near(p, self.radius())
            parent, cost = self.choose_parent(p, prev, near_idx, near_d)
            prev = tree.add(p, parent, cost)
            self.rewire(prev, near_idx, near_d)
        last = tree.position(prev)
        d_last = math.dist(self.goal, last)
        if d_last <= self.eps_goal and self.edge_free(last, self.goal):
            self._add_goal_link(prev, d_last)

    def goal_link_costs(self) -> FloatArray:
        """(L,) total cost of the path through each goal link, m."""
        return np.asarray(self.tree.cost[self._goal_idx] + self._goal_len)

    def update_best(self) -> None:
        """Refresh ``c_best`` from the goal links; call :meth:`on_best_improved` if it drops."""
        if not self._goal_nodes:
            return
        c = float(self.goal_link_costs().min())
        if c < self.c_best:
            self.c_best = c
            self.on_best_improved(c)

    def extract_path(self) -> FloatArray:
        """(K, 3) tree path start → goal (ends exactly at the goal), or (0, 3) if none."""
        if not self._goal_nodes:
            return np.zeros((0, 3))
        k = self.select_goal_link(self.goal_link_costs())
        idx = self.tree.path_to_root(self._goal_nodes[k])
        pts = np.concatenate([self.tree.xyz[:, idx].T, self.goal[None, :]])
        step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        return np.ascontiguousarray(pts[np.concatenate([[True], step > 0])])

    def path_free(self, path: FloatArray) -> bool:
        """Independent re-check: ``path`` runs start → goal and every segment is free."""
        if path.ndim != 2 or path.shape[0] < 2 or path.shape[1] != 3:
            return False
        if not (np.allclose(path[0], self.start) and np.allclose(path[-1], self.goal)):
            return False
        if not np.all(np.isfinite(path)):
            return False
        if np.any(path < self.lo - 1e-9) or np.any(path > self.hi + 1e-9):
            return False
        return bool(np.all(self.world.segments_free(path[:-1], path[1:], self.margin)))
