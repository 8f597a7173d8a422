"""Force laws of the local cooperative controller (docs/model.md §3, paper §3.2).

Shared by the env's virtual leader (:mod:`uav_env.guidance.leader`) and the scripted
baseline, so each law lives once. All functions are pure and vectorised over the N UAVs;
inputs and outputs are world frame, SI units; forces are accelerations (m/s², unit mass).

* :func:`obstacle_force` — improved APF with goal-attraction factor and velocity-adaptive gain
  **[reconstruction]** (docs/model.md §3.2): for ``0 < ρ_o = ‖p − p_o‖ ≤ r_u``::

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
  ``U_c = ½ k1c / (‖p_ji‖ − r_s)²`` **[reconstruction]**, capped.
* :func:`consensus_force` — second-order consensus on the formation errors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from uav_env.config import ControllerConfig, Validated, param

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class ForceNumerics(Validated):
    """Numerical guards of the force laws (not in the paper; to move into ``config.py``)."""

    rho_min: float = param(
        0.05,
        doc="obstacle distances below this are clamped to it so −∇U_o stays finite",
        symbol="ρ_min",
        unit="m",
        eq="§3.2.2",
        lo=0.0,
        lo_open=True,
    )


DEFAULT_NUMERICS = ForceNumerics()


def _rows(x: npt.ArrayLike, name: str, n: int | None = None) -> FloatArray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name}: expected shape (N, 3), got {a.shape}")
    if n is not None and a.shape[0] != n:
        raise ValueError(f"{name}: expected {n} rows, got {a.shape[0]}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or inf")
    return a


def _positive(value: float, name: str) -> float:
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")
    return float(value)


def velocity_adaptive_gain(obs_speed: npt.ArrayLike, k2o: float, k3o: float) -> FloatArray:
    """``k1o = k2o (1 + k3o exp(−1/(1 + ‖v_o‖)))`` (docs/model.md §3.2), elementwise over
    speeds, m/s."""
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
    rho_min: float = DEFAULT_NUMERICS.rho_min,
) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """``Σ_o −∇U_o`` over the sensed points, without damping.

    Args:
        p: (N, 3) positions, m.
        obs_points: (N, K, 3) obstacle points, m (NaN allowed where masked).
        obs_vel: (N, K, 3) obstacle velocities, m/s (NaN allowed where masked).
        obs_mask: (N, K) bool, True for a valid point.
        goal: (3,) goal, m.
        k2o, k3o, n: gains; r_u: influence radius, m; rho_min: distance clamp, m.

    Returns:
        ``(force, count)``: (N, 3) force, m/s², and (N,) number of points that acted
        (valid and with ``ρ_o ≤ r_u``).

    Raises:
        ValueError: shapes inconsistent, non-finite positions or goal, bad radius.
    """
    pa, pts, vel, mask, g = _check_apf_inputs(p, obs_points, obs_vel, obs_mask, goal)
    r_u = _positive(r_u, "r_u")
    rho_min = _positive(rho_min, "rho_min")
    return _apf_unchecked(pa, pts, vel, mask, g, k2o, k3o, n, r_u, rho_min)


def _check_apf_inputs(
    p: npt.ArrayLike,
    obs_points: npt.ArrayLike,
    obs_vel: npt.ArrayLike,
    obs_mask: npt.ArrayLike,
    goal: npt.ArrayLike,
) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray, FloatArray]:
    """The inputs of :func:`apf_gradient_force` as arrays, checked (ValueError naming them)."""
    pa = _rows(p, "p")
    n_uav = pa.shape[0]
    pts = np.asarray(obs_points, dtype=np.float64)
    vel = np.asarray(obs_vel, dtype=np.float64)
    mask = np.asarray(obs_mask)
    if pts.ndim != 3 or pts.shape[0] != n_uav or pts.shape[2] != 3:
        raise ValueError(f"obs_points: expected shape ({n_uav}, K, 3), got {pts.shape}")
    if vel.shape != pts.shape:
        raise ValueError(f"obs_vel: expected shape {pts.shape}, got {vel.shape}")
    if mask.shape != pts.shape[:2]:
        raise ValueError(f"obs_mask: expected shape {pts.shape[:2]}, got {mask.shape}")
    if mask.dtype != np.bool_:
        raise ValueError(f"obs_mask: expected a bool array, got dtype {mask.dtype}")
    g = np.asarray(goal, dtype=np.float64)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ValueError(f"goal: expected a finite (3,) vector, got shape {g.shape}")
    return pa, pts, vel, mask, g


def _apf_unchecked(
    pa: FloatArray,
    pts: FloatArray,
    vel: FloatArray,
    mask: BoolArray,
    g: FloatArray,
    k2o: float,
    k3o: float,
    n: float,
    r_u: float,
    rho_min: float,
) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """:func:`apf_gradient_force` on inputs already checked by :func:`_check_apf_inputs`."""
    valid = mask & np.all(np.isfinite(pts), axis=2) & np.all(np.isfinite(vel), axis=2)
    pts = np.where(valid[..., None], pts, 0.0)
    vel = np.where(valid[..., None], vel, 0.0)

    diff = pa[:, None, :] - pts  # (N, K, 3)  p − p_o
    rho_raw = np.linalg.norm(diff, axis=2)
    active = valid & (rho_raw <= r_u)
    rho = np.maximum(rho_raw, rho_min)
    unit = np.divide(
        diff, rho_raw[..., None], out=np.zeros_like(diff), where=rho_raw[..., None] > 0.0
    )
    k1o = velocity_adaptive_gain(np.linalg.norm(vel, axis=2), k2o, k3o)  # (N, K)
    gap = np.where(active, np.maximum(1.0 / rho - 1.0 / r_u, 0.0), 0.0)  # (N, K)

    to_goal = pa - g  # (N, 3)
    rho_g = np.linalg.norm(to_goal, axis=1)  # (N,)
    at_goal = rho_g <= 0.0
    safe_rho_g = np.where(at_goal, 1.0, rho_g)
    goal_unit = np.where(at_goal[:, None], 0.0, to_goal / safe_rho_g[:, None])
    pow_n = np.where(at_goal, 0.0 if n > 0 else 1.0, safe_rho_g**n)  # ρ_g^n
    pow_n1 = np.where(at_goal, 0.0, safe_rho_g ** (n - 1.0))  # ρ_g^(n−1), 0 at the goal

    # repulsive magnitude along unit(p − p_o): k1o gap ρ_g^n / ρ²
    rep = (k1o * gap / rho**2)[..., None] * unit  # (N, K, 3)
    rep_sum = rep.sum(axis=1) * pow_n[:, None]
    att_mag = (0.5 * n * k1o * gap**2).sum(axis=1) * pow_n1  # (N,)
    force = rep_sum - att_mag[:, None] * goal_unit
    return np.asarray(force), active.sum(axis=1).astype(np.int64)


def _apf_one(
    p: FloatArray,
    pts: FloatArray,
    vel: FloatArray,
    mask: BoolArray,
    g: FloatArray,
    k2o: float,
    k3o: float,
    n: float,
    r_u: float,
    rho_min: float,
) -> tuple[FloatArray, int]:
    """:func:`apf_gradient_force` of a single position (the virtual leader's case), fast.

    The same arithmetic as :func:`_apf_unchecked` in the same order on the same contiguous
    arrays, so the result equals the general path (tested on random inputs); only the (N,)
    goal-distance terms become Python scalars and the (N,)-shaped ``where`` guards become
    branches, which is where the general path spends most of its time for N = 1. The
    powers ``ρ_g^n`` stay NumPy array powers: NumPy's SIMD ``power`` rounds differently from
    ``math.pow``.

    Args:
        p: (3,) position, m.
        pts: (K, 3) obstacle points, m, all finite (masked ones anywhere).
        vel: (K, 3) obstacle velocities, m/s, all finite.
        mask: (K,) bool, True for a valid point.
        g: (3,) goal, m.
        k2o, k3o, n, r_u, rho_min: as :func:`apf_gradient_force` (already checked).

    Returns:
        ``(force, count)``: (3,) force, m/s², and the number of points that acted. With no
        point acting the force is exactly zero (the general path may give ``-0.0`` there).
    """
    diff = p - pts  # (K, 3)  p − p_o
    # ‖·‖ as np.linalg.norm(axis=1) computes it (same ufuncs, same order)
    rho_raw = np.sqrt(np.add.reduce(diff * diff, axis=1))
    active = mask & (rho_raw <= r_u)
    count = int(np.count_nonzero(active))
    if count == 0:  # nothing within r_u: every term below is multiplied by gap = 0
        return np.zeros(3), 0
    rho = np.maximum(rho_raw, rho_min)
    if rho_raw.all():  # the usual case: no obstacle point exactly at p
        unit = diff / rho_raw[:, None]
    else:
        unit = np.divide(
            diff, rho_raw[:, None], out=np.zeros_like(diff), where=rho_raw[:, None] > 0
        )
    k1o = velocity_adaptive_gain(np.sqrt(np.add.reduce(vel * vel, axis=1)), k2o, k3o)  # (K,)
    gap = np.where(active, np.maximum(1.0 / rho - 1.0 / r_u, 0.0), 0.0)  # (K,)

    to_goal = p - g
    x, y, z = to_goal.tolist()
    rho_g = math.sqrt(x * x + y * y + z * z)  # = the reduce-based norm for three squares
    if rho_g <= 0.0:  # at the goal
        goal_unit = np.zeros(3)
        pow_n = 0.0 if n > 0 else 1.0
        pow_n1 = 0.0
    else:
        goal_unit = to_goal / rho_g
        rho_g_arr = np.array([rho_g])
        pow_n = float((rho_g_arr**n)[0])
        pow_n1 = float((rho_g_arr ** (n - 1.0))[0])

    rep = (k1o * gap / rho**2)[:, None] * unit  # (K, 3)
    rep_sum = rep.sum(axis=0) * pow_n
    att_mag = float((0.5 * n * k1o * gap**2).sum()) * pow_n1
    return np.asarray(rep_sum - att_mag * goal_unit), count


def obstacle_force(
    p: npt.ArrayLike,
    v: npt.ArrayLike,
    obs_points: npt.ArrayLike,
    obs_vel: npt.ArrayLike,
    obs_mask: npt.ArrayLike,
    goal: npt.ArrayLike,
    cfg: ControllerConfig,
    r_u: float,
    numerics: ForceNumerics = DEFAULT_NUMERICS,
) -> FloatArray:
    """Improved-APF obstacle force ``Σ_o F_io^o = Σ_o (−∇U_o − k4o v_i)`` of every UAV.

    Args:
        p: (N, 3) UAV positions, m, world frame.
        v: (N, 3) UAV velocities, m/s.
        obs_points: (N, K, 3) sensed closest obstacle points (one per obstacle), m; entries
            where ``obs_mask`` is False are ignored (may be NaN).
        obs_vel: (N, K, 3) velocities of those obstacles, m/s.
        obs_mask: (N, K) bool, True where the point is valid.
        goal: (3,) goal g of the goal-attraction factor, m.
        cfg: gains k2o, k3o, k4o, n.
        r_u: influence radius (sensing radius), m; points farther than it do not act.
        numerics: distance clamp ``rho_min``.

    Returns:
        (N, 3) force, m/s²; zero for a UAV with no valid point within ``r_u``.

    Raises:
        ValueError: inconsistent shapes or non-finite inputs (named).
    """
    va = _rows(v, "v")
    force, count = apf_gradient_force(
        p,
        obs_points,
        obs_vel,
        obs_mask,
        goal,
        k2o=cfg.k2o,
        k3o=cfg.k3o,
        n=cfg.n,
        r_u=r_u,
        rho_min=numerics.rho_min,
    )
    if va.shape != force.shape:
        raise ValueError(f"v: expected shape {force.shape}, got {va.shape}")
    return np.asarray(force - cfg.k4o * count[:, None] * va)


def barrier_force(
    p: npt.ArrayLike, v: npt.ArrayLike, cfg: ControllerConfig, r_s: float
) -> FloatArray:
    """Inter-UAV spring-damper barrier ``Σ_{j≠i} F_ji^c`` of every UAV (docs/model.md §3.1).

    For each pair within ``cfg.r_interact`` (``p_ji = p_i − p_j``, ``d = ‖p_ji‖``)::

        F_ji^c = min(k1c / (d − r_s)³, cap) · p_ji / d − k2c (v_i − v_j)

    and ``cap`` (``cfg.barrier_cap``) when ``d ≤ r_s``, so the force stays finite if the
    safety distance is ever violated. The cap is per pair, so the spring part keeps Newton's
    third law (``F_ij = −F_ji``) and the forces of all UAVs sum to zero. Coincident UAVs
    (``d = 0``) exert no spring force on each other (no direction).

    Args:
        p: (N, 3) positions, m.
        v: (N, 3) velocities, m/s.
        cfg: k1c, k2c, r_interact, barrier_cap.
        r_s: inter-UAV safety distance, m, ≥ 0 and < ``cfg.r_interact``.

    Returns:
        (N, 3) force, m/s².

    Raises:
        ValueError: bad shapes, non-finite input or ``r_s`` out of range.
    """
    pa = _rows(p, "p")
    va = _rows(v, "v", pa.shape[0])
    if not (math.isfinite(r_s) and 0.0 <= r_s < cfg.r_interact):
        raise ValueError(f"r_s: must be in [0, r_interact={cfg.r_interact}), got {r_s!r}")
    diff = pa[:, None, :] - pa[None, :, :]  # (N, N, 3): p_i − p_j
    d = np.linalg.norm(diff, axis=2)
    n = pa.shape[0]
    pair = (d <= cfg.r_interact) & ~np.eye(n, dtype=bool)
    gap = d - r_s
    safe_gap = np.where(gap > 0.0, gap, 1.0)
    mag = np.where(gap > 0.0, np.minimum(cfg.k1c / safe_gap**3, cfg.barrier_cap), cfg.barrier_cap)
    mag = np.where(pair, mag, 0.0)
    unit = np.divide(diff, d[..., None], out=np.zeros_like(diff), where=d[..., None] > 0.0)
    spring = (mag[..., None] * unit).sum(axis=1)
    dv = va[:, None, :] - va[None, :, :]
    damper = -cfg.k2c * (pair[..., None] * dv).sum(axis=1)
    return np.asarray(spring + damper)


def consensus_force(
    e_p: npt.ArrayLike, e_v: npt.ArrayLike, adjacency: npt.ArrayLike, cfg: ControllerConfig
) -> FloatArray:
    """Formation consensus force ``F_i^f`` of every UAV (docs/model.md §3.3)::

        F_i^f = −k1f Σ_j a_ij (e_i^p − e_j^p) − k2f Σ_j a_ij (e_i^v − e_j^v)
                − k1f a_i0 e_i^p − k2f a_i0 e_i^v

    i.e. ``−k1f (L + a_i0 I) e^p − k2f (L + a_i0 I) e^v`` with ``L`` the graph Laplacian.

    Args:
        e_p: (N, 3) position errors ``p_i − (p_0 + d_i)``, m.
        e_v: (N, 3) velocity errors ``v_i − v_0``, m/s.
        adjacency: (N, N) weights ``a_ij ≥ 0`` (diagonal ignored).
        cfg: k1f, k2f, a_i0.

    Returns:
        (N, 3) force, m/s².

    Raises:
        ValueError: bad shapes, negative or non-finite weights.
    """
    ep = _rows(e_p, "e_p")
    n = ep.shape[0]
    ev = _rows(e_v, "e_v", n)
    a = np.asarray(adjacency, dtype=np.float64)
    if a.shape != (n, n):
        raise ValueError(f"adjacency: expected shape ({n}, {n}), got {a.shape}")
    if not np.all(np.isfinite(a)) or np.any(a < 0.0):
        raise ValueError("adjacency: weights must be finite and ≥ 0")
    a = a.copy()
    np.fill_diagonal(a, 0.0)
    lap = np.diag(a.sum(axis=1)) - a + cfg.a_i0 * np.eye(n)
    return np.asarray(-cfg.k1f * (lap @ ep) - cfg.k2f * (lap @ ev))


__all__ = [
    "DEFAULT_NUMERICS",
    "ForceNumerics",
    "apf_gradient_force",
    "apf_potential",
    "barrier_force",
    "consensus_force",
    "obstacle_force",
    "velocity_adaptive_gain",
]
