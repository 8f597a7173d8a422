"""Force laws of the local cooperative controller (docs/model.md §3, paper §3.2).

Shared by the env's virtual leader (:mod:`uav_env.guidance.leader`) and the scripted
baseline, so each law lives once. All functions are pure and vectorised over the N UAVs;
inputs and outputs are world frame, SI units; forces are accelerations (m/s², unit mass).
Each law checks its inputs at the boundary (:mod:`uav_env.control.checks`) unless called
with ``check=False``, which a caller that has already checked the step's arrays may pass:
then nothing is validated and every input must already be a float64 / bool array of the
documented shape with every entry finite (empty slots 0).

Per-agent form. The laws a UAV evaluates from its own observation take relative vectors
over K fixed-size masked slots ((N, K, 3) arrays with an (N, K) mask or weights):
:func:`barrier_force_slots` and :func:`consensus_force_slots`; the all-pairs forms
:func:`barrier_force` and :func:`consensus_force` are thin wrappers over them.
:func:`apf_gradient_force` depends on positions only through ``p − p_o`` and ``p − g``, so
calling it with ``p = 0``, the relative obstacle points ``p_o − p`` and the relative goal
``g − p`` ((N, 3)) is its per-agent form.

* :func:`obstacle_force` — improved APF with goal-attraction factor and velocity-adaptive gain
  **[reconstruction]** (docs/model.md §3.2; the print has ``1/r_s``): for
  ``0 < ρ_o = ‖p − p_o‖ ≤ r_u``::

      U_o = ½ k1o (1/ρ_o − 1/r_u)² ρ_g^n,   ρ_g = ‖p − g‖,
      k1o = k2o (1 + k3o exp(−1/(1 + ‖v_o‖))),

  ``U_o = 0`` beyond ``r_u`` (the influence radius makes ``U_o`` and its gradient continuous
  there). ``p_o`` is treated as fixed when differentiating (for a convex obstacle the
  gradient of the closest-point distance is the unit normal, so this is exact). Hence::

      −∇U_o = k1o (1/ρ_o − 1/r_u) ρ_g^n (p − p_o)/ρ_o³            (repulsive, along p − p_o)
              − ½ n k1o (1/ρ_o − 1/r_u)² ρ_g^(n−1) (p − g)/ρ_g      (attractive, toward g)

  Both parts vanish at the goal (``ρ_g = 0``) for ``n > 0``; for ``n > 1`` the attractive
  part also tends to zero continuously. Each sensed obstacle point ``o`` contributes
  ``F_io^o = −∇U_o − k4o v_i`` (the paper's ``F_i^of + F_i^ov``), summed over the points.
* :func:`barrier_force` — inter-UAV spring-damper barrier from
  ``U_c = ½ k1c / (‖p_ji‖ − r_s)²`` **[reconstruction]** (the paper's Lyapunov argument
  needs ``U_c → ∞`` at ``r_s``), capped.
* :func:`consensus_force` — second-order consensus on the formation errors with per-follower
  leader weights ``H = diag(h_i)`` (paper §3.2.3, §5.2; topologies in
  :mod:`uav_env.control.topology`).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from uav_env.config import ControllerConfig
from uav_env.control.checks import (
    FloatArray,
    IntArray,
    check_mask,
    check_obstacle_slots,
    check_positive,
    check_rows,
    check_slots,
    check_values,
    check_weights,
    valid_slots,
)


def velocity_adaptive_gain(obs_speed: npt.ArrayLike, k2o: float, k3o: float) -> FloatArray:
    """``k1o = k2o (1 + k3o exp(−1/(1 + ‖v_o‖)))`` (paper §3.2.2), elementwise over speeds,
    m/s."""
    s = np.asarray(obs_speed, dtype=np.float64)
    return np.asarray(k2o * (1.0 + k3o * np.exp(-1.0 / (1.0 + s))))


def apf_potential(
    p: npt.ArrayLike,
    obs_point: npt.ArrayLike,
    obs_vel: npt.ArrayLike,
    goal: npt.ArrayLike,
    *,
    k2o: float,
    k3o: float,
    n: float,
    r_u: float,
) -> FloatArray:
    """``U_o`` of one obstacle point per UAV (for tests and plots).

    Args:
        p: (N, 3) UAV positions, m.
        obs_point: (N, 3) closest obstacle point of each UAV, m.
        obs_vel: (N, 3) obstacle velocity, m/s.
        goal: (3,) goal g, m.
        k2o, k3o, n: gains of the improved APF.
        r_u: influence (sensing) radius, m.

    Returns:
        (N,) potential, m²/s² (0 beyond ``r_u``; ``inf`` at ``ρ_o = 0``).
    """
    pa, po = np.asarray(p, dtype=np.float64), np.asarray(obs_point, dtype=np.float64)
    rho = np.linalg.norm(pa - po, axis=-1)
    rho_g = np.linalg.norm(pa - np.asarray(goal, dtype=np.float64), axis=-1)
    k1o = velocity_adaptive_gain(np.linalg.norm(np.asarray(obs_vel), axis=-1), k2o, k3o)
    with np.errstate(divide="ignore"):
        gap = np.where(rho <= r_u, 1.0 / rho - 1.0 / r_u, 0.0)
    return np.asarray(0.5 * k1o * gap**2 * rho_g**n)


def apf_gradient_force(
    p: npt.ArrayLike,
    obs_points: npt.ArrayLike,
    obs_vel: npt.ArrayLike,
    obs_mask: npt.ArrayLike,
    goal: npt.ArrayLike,
    *,
    k2o: float,
    k3o: float,
    n: float,
    r_u: float,
    rho_min: float,
    check: bool = True,
) -> tuple[FloatArray, IntArray]:
    """``Σ_o −∇U_o`` over the sensed points, without damping (the virtual leader's
    repulsion, and the gradient part of :func:`obstacle_force`).

    Args:
        p: (N, 3) positions, m (N = 1 for the virtual leader).
        obs_points: (N, K, 3) obstacle points, m (NaN allowed where masked).
        obs_vel: (N, K, 3) obstacle velocities, m/s (NaN allowed where masked).
        obs_mask: (N, K) bool, True for a valid point; a point or velocity that is not
            finite does not act either.
        goal: (3,) goal shared by all, or (N, 3) one per UAV, m.
        k2o, k3o, n: gains; r_u: influence radius, m; rho_min: distance clamp, m.
        check: validate the inputs (see the module docstring for ``check=False``).

    Returns:
        ``(force, count)``: (N, 3) force, m/s², and (N,) number of points that acted
        (valid and with ``ρ_o ≤ r_u``). With no point acting the force is exactly 0.

    Raises:
        ValueError: shapes inconsistent, non-finite positions or goal, bad radius.
    """
    if check:
        pa, pts, vel, mask, g = check_obstacle_slots(p, obs_points, obs_vel, obs_mask, goal)
        r_u = check_positive(r_u, "r_u")
        rho_min = check_positive(rho_min, "rho_min")
    else:
        pa, pts, vel = np.asarray(p), np.asarray(obs_points), np.asarray(obs_vel)
        mask, g = np.asarray(obs_mask), np.asarray(goal)
    # The branches skip work whose result is known (no point in range; no zero distance;
    # n = 0, where ρ_g^n = 1 and the attractive part vanishes): the values are the same
    # either way, and the virtual leader (N = 1, n = 0) calls this every env step.
    diff = pa[:, None, :] - pts  # (N, K, 3)  p − p_o
    rho_raw = np.sqrt(np.add.reduce(diff * diff, axis=2))  # = np.linalg.norm(diff, axis=2)
    active = mask & (rho_raw <= r_u)
    if not np.count_nonzero(active):  # nothing within r_u: every term below has gap = 0
        return np.zeros(pa.shape), np.zeros(pa.shape[0], dtype=np.int64)
    count = np.add.reduce(active, axis=1, dtype=np.int64)
    rho = np.maximum(rho_raw, rho_min)
    if rho_raw.all():  # the usual case: no obstacle point exactly at p
        unit = diff / rho_raw[..., None]
    else:
        unit = np.divide(
            diff, rho_raw[..., None], out=np.zeros_like(diff), where=rho_raw[..., None] > 0.0
        )
    k1o = velocity_adaptive_gain(np.sqrt(np.add.reduce(vel * vel, axis=2)), k2o, k3o)  # (N, K)
    gap = np.where(active, np.maximum(1.0 / rho - 1.0 / r_u, 0.0), 0.0)  # (N, K)
    # repulsive magnitude along unit(p − p_o): k1o gap ρ_g^n / ρ²
    rep = (k1o * gap / rho**2)[..., None] * unit  # (N, K, 3)
    if n == 0.0:  # ρ_g^0 = 1 and no attractive part (the virtual leader's default)
        return np.asarray(rep.sum(axis=1)), count

    to_goal = pa - g  # (N, 3)
    rho_g = np.sqrt(np.add.reduce(to_goal * to_goal, axis=1))  # (N,)
    if rho_g.all():  # the usual case: no UAV exactly at the goal
        goal_unit = to_goal / rho_g[:, None]
        pow_n = rho_g**n  # ρ_g^n
        pow_n1 = rho_g ** (n - 1.0)  # ρ_g^(n−1)
    else:
        at_goal = rho_g <= 0.0
        safe_rho_g = np.where(at_goal, 1.0, rho_g)
        goal_unit = np.where(at_goal[:, None], 0.0, to_goal / safe_rho_g[:, None])
        pow_n = np.where(at_goal, 0.0 if n > 0 else 1.0, safe_rho_g**n)
        pow_n1 = np.where(at_goal, 0.0, safe_rho_g ** (n - 1.0))  # 0 at the goal

    rep_sum = rep.sum(axis=1) * pow_n[:, None]
    att_mag = (0.5 * n * k1o * gap**2).sum(axis=1) * pow_n1  # (N,)
    return np.asarray(rep_sum - att_mag[:, None] * goal_unit), count


def obstacle_force(
    p: npt.ArrayLike,
    v: npt.ArrayLike,
    obs_points: npt.ArrayLike,
    obs_vel: npt.ArrayLike,
    obs_mask: npt.ArrayLike,
    goal: npt.ArrayLike,
    cfg: ControllerConfig,
    r_u: float,
    *,
    check: bool = True,
) -> FloatArray:
    """Improved-APF obstacle force ``Σ_o F_io^o = Σ_o (−∇U_o − k4o v_i)`` of every UAV.

    Args:
        p: (N, 3) UAV positions, m, world frame (zeros in the per-agent form, see the
            module docstring).
        v: (N, 3) UAV velocities, m/s.
        obs_points: (N, K, 3) sensed closest obstacle points (one per obstacle), m; entries
            where ``obs_mask`` is False are ignored (may be NaN).
        obs_vel: (N, K, 3) velocities of those obstacles, m/s.
        obs_mask: (N, K) bool, True where the point is valid.
        goal: (3,) or (N, 3) goal g of the goal-attraction factor, m.
        cfg: gains k2o, k3o, k4o, n and the distance clamp ``rho_min``.
        r_u: influence radius (sensing radius), m; points farther than it do not act.
        check: validate the inputs.

    Returns:
        (N, 3) force, m/s²; zero for a UAV with no valid point within ``r_u``.

    Raises:
        ValueError: inconsistent shapes or non-finite inputs (named).
    """
    force, count = apf_gradient_force(
        p, obs_points, obs_vel, obs_mask, goal,
        k2o=cfg.k2o, k3o=cfg.k3o, n=cfg.n, r_u=r_u, rho_min=cfg.rho_min, check=check,
    )  # fmt: skip
    va = check_values(v, "v", force.shape) if check else np.asarray(v)
    return np.asarray(force - cfg.k4o * count[:, None] * va)


def _check_r_s(r_s: float, cfg: ControllerConfig) -> float:
    if not (math.isfinite(r_s) and 0.0 <= r_s < cfg.r_interact):
        raise ValueError(f"r_s: must be in [0, r_interact={cfg.r_interact}), got {r_s!r}")
    return float(r_s)


def barrier_force_slots(
    rel_p: npt.ArrayLike,
    rel_v: npt.ArrayLike,
    mask: npt.ArrayLike,
    cfg: ControllerConfig,
    r_s: float,
    *,
    check: bool = True,
) -> FloatArray:
    """Inter-UAV spring-damper barrier ``Σ_j F_ji^c`` of every UAV from its neighbour slots.

    For each used slot within ``cfg.r_interact`` (``p_ji = p_i − p_j = −rel_p``,
    ``d = ‖p_ji‖``)::

        F_ji^c = min(k1c / (d − r_s)³, cap) · p_ji / d − k2c (v_i − v_j)

    and ``cap`` (``cfg.barrier_cap``) when ``d ≤ r_s``, so the force stays finite if the
    safety distance is ever violated. A neighbour at ``d = 0`` exerts no spring force (no
    direction). Unused slots, and slots beyond ``cfg.r_interact``, contribute nothing.

    Args:
        rel_p: (N, K, 3) neighbour minus own position ``p_j − p_i`` per slot, m (the
            observation's "other − own"); anything (NaN too) where ``mask`` is False.
        rel_v: (N, K, 3) ``v_j − v_i``, m/s; anything where ``mask`` is False.
        mask: (N, K) bool, True for a slot that holds a neighbour.
        cfg: k1c, k2c, r_interact, barrier_cap.
        r_s: inter-UAV safety distance, m, ≥ 0 and < ``cfg.r_interact``.
        check: validate the inputs.

    Returns:
        (N, 3) force, m/s².

    Raises:
        ValueError: bad shapes, a used slot that is not finite, or ``r_s`` out of range
            (named).
    """
    if check:
        rp = np.asarray(rel_p, dtype=np.float64)
        if rp.ndim != 3 or rp.shape[2] != 3:
            raise ValueError(f"rel_p: expected shape (N, K, 3), got {rp.shape}")
        rv = check_slots(rel_v, "rel_v", rp.shape[0], rp.shape[1])
        m = check_mask(mask, "mask", rp.shape[:2])
        r_s = _check_r_s(r_s, cfg)
        m, (rp, rv) = valid_slots(m, (rp, rv), ("rel_p", "rel_v"), strict=True)
    else:
        rp, rv, m = np.asarray(rel_p), np.asarray(rel_v), np.asarray(mask)
    d = np.sqrt(np.add.reduce(rp * rp, axis=2))  # (N, K)
    pair = m & (d <= cfg.r_interact)
    gap = d - r_s
    safe_gap = np.where(gap > 0.0, gap, 1.0)
    mag = np.where(gap > 0.0, np.minimum(cfg.k1c / safe_gap**3, cfg.barrier_cap), cfg.barrier_cap)
    mag = np.where(pair, mag, 0.0)
    away = -rp  # p_i − p_j
    unit = np.divide(away, d[..., None], out=np.zeros_like(away), where=d[..., None] > 0.0)
    spring = (mag[..., None] * unit).sum(axis=1)
    damper = cfg.k2c * (pair[..., None] * rv).sum(axis=1)  # −k2c (v_i − v_j) = k2c rel_v
    return np.asarray(spring + damper)


def barrier_force(
    p: npt.ArrayLike, v: npt.ArrayLike, cfg: ControllerConfig, r_s: float, *, check: bool = True
) -> FloatArray:
    """Inter-UAV barrier of every UAV over all pairs: :func:`barrier_force_slots` with every
    other UAV in a slot.

    Pairs farther apart than ``cfg.r_interact`` do not interact. The cap is per pair, so the
    spring part keeps Newton's third law (``F_ij = −F_ji``) and the forces of all UAVs sum to
    zero.

    Args:
        p: (N, 3) positions, m.
        v: (N, 3) velocities, m/s.
        cfg: k1c, k2c, r_interact, barrier_cap.
        r_s: inter-UAV safety distance, m, ≥ 0 and < ``cfg.r_interact``.
        check: validate the inputs.

    Returns:
        (N, 3) force, m/s².

    Raises:
        ValueError: bad shapes, non-finite input or ``r_s`` out of range.
    """
    if check:
        pa = check_rows(p, "p")
        va = check_rows(v, "v", pa.shape[0])
        r_s = _check_r_s(r_s, cfg)
    else:
        pa, va = np.asarray(p), np.asarray(v)
    n = pa.shape[0]
    rel_p = pa[None, :, :] - pa[:, None, :]  # [i, j] = p_j − p_i
    rel_v = va[None, :, :] - va[:, None, :]
    return barrier_force_slots(rel_p, rel_v, ~np.eye(n, dtype=bool), cfg, r_s, check=False)


def consensus_force_slots(
    e_p: npt.ArrayLike,
    e_v: npt.ArrayLike,
    slot_e_p: npt.ArrayLike,
    slot_e_v: npt.ArrayLike,
    slot_weight: npt.ArrayLike,
    h: npt.ArrayLike,
    cfg: ControllerConfig,
    *,
    check: bool = True,
) -> FloatArray:
    """Formation consensus force ``F_i^f`` of every UAV from its neighbour slots
    (paper §3.2.3, with the leader weight per follower)::

        F_i^f = −k1f Σ_j a_ij (e_i^p − e_j^p) − k2f Σ_j a_ij (e_i^v − e_j^v)
                − k1f h_i e_i^p − k2f h_i e_i^v

    with ``j`` running over UAV i's K slots and ``a_ij`` the slot's weight. Over all pairs
    this is ``−k1f (L + H) e^p − k2f (L + H) e^v``, ``L`` the Laplacian of the (possibly
    directed) graph ``a_ij`` and ``H = diag(h_i)`` (:func:`consensus_force`).

    Since every UAV tracks the same leader velocity, ``e_j^v = e_i^v + (v_j − v_i)``: a
    UAV can form ``slot_e_v`` from its own error and the relative velocities it observes.

    Args:
        e_p: (N, 3) own position errors ``e_i^p = p_i − (p_0 + d_i)``, m.
        e_v: (N, 3) own velocity errors ``e_i^v = v_i − v_0``, m/s.
        slot_e_p: (N, K, 3) the neighbours' ``e_j^p``, m; anything (NaN too) where the slot
            weight is 0.
        slot_e_v: (N, K, 3) the neighbours' ``e_j^v``, m/s; anything where the weight is 0.
        slot_weight: (N, K) ``a_ij ≥ 0`` per slot (0 for an empty slot).
        h: (N,) leader weights ``h_i ≥ 0`` (:func:`uav_env.control.topology.leader_weights`).
        cfg: k1f, k2f.
        check: validate the inputs.

    Returns:
        (N, 3) force, m/s².

    Raises:
        ValueError: bad shapes, non-finite errors in a weighted slot, negative or non-finite
            weights (named).
    """
    if check:
        ep = check_rows(e_p, "e_p")
        n = ep.shape[0]
        ev = check_rows(e_v, "e_v", n)
        sp = check_slots(slot_e_p, "slot_e_p", n)
        sv = check_slots(slot_e_v, "slot_e_v", n, sp.shape[1])
        w = check_weights(slot_weight, "slot_weight", sp.shape[:2])
        hh = check_weights(h, "h", (n,))
        _, (sp, sv) = valid_slots(w > 0.0, (sp, sv), ("slot_e_p", "slot_e_v"), strict=True)
    else:
        ep, ev = np.asarray(e_p), np.asarray(e_v)
        sp, sv = np.asarray(slot_e_p), np.asarray(slot_e_v)
        w, hh = np.asarray(slot_weight), np.asarray(h)
    sum_p = np.einsum("nk,nkc->nc", w, ep[:, None, :] - sp)  # Σ_j a_ij (e_i^p − e_j^p)
    sum_v = np.einsum("nk,nkc->nc", w, ev[:, None, :] - sv)  # Σ_j a_ij (e_i^v − e_j^v)
    hc = hh[:, None]
    return np.asarray(-cfg.k1f * sum_p - cfg.k2f * sum_v - cfg.k1f * hc * ep - cfg.k2f * hc * ev)


def consensus_force(
    e_p: npt.ArrayLike,
    e_v: npt.ArrayLike,
    adjacency: npt.ArrayLike,
    h: npt.ArrayLike,
    cfg: ControllerConfig,
    *,
    check: bool = True,
) -> FloatArray:
    """Formation consensus force of every UAV over all pairs: :func:`consensus_force_slots`
    with UAV j in slot j of every row, i.e. ``−k1f (L + H) e^p − k2f (L + H) e^v``.

    Args:
        e_p: (N, 3) position errors ``p_i − (p_0 + d_i)``, m.
        e_v: (N, 3) velocity errors ``v_i − v_0``, m/s.
        adjacency: (N, N) weights ``a_ij ≥ 0``: row i lists whom UAV i listens to; the
            diagonal is ignored (:func:`uav_env.control.topology.adjacency`).
        h: (N,) leader weights ``h_i ≥ 0`` (the diagonal of ``H``).
        cfg: k1f, k2f.
        check: validate the inputs.

    Returns:
        (N, 3) force, m/s².

    Raises:
        ValueError: bad shapes, negative or non-finite weights.
    """
    if check:
        ep = check_rows(e_p, "e_p")
        n = ep.shape[0]
        ev = check_rows(e_v, "e_v", n)
        a = check_weights(adjacency, "adjacency", (n, n))
        hh = check_weights(h, "h", (n,))
    else:
        ep, ev, a, hh = np.asarray(e_p), np.asarray(e_v), np.asarray(adjacency), np.asarray(h)
        n = ep.shape[0]
    a = a.copy()
    np.fill_diagonal(a, 0.0)
    slot_e_p = np.broadcast_to(ep[None, :, :], (n, n, 3))
    slot_e_v = np.broadcast_to(ev[None, :, :], (n, n, 3))
    return consensus_force_slots(ep, ev, slot_e_p, slot_e_v, a, hh, cfg, check=False)


__all__ = [
    "apf_gradient_force",
    "apf_potential",
    "barrier_force",
    "barrier_force_slots",
    "consensus_force",
    "consensus_force_slots",
    "obstacle_force",
    "velocity_adaptive_gain",
]
