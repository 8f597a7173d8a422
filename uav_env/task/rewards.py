"""Per-agent reward terms of ``urban_formation_v1`` (weights in :class:`RewardConfig`).

Every term is an (N,) array, one value per follower; the reward is their sum. Signs: the
progress and goal terms are ≥ 0, every other term is ≤ 0.

====================  =========================================================================
term                  value for agent i
====================  =========================================================================
``formation``         ``−w_formation · ‖e_i^p‖``  (m)
``progress``          ``w_progress · Δs_leader``  (the leader's arc-length progress this step, m;
                      shared by every agent, negative when the leader moves back)
``proximity``         ``−w_proximity · clip((r_u − d_i)/(r_u − δ_safe), 0, 1)``, ``d_i`` the
                      distance to the nearest obstacle surface: 0 outside ``r_u``, −w at
                      ``δ_safe`` and closer
``collision``         ``−w_collision`` if agent i collided this step, else 0
``control``           ``−w_control · ‖u_i‖² / u_max²``
``goal``              ``w_goal`` for every agent when the mission ends at the goal, else 0
====================  =========================================================================
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from uav_env.config import RewardConfig, SafetyConfig

FloatArray = npt.NDArray[np.float64]

TERMS: tuple[str, ...] = ("formation", "progress", "proximity", "collision", "control", "goal")


def reward_terms(
    e_p_norm: npt.ArrayLike,
    progress: float | npt.NDArray[np.float64],
    min_obs_dist: npt.ArrayLike,
    collided: npt.ArrayLike,
    u: npt.ArrayLike,
    reached_goal: bool | npt.NDArray[np.bool_],
    cfg: RewardConfig,
    safety: SafetyConfig,
    u_max: float,
    *,
    check: bool = True,
) -> dict[str, FloatArray]:
    """The reward terms of every agent (see the module table).

    Args:
        e_p_norm: (N,) formation error norms ‖e_i^p‖, m, ≥ 0.
        progress: leader arc-length progress this step, m.
        min_obs_dist: (N,) distance to the nearest obstacle surface, m (``inf`` if none
            sensed; negative inside).
        collided: (N,) bool, collision this step.
        u: (N, 3) applied control accelerations, m/s².
        reached_goal: whether the mission ended at the goal this step.
        cfg: weights.
        safety: ``r_u`` and ``δ_safe`` of the proximity ramp.
        u_max: acceleration bound, m/s², > 0.
        check: validate the inputs; ``False`` for float64 / bool arrays of the documented
            shapes and values (the env's step), or of B teams at once: (B, N) per-UAV arrays,
            ``u`` (B, N, 3), ``progress`` and ``reached_goal`` (B,) (the vector env's).

    Returns:
        Mapping of :data:`TERMS` to (N,) float64 arrays.

    Raises:
        ValueError: shapes inconsistent, NaN values, ``u_max ≤ 0`` or ``r_u ≤ δ_safe``.
    """
    if check:
        if np.ndim(progress) or np.ndim(reached_goal):
            raise ValueError(
                "progress, reached_goal: a checked call takes one team (numbers); B teams "
                "at once are passed with check=False"
            )
        _check_reward_inputs(e_p_norm, float(progress), min_obs_dist, collided, u, safety, u_max)
    e = np.asarray(e_p_norm, dtype=np.float64)
    d = np.asarray(min_obs_dist, dtype=np.float64)
    c = np.asarray(collided)
    ua = np.asarray(u, dtype=np.float64)
    ramp = ((safety.r_u - d) / (safety.r_u - safety.delta_safe)).clip(0.0, 1.0)
    # per team: a number (one team) or a (B,) array (B teams), spread over its N UAVs
    if e.ndim == 1:
        team_progress = np.full(e.shape, cfg.w_progress * float(progress))
        team_goal = np.full(e.shape, cfg.w_goal if reached_goal else 0.0)
    else:
        team_progress = np.broadcast_to(
            cfg.w_progress * np.asarray(progress, dtype=np.float64)[:, None], e.shape
        ).copy()
        team_goal = np.broadcast_to(
            np.where(np.asarray(reached_goal)[:, None], cfg.w_goal, 0.0), e.shape
        ).copy()
    return {
        "formation": -cfg.w_formation * e,
        "progress": team_progress,
        "proximity": -cfg.w_proximity * ramp,
        "collision": -cfg.w_collision * c.astype(np.float64),
        "control": -cfg.w_control * np.einsum("...j,...j->...", ua, ua) / u_max**2,
        "goal": team_goal,
    }


def _check_reward_inputs(
    e_p_norm: npt.ArrayLike,
    progress: float,
    min_obs_dist: npt.ArrayLike,
    collided: npt.ArrayLike,
    u: npt.ArrayLike,
    safety: SafetyConfig,
    u_max: float,
) -> None:
    """``ValueError`` naming the first input of :func:`reward_terms` that is wrong."""
    e = np.asarray(e_p_norm, dtype=np.float64)
    if e.ndim != 1:
        raise ValueError(f"e_p_norm: expected shape (N,), got {e.shape}")
    n = e.shape[0]
    if not np.all(np.isfinite(e)) or np.any(e < 0.0):
        raise ValueError("e_p_norm: must be finite and ≥ 0")
    d = np.asarray(min_obs_dist, dtype=np.float64)
    if d.shape != (n,):
        raise ValueError(f"min_obs_dist: expected shape ({n},), got {d.shape}")
    if np.any(np.isnan(d)):
        raise ValueError("min_obs_dist: contains NaN")
    c = np.asarray(collided)
    if c.shape != (n,) or c.dtype != np.bool_:
        raise ValueError(f"collided: expected a ({n},) bool array, got {c.shape} {c.dtype}")
    ua = np.asarray(u, dtype=np.float64)
    if ua.shape != (n, 3) or not np.all(np.isfinite(ua)):
        raise ValueError(f"u: expected a finite ({n}, 3) array, got {ua.shape}")
    if not math.isfinite(progress):
        raise ValueError(f"progress: must be finite, got {progress!r}")
    if not (math.isfinite(u_max) and u_max > 0.0):
        raise ValueError(f"u_max: must be a finite number > 0, got {u_max!r}")
    if safety.r_u <= safety.delta_safe:
        raise ValueError(f"safety.r_u: {safety.r_u} must exceed delta_safe {safety.delta_safe}")


def total_reward(terms: dict[str, FloatArray], *, check: bool = True) -> FloatArray:
    """(N,) sum of the terms, added in order (as ``np.sum(axis=0)`` adds the rows of their
    stack, without building it).

    Args:
        terms: the terms, each (N,).
        check: validate them; ``False`` for non-empty float64 terms of one shape.

    Raises:
        ValueError: no terms, or terms of different shapes.
    """
    if check:
        if not terms:
            raise ValueError("terms: empty")
        terms = {k: np.asarray(t, dtype=np.float64) for k, t in terms.items()}
        shape = next(iter(terms.values())).shape
        for name, a in terms.items():
            if a.shape != shape:
                raise ValueError(f"terms[{name!r}]: shape {a.shape} differs from {shape}")
    arrays = iter(terms.values())
    total = np.array(next(arrays), dtype=np.float64)
    for a in arrays:
        total += a
    return total


__all__ = ["TERMS", "reward_terms", "total_reward"]
