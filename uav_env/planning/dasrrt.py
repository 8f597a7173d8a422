"""DASRRT* (paper §3.1; docs/model.md §2): RRT* plus four switchable modules.

* **B — hybrid guided sampling** (:func:`uav_env.planning.sampling.sample_hybrid_guided`):
  with probability ``P_f`` a focus-sphere sample around the goal (prob. ``P_g``) or the
  start–goal midpoint, radius ``ρ ‖q_goal − q_start‖ ι^λ``; otherwise uniform.
* **C — perception-based adaptive step** (:func:`adaptive_step`):
  ``δ = max(δ_max (1 − exp(−β d_obs)), δ_min)`` with ``d_obs`` the clearance of the nearest
  tree node (queried once per node and cached).
* **D — inefficient-node pruning**: once a path of cost ``c_best`` exists, a new node with
  ``Φ(q) = ‖q − q_start‖ + ‖q − q_goal‖ > c_best`` is discarded, and each time ``c_best``
  drops every node with ``Φ > c_best`` is retired from nearest / near searches.
  ``num_nodes`` reports the live (efficient) nodes.
* **E — path optimisation**: maximum-leap pruning, then iterative banded smoothing
  (:mod:`uav_env.planning.smoothing`); the smoothed path is used only if it is collision-free,
  else the pruned path.

Every module is switched by ``PlannerConfig.module_b`` … ``module_e``, so the 12 ablation
groups of paper Table 4 run from configuration; with all four off this is plain RRT*
(module A). The goal connection (goal extension within ``r_goal``, goal bias before the first
solution) is the shared core's (``PlannerConfig.goal_connect_radius``, ``goal_bias``).

Reconstructions (``PlannerConfig`` fields; docs/model.md §2.3–§2.5, the measurements behind
them in docs/results/dasrrt_notes.md):

* ``focus_out_of_box = "resample"`` (module B): focus samples outside the map box are drawn
  again (the paper's radial law restricted to ball ∩ box) instead of clamped to the box,
  because a ball larger than the map, as with the paper's ρ = 1, would otherwise pile the
  samples on the box faces. ``"clamp"`` is the paper's rule.
* ``step_mode = "graze"`` (module C): the full step δ_max first, and the adaptive step as a
  retry only when the full step's edge collides although its end point keeps δ_safe (the
  edge grazes an obstacle). A full step that ends within δ_safe of an obstacle heads into
  it; a shorter one would only stop in front of it, where the node then draws the samples
  behind the obstacle. ``"fallback"`` retries after every collision; ``"paper"`` (the
  printed rule) shortens every step from a node near an obstacle, also one pointing away.
* ``clearance_beyond_margin = False`` (module C): ``d_obs`` is the distance to the obstacle
  surface, as printed, not the room left beyond the safety margin.
* ``prune_edges = True`` (module D): with a solution of cost ``c_best``, choose-parent and
  rewire skip every edge that gives a cost-to-come ``g`` with ``g + ‖q − q_goal‖ ≥ c_best``:
  no path through it can be shorter than the best one (:meth:`DASRRTStar.cost_bound`).
* ``prune_rule = "phi"`` (module D): the paper's Φ decides which new nodes are discarded;
  ``"cost"`` also discards a new node whose cost-to-come plus ``‖q − q_goal‖`` exceeds
  ``c_best`` (branch and bound, not the paper's rule).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from uav_env.planning.rrt_star import RRTStar
from uav_env.planning.sampling import sample_box, sample_hybrid_guided
from uav_env.planning.smoothing import prune_path, smooth_path
from uav_env.sim.world import SegmentStatus

FloatArray = npt.NDArray[np.float64]

#: clearance queries look no farther than ``CLEARANCE_HORIZON / β``: beyond it the adaptive
#: step is within exp(−5) ≈ 0.7 % of δ_max, so the exact distance does not matter.
CLEARANCE_HORIZON = 5.0
#: slack on Φ > c_best so the nodes of the best path itself (Φ ≤ c_best exactly) are never
#: lost to rounding, m.
PHI_EPS = 1e-9


def adaptive_step(
    d_obs: npt.ArrayLike, delta_max: float, beta: float, delta_min: float
) -> FloatArray:
    """Module C step ``δ = max(δ_max (1 − exp(−β d_obs)), δ_min)``.

    Args:
        d_obs: clearance of the node(s) to the nearest obstacle, m (scalar or array).
        delta_max: upper step δ_max, m.
        beta: sensitivity β, 1/m.
        delta_min: lower step δ_min, m.

    Returns:
        Step(s), m, same shape as ``d_obs``.
    """
    d = np.asarray(d_obs, dtype=np.float64)
    return np.asarray(np.maximum(delta_max * (1.0 - np.exp(-beta * d)), delta_min))


def ellipse_heuristic(points: FloatArray, start: FloatArray, goal: FloatArray) -> FloatArray:
    """Module D ``Φ(q) = ‖q − q_start‖ + ‖q − q_goal‖`` for (M, 3) points → (M,), m."""
    p = np.atleast_2d(points)
    return np.asarray(np.linalg.norm(p - start, axis=1) + np.linalg.norm(p - goal, axis=1))


class DASRRTStar(RRTStar):
    """DASRRT*: RRT* with modules B–E switched by the config (all on by default).

    Args:
        config: common parameters, module switches, DASRRT* parameters and the
            reconstruction choices (``focus_out_of_box``, ``step_mode``,
            ``clearance_beyond_margin``, ``prune_edges``, ``prune_rule``, ``smooth_spread``).
        snapshots: record tree snapshots at 1/3, 2/3 and 3/3 of the iteration budget.
        **unknown: rejected with ``ValueError``.
    """

    name = "dasrrt_star"

    def prepare(self) -> None:
        """Start and goal as plain floats for the per-iteration Φ test (module D)."""
        self._start_xyz = self.start.tolist()
        self._goal_xyz = self.goal.tolist()
        # whether the end of the extension that extension_free found blocked is itself within
        # δ_safe (None: no such check pending); retry_steer reads and clears it
        self._end_blocked: bool | None = None

    # ------------------------------------------------------------------------ module B

    def sample(self) -> FloatArray:
        """Hybrid guided sample (module B) or uniform in the box; goal-biased before the
        first solution like the core (:meth:`RRTStar.goal_sample`)."""
        if self.goal_sample():
            return self.goal.copy()
        cfg = self.config
        if not cfg.module_b:
            return sample_box(self.rng, self.lo, self.hi)
        return sample_hybrid_guided(
            self.rng,
            self.start,
            self.goal,
            self.lo,
            self.hi,
            p_f=cfg.p_f,
            p_g=cfg.p_g,
            rho=cfg.rho,
            lam=cfg.lam,
            out_of_box=cfg.focus_out_of_box,
        )

    # ------------------------------------------------------------------------ module C

    def node_clearance(self, i: int) -> float:
        """Clearance of node ``i`` to the nearest obstacle, m (cached; capped at the horizon)."""
        tree = self.tree
        c = float(tree.clearance[i])
        if not math.isnan(c):
            return c
        horizon = CLEARANCE_HORIZON / self.config.beta
        c = float(self.world.clearance(tree.position(i)[None, :], radius=horizon)[0])
        tree.clearance[i] = c
        return c

    def adaptive_step_size(self, i_near: int) -> float:
        """Module C step from node ``i_near``'s clearance, m."""
        cfg = self.config
        d = self.node_clearance(i_near)
        if cfg.clearance_beyond_margin:
            d = max(d - self.margin, 0.0)
        return float(adaptive_step(d, cfg.delta_max, cfg.beta, cfg.delta_min))

    def step_size(self, i_near: int) -> float:
        """Adaptive step (module C, ``"paper"`` mode) from the nearest node's clearance, else
        (C off, or the ``"fallback"`` and ``"graze"`` modes) δ_max."""
        cfg = self.config
        if not cfg.module_c or cfg.step_mode != "paper":
            return cfg.delta_max
        return self.adaptive_step_size(i_near)

    def extension_free(self, q_near: FloatArray, q_new: FloatArray) -> bool:
        """The extension check; in module C's ``"graze"`` mode it also records whether
        ``q_new`` itself is within δ_safe of an obstacle (:meth:`World.segment_status`: one
        broadphase query for both answers), for :meth:`retry_steer`."""
        cfg = self.config
        if not cfg.module_c or cfg.step_mode != "graze":
            return self.edge_free(q_near, q_new)
        status = self.world.segment_status(q_near, q_new, self.margin)
        self._end_blocked = (
            None if status == SegmentStatus.FREE else (status == SegmentStatus.END_BLOCKED)
        )
        return status == SegmentStatus.FREE

    def retry_steer(self, i_near: int, q_rand: FloatArray) -> FloatArray | None:
        """Module C, ``"fallback"`` and ``"graze"`` modes: after the full step collided, the
        adaptive step.

        Returns the point the adaptive step reaches toward ``q_rand``, or ``None`` when there
        is nothing different to try: C off, ``"paper"`` mode, ``q_rand`` within the adaptive
        step (the full step already tried ``q_rand`` itself), or, in ``"graze"`` mode, a full
        step whose end point lies within δ_safe of an obstacle (the step heads into it, and
        a shorter one would only stop in front of it).
        """
        cfg = self.config
        end_blocked, self._end_blocked = self._end_blocked, None  # the memo serves one retry
        if not cfg.module_c or cfg.step_mode == "paper":
            return None
        # plain floats: this runs after every failed extension (≈ 4000 a plan on paper_urban)
        x, y, z = self.tree.xyz[:, i_near].tolist()
        rx, ry, rz = np.asarray(q_rand, dtype=np.float64).tolist()
        dx, dy, dz = rx - x, ry - y, rz - z
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        if cfg.step_mode == "graze":
            if min(dist, cfg.delta_max) <= cfg.delta_min:
                return None  # no adaptive step is shorter
            if end_blocked is None:  # not called right after extension_free: test the end
                f = min(dist, cfg.delta_max) / dist
                end = (x + dx * f, y + dy * f, z + dz * f)
                end_blocked = not self.world.segment_free(end, end, self.margin)
            if end_blocked:  # the full step's end point is within δ_safe of an obstacle
                return None
        step = self.adaptive_step_size(i_near)
        if dist <= step or step >= min(dist, cfg.delta_max):
            return None
        f = step / dist
        return np.array([x + dx * f, y + dy * f, z + dz * f])

    # ------------------------------------------------------------------------ module D

    def admit(self, q_new: FloatArray) -> bool:
        """Reject a new node whose Φ exceeds the best cost (module D)."""
        if not self.config.module_d or not math.isfinite(self.c_best):
            return True
        q = q_new.tolist()
        phi = math.dist(q, self._start_xyz) + math.dist(q, self._goal_xyz)
        return phi <= self.c_best + PHI_EPS

    def admit_connected(self, q_new: FloatArray, cost: float) -> bool:
        """Module D with ``prune_rule = "cost"``: reject a new node whose cost-to-come plus
        the straight distance on to the goal exceeds the best cost (``"phi"``: always)."""
        cfg = self.config
        if not cfg.module_d or cfg.prune_rule != "cost" or not math.isfinite(self.c_best):
            return True
        return cost + math.dist(q_new.tolist(), self._goal_xyz) <= self.c_best + PHI_EPS

    def cost_bound(self) -> float:
        """Module D with ``prune_edges``: ``c_best``, so choose-parent and rewire skip the
        edges through which no path can be shorter than the best one (else ``inf``)."""
        cfg = self.config
        return self.c_best if cfg.module_d and cfg.prune_edges else math.inf

    def on_best_improved(self, c_best: float) -> None:
        """Retire every node whose Φ exceeds the new best cost (module D)."""
        if not self.config.module_d:
            return
        tree = self.tree
        phi = ellipse_heuristic(tree.xyz[:, : tree.n].T, self.start, self.goal)
        tree.retire(phi > c_best + PHI_EPS)

    # ------------------------------------------------------------------------ module E

    def post_process(self, path: FloatArray) -> FloatArray:
        """Maximum-leap pruning then iterative smoothing (module E), else the path as is."""
        cfg = self.config
        if not cfg.module_e:
            return path
        margin = self.margin
        world = self.world

        def seg_free(a: FloatArray, b: FloatArray) -> npt.NDArray[np.bool_]:
            return world.segments_free(a, b, margin)

        def pts_free(p: FloatArray) -> npt.NDArray[np.bool_]:
            inside = np.all((p >= self.lo) & (p <= self.hi), axis=1)
            return inside & (world.clearance(p, radius=margin + 1e-6) >= margin)

        pruned = prune_path(path, seg_free)
        smoothed, _ok = smooth_path(
            pruned,
            seg_free,
            pts_free,
            ds=cfg.ds_smooth,
            lambda_s=cfg.lambda_s,
            lambda_p=cfg.lambda_p,
            iters=cfg.smooth_iters,
            weight_gain=cfg.smooth_weight_gain,
            spread=cfg.smooth_spread,
        )
        return smoothed
