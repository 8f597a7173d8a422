"""Per-agent reward terms of ``urban_formation_v2`` (weights in :class:`TaskConfig`;
docs/model.md §7.5).

Every term is an (N,) array; a live UAV's reward is their sum.

====================  =========================================================================
term                  value for UAV i
====================  =========================================================================
``progress``          ``w_progress · (s_i(t) − s_i(t−1))``: the UAV's own progress along the
                      global path (:func:`advance_arc`), a potential difference that
                      telescopes to ``w_progress · (s_i(T) − s_i(0))`` over an episode
``alive``             ``alive = w_formation + w_proximity + w_control`` (the penalties' bound)
``formation``         ``−w_formation · min(‖e_i^p‖ / formation_scale, 1)``
``proximity``         ``−w_proximity · clip((r_u − d_i)/(r_u − δ_safe), 0, 1)``
``control``           ``−w_control · ‖u_i‖² / u_max²``  (≤ w_control: ``u`` is saturated)
``collision``         ``−w_collision`` if UAV i is penalised this step (a collision, or leaving
                      the map), else 0
``goal``              ``w_goal + alive · steps_left`` for every live UAV when the mission
                      succeeds (the alive reward of the steps success saves), else 0
====================  =========================================================================

``alive + formation + proximity + control`` lies in ``[0, alive]`` every step: flying on is
never worse than ending the episode, and a success is never worse than flying on to the
time limit.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from uav_env.config import SafetyConfig, TaskConfig

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

TERMS: tuple[str, ...] = (
    "progress",
    "alive",
    "formation",
    "proximity",
    "control",
    "collision",
    "goal",
)


def advance_arc(
    s_prev: FloatArray, s_seen: FloatArray, s_cap: float | FloatArray, cfg: TaskConfig
) -> FloatArray:
    """Each UAV's path position after a step: the arc length it is seen at, capped at
    ``s_cap`` and followed at most ``cfg.progress_step`` per step.

    Args:
        s_prev: (N,) path positions of the previous step, m (or (B, N) of B teams).
        s_seen: (N,) arc length of the path point closest to ``p_i − d_i`` (where the
            leader would be were the UAV in its slot), m.
        s_cap: the leader's arc length plus ``cfg.ahead_max``, m (B teams: (B, 1)):
            progress ahead of the formation counts for nothing.
        cfg: ``progress_step`` and the rest of the task.

    Returns:
        (N,) (or (B, N)) new path positions, m; ``|s − s_prev| ≤ progress_step``.
    """
    step = cfg.progress_step
    return np.clip(np.minimum(s_seen, s_cap), s_prev - step, s_prev + step)


def task_terms(
    ds: FloatArray,
    e_p_norm: FloatArray,
    min_obs_dist: FloatArray,
    penalised: BoolArray,
    u: FloatArray,
    success: bool | BoolArray,
    steps_left: int | npt.NDArray[np.int64],
    cfg: TaskConfig,
    safety: SafetyConfig,
    u_max: float,
) -> dict[str, FloatArray]:
    """The reward terms of every UAV (see the module table).

    Every array may carry a leading team axis B: ``success`` and ``steps_left`` are then
    (B, 1), the others (B, N) and (B, N, 3); the terms are (B, N), each team's the same as
    alone.

    Args:
        ds: (N,) progress of each UAV's path position this step, m (:func:`advance_arc`).
        e_p_norm: (N,) formation error norms, m.
        min_obs_dist: (N,) distance to the nearest obstacle surface, m (``inf`` if none).
        penalised: (N,) whether UAV i pays the collision penalty this step.
        u: (N, 3) applied (saturated) accelerations, m/s².
        success: the mission succeeded this step.
        steps_left: steps from this one to the time limit, ≥ 0.
        cfg: the task's weights.
        safety: ``r_u`` and ``δ_safe`` of the proximity ramp.
        u_max: the acceleration bound, m/s².

    Returns:
        Mapping of :data:`TERMS` to (N,) float64 arrays.
    """
    shape = ds.shape
    ramp = ((safety.r_u - min_obs_dist) / (safety.r_u - safety.delta_safe)).clip(0.0, 1.0)
    if np.ndim(success) == 0:
        goal: float | FloatArray = cfg.w_goal + cfg.alive * steps_left if success else 0.0
    else:
        goal = np.where(success, cfg.w_goal + cfg.alive * np.asarray(steps_left), 0.0)
    return {
        "progress": cfg.w_progress * ds,
        "alive": np.full(shape, cfg.alive),
        "formation": -cfg.w_formation * np.minimum(e_p_norm / cfg.formation_scale, 1.0),
        "proximity": -cfg.w_proximity * ramp,
        "control": -cfg.w_control * np.einsum("...j,...j->...", u, u) / u_max**2,
        "collision": -cfg.w_collision * penalised.astype(np.float64),
        "goal": np.broadcast_to(goal, shape).astype(np.float64),
    }


__all__ = ["TERMS", "advance_arc", "task_terms"]
