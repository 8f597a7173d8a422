"""Comparison planners of paper Table 1 built on the RRT* core: Informed RRT*, RRT*-APF,
RRT*-PRIME.

Each takes ``(config: PlannerConfig, params=None, *, snapshots=True, **overrides)``: the
common RRT* parameters and the shared goal connection come from ``config``, the variant's own
(paper Table 1, defaults = the printed values) from a small frozen dataclass, any field of which can
also be overridden by keyword (``make_planner("rrt_star_apf", k_apf=2.0)``); an unknown
keyword or an out-of-range value raises ``ValueError`` naming it.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from uav_env.config import APFParams, InformedParams, PlannerConfig, PRIMEParams, override
from uav_env.planning.rrt_star import RRTStar
from uav_env.planning.sampling import informed_frame, sample_box, sample_informed

FloatArray = npt.NDArray[np.float64]
P = TypeVar("P")


def _resolve(cls: type[P], params: P | None, overrides: dict[str, Any], who: str) -> P:
    if params is not None and not isinstance(params, cls):
        raise ValueError(f"{who}: params: expected {cls.__name__}, got {type(params).__name__}")
    base = params if params is not None else cls()
    if not overrides:
        return base
    return override(base, overrides, where=f"{who}.")


# ============================================================================================
# Informed RRT*
# ============================================================================================


def rrt_star_radius_constant(volume: float, dim: int = 3) -> float:
    """Karaman–Frazzoli lower bound ``γ* = 2 (1 + 1/d)^{1/d} (μ(X) / ζ_d)^{1/d}``, m.

    Args:
        volume: Lebesgue measure μ(X) of the search space, m^d (the box volume: an upper
            bound of the free volume, hence a conservative radius).
        dim: dimension d.
    """
    zeta = math.pi ** (dim / 2) / math.gamma(dim / 2 + 1)  # unit-ball volume
    return 2.0 * (1.0 + 1.0 / dim) ** (1.0 / dim) * (volume / zeta) ** (1.0 / dim)


class InformedRRTStar(RRTStar):
    """Informed RRT* (Gammell et al. 2014).

    Before the first solution: goal-biased uniform sampling (the goal itself w.p. ``P_g``).
    After it: uniform samples of the prolate hyperspheroid ``‖q − q_s‖ + ‖q − q_g‖ ≤ c_best``
    (within the box). The near / rewire radius shrinks with the tree size,
    ``r(n) = min(r_rewire, γ_IRRT · γ* (log n / n)^{1/3})`` with γ* the RRT* lower bound of the
    box (:func:`rrt_star_radius_constant`) **[reconstruction]**: the paper only calls γ_IRRT
    the "dynamic neighbourhood radius adjustment coefficient".

    Args:
        config: common RRT* parameters.
        params: the Table 1 parameters (defaults when ``None``).
        snapshots: record tree snapshots at 1/3, 2/3 and 3/3 of the budget.
        **overrides: fields of :class:`InformedParams`.
    """

    name = "informed_rrt_star"

    def __init__(
        self,
        config: PlannerConfig | None = None,
        params: InformedParams | None = None,
        *,
        snapshots: bool = True,
        **overrides: Any,
    ) -> None:
        super().__init__(config, snapshots=snapshots)
        self.params = _resolve(InformedParams, params, overrides, self.name)

    def settings(self) -> dict[str, Any]:
        """Config fields plus the Table 1 parameters."""
        return {**super().settings(), **dataclasses.asdict(self.params)}

    def prepare(self) -> None:
        """The informed frame and the radius constant γ* of this problem's box."""
        self._frame = informed_frame(self.start, self.goal)
        self._gamma_star = rrt_star_radius_constant(float(np.prod(self.hi - self.lo)))

    def sample(self) -> FloatArray:
        """Goal-biased uniform sample before a solution, informed sample after."""
        if math.isfinite(self.c_best):
            return sample_informed(
                self.rng, self.start, self.goal, self.c_best, self.lo, self.hi, self._frame
            )
        if self.rng.random() < self.params.p_g:
            return self.goal.copy()
        return sample_box(self.rng, self.lo, self.hi)

    def radius(self) -> float:
        """``min(r_rewire, γ_IRRT γ* (log n / n)^{1/3})``, m."""
        n = max(self.tree.n, 2)
        r = self.params.gamma_irrt * self._gamma_star * (math.log(n) / n) ** (1.0 / 3.0)
        return min(self.config.r_rewire, r)


# ============================================================================================
# RRT*-APF
# ============================================================================================


def apf_correction(
    q: FloatArray,
    goal: FloatArray,
    d_obs: float,
    normal: FloatArray,
    params: APFParams,
) -> FloatArray:
    """Displacement of an RRT*-APF sample, m **[reconstruction]**.

    One gradient step of length scale ``α_APF r_u`` on the potential
    ``U = ‖q − q_goal‖ + ½ k_APF r_u (1 − d/r_u)²`` (conic attraction, spring repulsion inside
    the influence radius):

        Δq = α_APF r_u ( û_goal + k_APF (1 − max(d, 0)/r_u)₊ n̂ ),

    so a sample is pulled ``α_APF r_u`` (2.4 m with the Table 1 values) toward the goal and,
    within ``r_u`` of an obstacle, pushed away by up to ``k_APF α_APF r_u`` (3.6 m) along the
    obstacle's outward normal. The paper prints only the three parameters.

    Args:
        q: (3,) sample, m.
        goal: (3,) goal, m.
        d_obs: signed distance of ``q`` to the closest obstacle, m (inf if none within r_u).
        normal: (3,) unit normal from that obstacle toward ``q`` (ignored if ``d_obs`` is inf).
        params: the APF parameters.

    Returns:
        (3,) displacement, m.
    """
    scale = params.alpha_apf * params.r_u
    to_goal = goal - q
    dist = math.sqrt(float(to_goal @ to_goal))
    out = scale * to_goal / dist if dist > 0 else np.zeros(3)
    if math.isfinite(d_obs) and d_obs < params.r_u and np.all(np.isfinite(normal)):
        push = params.k_apf * (1.0 - max(d_obs, 0.0) / params.r_u)
        out = out + scale * push * normal
    return np.asarray(out)


class RRTStarAPF(RRTStar):
    """RRT*-APF: every uniform sample is corrected by an artificial-potential step
    (:func:`apf_correction`) before steering, then clamped to the box.

    Args:
        config: common RRT* parameters.
        params: the Table 1 parameters (defaults when ``None``).
        snapshots: record tree snapshots at 1/3, 2/3 and 3/3 of the budget.
        **overrides: fields of :class:`APFParams`.
    """

    name = "rrt_star_apf"

    def __init__(
        self,
        config: PlannerConfig | None = None,
        params: APFParams | None = None,
        *,
        snapshots: bool = True,
        **overrides: Any,
    ) -> None:
        super().__init__(config, snapshots=snapshots)
        self.params = _resolve(APFParams, params, overrides, self.name)

    def settings(self) -> dict[str, Any]:
        """Config fields plus the Table 1 parameters."""
        return {**super().settings(), **dataclasses.asdict(self.params)}

    def sample(self) -> FloatArray:
        """Uniform sample pushed by the potential field, clamped to the box."""
        q = sample_box(self.rng, self.lo, self.hi)
        hit = self.world.closest_obstacles(q[None, :], self.params.r_u)
        dq = apf_correction(q, self.goal, float(hit.distance[0]), hit.normal[0], self.params)
        return np.asarray(np.minimum(np.maximum(q + dq, self.lo), self.hi))


# ============================================================================================
# RRT*-PRIME
# ============================================================================================


def cone_directions(
    rng: np.random.Generator, axis: FloatArray, half_angle: float, k: int
) -> FloatArray:
    """(k, 3) unit vectors uniform on the spherical cap of ``half_angle`` (rad) about ``axis``."""
    a = axis / np.linalg.norm(axis)
    e = np.zeros(3)
    e[int(np.argmin(np.abs(a)))] = 1.0
    b1 = e - (e @ a) * a
    b1 /= np.linalg.norm(b1)
    b2 = np.cross(a, b1)
    u = rng.random((k, 2))
    cos_t = 1.0 - u[:, 0] * (1.0 - math.cos(half_angle))
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t**2))
    phi = 2.0 * math.pi * u[:, 1]
    return np.asarray(
        cos_t[:, None] * a
        + (sin_t * np.cos(phi))[:, None] * b1
        + (sin_t * np.sin(phi))[:, None] * b2
    )


class RRTStarPRIME(RRTStar):
    """RRT*-PRIME **[reconstruction]**: the paper gives only its Table 1 parameters, so this
    is our reading of them, kept close to the roles the paper names.

    * **Obstacle-density estimate** at a node:
      ``ρ = γ1 exp(−d_obs/κ) + γ2 min(f / E_th, 1)``, with ``d_obs`` the node clearance and ``f``
      the number of consecutive failed extensions.
    * **Heuristic extension**: with probability ``P_tar (1 − ρ)`` at the nearest node (never
      in emergency mode, i.e. after ``E_th`` consecutive failures until the next success, and
      not when the node's estimated total cost ``g + ‖q − q_goal‖`` exceeds the straight line
      by more than ``C_th``), ``K_cand`` directions are drawn in the cone of half-angle
      ``θ_bias`` about the goal direction, each candidate ``c = q_near + δ_max u`` scored
      ``w1 · progress/δ_max + w2 · (u · incoming direction) + w3 · min(d_obs(c)/κ, 1)``;
      the best one with a free edge is the new node. Otherwise (or if no candidate is free) a
      plain RRT* step toward the uniform sample.
    * **Path selection**: among all goal links, the path minimising
      ``w4 · L/‖q_goal − q_start‖ + w5 · mean exp(−d_obs/κ) + w6 · mean(1 − cos turn)`` is
      returned (tree costs and rewiring stay the path length, as in RRT*).

    Args:
        config: common RRT* parameters.
        params: the Table 1 parameters (defaults when ``None``).
        snapshots: record tree snapshots at 1/3, 2/3 and 3/3 of the budget.
        **overrides: fields of :class:`PRIMEParams`.
    """

    name = "rrt_star_prime"

    def __init__(
        self,
        config: PlannerConfig | None = None,
        params: PRIMEParams | None = None,
        *,
        snapshots: bool = True,
        **overrides: Any,
    ) -> None:
        super().__init__(config, snapshots=snapshots)
        self.params = _resolve(PRIMEParams, params, overrides, self.name)

    def settings(self) -> dict[str, Any]:
        """Config fields plus the Table 1 parameters."""
        return {**super().settings(), **dataclasses.asdict(self.params)}

    def prepare(self) -> None:
        """Reset the failure counter and the emergency mode."""
        self.failures = 0
        self._emergency = False

    def clearances(self, points: FloatArray, cap: float) -> FloatArray:
        """(M,) clearance of (M, 3) points, capped at ``cap``, m."""
        return self.world.clearance(points, radius=cap)

    def node_clearance(self, i: int) -> float:
        """Cached clearance of node ``i``, m."""
        c = float(self.tree.clearance[i])
        if math.isnan(c):
            # capped at 5 κ, where exp(−d/κ) < 1 %
            c = float(self.clearances(self.tree.position(i)[None, :], 5.0 * self.params.kappa)[0])
            self.tree.clearance[i] = c
        return c

    def density(self, i: int) -> float:
        """Obstacle-density estimate ρ at node ``i`` (in [0, γ1 + γ2])."""
        prm = self.params
        prox = math.exp(-max(self.node_clearance(i), 0.0) / prm.kappa)
        return prm.gamma1 * prox + prm.gamma2 * min(self.failures / prm.e_th, 1.0)

    def iterate(self) -> None:
        """One RRT* iteration, counting consecutive failed extensions."""
        n_before = self.tree.n
        super().iterate()
        if self.tree.n > n_before:
            self.failures = 0
            self._emergency = False
        else:
            self.failures += 1
            if self.failures >= self.params.e_th:
                self._emergency = True

    def steer(self, i_near: int, q_rand: FloatArray) -> FloatArray | None:
        """Heuristic goal-cone extension when it applies, else the plain RRT* step."""
        prm = self.params
        tree = self.tree
        q_near = tree.position(i_near)
        to_goal = self.goal - q_near
        d_goal = math.sqrt(float(to_goal @ to_goal))
        use = (
            not self._emergency
            and d_goal > 0.0
            and float(tree.cost[i_near]) + d_goal <= self.c_min + prm.c_th
            and self.rng.random() < prm.p_tar * (1.0 - self.density(i_near))
        )
        if not use:
            return super().steer(i_near, q_rand)
        step = min(self.config.delta_max, d_goal)
        dirs = cone_directions(self.rng, to_goal, prm.theta_bias, prm.k_cand)
        cand = q_near + step * dirs
        inside = np.all((cand >= self.lo) & (cand <= self.hi), axis=1)
        if not np.any(inside):
            return super().steer(i_near, q_rand)
        cand, dirs = cand[inside], dirs[inside]
        p = int(tree.parent[i_near])
        if p >= 0:
            inc = q_near - tree.xyz[:, p]
            inc_n = float(np.linalg.norm(inc))
            consistency = dirs @ (inc / inc_n) if inc_n > 0 else np.ones(len(dirs))
        else:
            consistency = np.ones(len(dirs))
        progress = (d_goal - np.linalg.norm(self.goal - cand, axis=1)) / step
        # the obstacle term min(d/κ, 1) saturates at κ: look no farther
        clear = np.minimum(np.maximum(self.clearances(cand, prm.kappa), 0.0) / prm.kappa, 1.0)
        score = prm.w1 * progress + prm.w2 * consistency + prm.w3 * clear
        free = self.edges_free(q_near, cand)
        if not np.any(free):
            return super().steer(i_near, q_rand)
        score = np.where(free, score, -np.inf)
        return np.asarray(cand[int(np.argmax(score))])

    def path_score(self, node: int, edge: float) -> float:
        """Table 1 path score (lower is better) of the path ending with goal link ``node``."""
        prm = self.params
        idx = self.tree.path_to_root(node)
        pts = np.concatenate([self.tree.xyz[:, idx].T, self.goal[None, :]])
        length = float(self.tree.cost[node]) + edge
        clear = np.array([self.node_clearance(int(i)) for i in idx])
        safety = float(np.mean(np.exp(-np.maximum(clear, 0.0) / prm.kappa)))
        seg = np.diff(pts, axis=0)
        n = np.linalg.norm(seg, axis=1)
        seg = seg[n > 0] / n[n > 0, None]
        turn = float(np.mean(1.0 - np.sum(seg[:-1] * seg[1:], axis=1))) if len(seg) > 1 else 0.0
        return prm.w4 * length / max(self.c_min, 1e-9) + prm.w5 * safety + prm.w6 * turn

    def select_goal_link(self, costs: FloatArray) -> int:
        """The goal link whose path has the lowest Table 1 score."""
        scores = [
            self.path_score(n, e) for n, e in zip(self._goal_nodes, self._goal_edges, strict=True)
        ]
        return int(np.argmin(scores))
