"""How a mission ends: the one definition of *arrived* and of *trapped* (docs/model.md §6.1).

The simulation core (:class:`uav_env.core.MissionBatch`) ends a mission with these rules
while it flies, step by step, and :func:`uav_env.task.metrics.formation_summary` finds the
same steps in a recorded trajectory afterwards, with the same functions on the same numbers.
So an episode whose summary says ``success`` has ended at the step it arrived, and one that
says ``trapped`` has ended where it was found trapped (``tests/task/test_outcome.py``).

With ``p_0`` the leader, ``d_i`` UAV i's offset, ``e_i = p_i − (p_0 + d_i)`` its formation
error and ``g`` the goal, UAV i's distance to its slot at the goal is
``‖e_i + p_0 − g‖ = ‖p_i − (g + d_i)‖``.

* **Arrived** at a step: the leader is within ``ε_goal`` of the goal and every flying UAV is
  within ``ε_goal`` of its slot (at least one flies).
* **Trapped** at step k (K = ``trap_window / Δt`` steps): k ≥ K, not arrived, the leader
  moved less than ``trap_progress`` from where it was at step k − K, the mean slot
  distance of the flying UAVs decreased by less than ``trap_progress`` since then, and the
  leader sensed no moving obstacle after step k − K (waiting for one is not being trapped:
  :func:`since_held`).

Every function is elementwise over leading axes ((B,) missions or (T,) steps), and the sums
over the N UAVs are the same NumPy reductions on rows of either, so the core's and the
summary's values are equal to the bit.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def norm3(x: FloatArray, y: FloatArray, z: FloatArray) -> FloatArray:
    """Euclidean norms of vectors given by their component arrays: ``√((x² + y²) + z²)``,
    equal to ``np.linalg.norm(stack([x, y, z], -1), axis=-1)`` and to
    :meth:`uav_env.guidance.leader.LeaderBatch.goal_distances`.

    Summing whole component planes avoids NumPy's slow reduction over a length-3 last axis
    (one inner-loop call per vector), which dominated the episode summary for large N.
    """
    return np.asarray(np.sqrt((x * x + y * y) + z * z))


def norms(v: FloatArray) -> FloatArray:
    """``‖v‖`` over the last axis of a (..., 3) array (:func:`norm3` of its components)."""
    return norm3(v[..., 0], v[..., 1], v[..., 2])


def distances(a: FloatArray, b: FloatArray) -> FloatArray:
    """``‖a − b‖`` over the last axis of two (..., 3) arrays, m."""
    return norms(a - b)


def slot_distances(e_p: FloatArray, leader_p: FloatArray, goal: FloatArray) -> FloatArray:
    """(..., N) each UAV's distance to its slot at the goal, ``‖e_i + p_0 − g‖``, m.

    Args:
        e_p: (..., N, 3) formation errors, m.
        leader_p: (..., 3) leader positions, m.
        goal: (3,) or (..., 3) the goal, m.
    """
    return norms(e_p + (leader_p - goal)[..., None, :])


def flying_mean(values: FloatArray, alive: BoolArray) -> FloatArray:
    """(...,) the mean of (..., N) ``values`` over the flying UAVs (``alive``), NaN where none
    flies."""
    count = np.add.reduce(alive, axis=-1, dtype=np.int64)
    total = np.add.reduce(np.where(alive, values, 0.0), axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(np.where(count > 0, total / np.maximum(count, 1), np.nan))


def arrived(
    leader_goal: FloatArray, slots: FloatArray, alive: BoolArray, eps_goal: float
) -> BoolArray:
    """(...,) whether the mission has arrived (module doc).

    Args:
        leader_goal: (...,) the leader's distance to the goal, m.
        slots: (..., N) the UAVs' distances to their slots at the goal, m.
        alive: (..., N) which UAVs fly.
        eps_goal: the goal tolerance ``ε_goal`` (``planner.eps_goal``), m.
    """
    every = np.all(~alive | (slots <= eps_goal), axis=-1)
    return np.asarray((leader_goal <= eps_goal) & every & alive.any(axis=-1))


#: what :func:`since_held` gives a step before the leader ever waited
NEVER_HELD = 1 << 40


def since_held(held: BoolArray) -> npt.NDArray[np.int64]:
    """(T,) steps since the last step at which ``held`` ((T,) bool: the leader sensed a
    moving obstacle) was True, 0 at such a step; :data:`NEVER_HELD` before the first."""
    k = np.arange(len(held), dtype=np.int64)
    last = np.maximum.accumulate(np.where(held, k, -NEVER_HELD))
    return np.asarray(np.minimum(k - last, NEVER_HELD))


def trap_steps(window: float, dt: float) -> int:
    """K, the steps of the trap window: ``round(window / dt)``, at least 1."""
    if not (math.isfinite(window) and window > 0.0 and math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"trap_steps: window and dt must be > 0, got {window!r} and {dt!r}")
    return max(1, round(window / dt))


def trapped(
    slots_then: FloatArray,
    slots_now: FloatArray,
    leader_then: FloatArray,
    leader_now: FloatArray,
    progress: float,
) -> BoolArray:
    """(...,) whether no progress was made over the window (module doc; the caller adds
    "k ≥ K" and "not arrived").

    Args:
        slots_then, slots_now: (...,) the flying UAVs' mean slot distance K steps ago and
            now, m (NaN: nobody flies, never trapped).
        leader_then, leader_now: (..., 3) the leader's positions then and now, m.
        progress: ``metrics.trap_progress``, m.
    """
    with np.errstate(invalid="ignore"):
        stalled = distances(leader_now, leader_then) < progress
        no_progress = slots_then - slots_now < progress
    return np.asarray(stalled & no_progress)


__all__ = [
    "NEVER_HELD",
    "arrived",
    "distances",
    "flying_mean",
    "norm3",
    "norms",
    "since_held",
    "slot_distances",
    "trap_steps",
    "trapped",
]
