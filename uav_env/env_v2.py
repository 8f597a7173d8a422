"""``UAVFormationEnvV2``: the environment of ``urban_formation_v2``, a task a learner can win.

The scene, world, leader, dynamics, sensing and observations are ``urban_formation_v1``'s
(:class:`uav_env.env.UAVFormationEnv`, unchanged); v2 changes the reward and what a collision
does (:mod:`uav_env.task.rewards_v2`, the ``task`` group, docs/model.md §7.5).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uav_env.env import BoolArray, FloatArray, UAVFormationEnv
from uav_env.sim.sensing import Sensing
from uav_env.task.rewards import total_reward
from uav_env.task.rewards_v2 import advance_arc, task_terms

#: arc-length window around a UAV's last path position searched for its new one, m
#: (beyond ``task.progress_step``, the most it can move per step)
ARC_SEARCH = 5.0


class UAVFormationEnvV2(UAVFormationEnv):
    """``urban_formation_v1``'s formation mission with a return that orders behaviours.

    Everything of :class:`~uav_env.env.UAVFormationEnv` holds (its docstring is the
    specification of the action and observation spaces, the starting state and the
    arguments) except the rewards and the ends of an episode, which follow the ``task``
    group of the configuration (:class:`~uav_env.config.TaskConfig`).

    ## Rewards

    Per live UAV and step, the sum of :func:`uav_env.task.rewards_v2.task_terms`:

    * ``progress``: ``w_progress · (s_i(t) − s_i(t−1))``, where ``s_i`` is the UAV's own
      position along the global path — the arc length of the path point closest to
      ``p_i − d_i`` (where the leader would be were the UAV in its slot), counted at most
      ``task.ahead_max`` ahead of the leader and followed at most ``task.progress_step``
      per step. It telescopes: over an episode it sums to ``w_progress · (s_i(T) − s_i(0))``.
    * ``alive`` (``w_formation + w_proximity + w_control``) minus the formation penalty
      (saturating at ``task.formation_scale``), the proximity penalty (a ramp from r_u to
      δ_safe) and the control penalty: together in ``[0, alive]``.
    * ``collision``: ``−w_collision`` when the UAV collides or leaves the map.
    * ``goal``: on success, ``w_goal + alive · (max_cycles − t)`` for every live UAV.

    Ordering (docs/model.md §7.5, tested on ``paper_urban`` and random cities): the
    controller flying the mission scores more than hovering in place, which scores more
    than drifting into the nearest obstacle, which scores more than flying into it at once.

    ## Episode End

    * ``task.collision = "end_uav"`` (default): a colliding UAV's episode ends (terminated)
      and the others fly on; ``"end_team"``: every UAV's episode ends (terminated) at the
      first collision; ``"continue"``: the UAV is penalised every step in contact and flies
      on. A UAV farther than ``env.lost_margin`` outside the map box is lost: penalised,
      terminated. ``env.terminate_on_collision`` is not used.
    * Success (every live UAV terminates) and truncation are v1's.

    Every step's ``infos[agent]`` has v1's keys and ``success`` (the mission succeeded this
    step).

    ## Version History

    * v2: the reward of docs/model.md §7.5 (per-UAV progress along the path, bounded
      shaping with an alive reward, a success credit for the steps saved), collision
      semantics as ``task.collision``, ``success`` in the infos.
    * v1, v0: see :class:`~uav_env.env.UAVFormationEnv`.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012 - PettingZoo convention
        **UAVFormationEnv.metadata,
        "name": "urban_formation_v2",
    }

    def _reset_task(self) -> None:
        leader = self.leader
        s0 = leader.arc_position
        window = (s0 - ARC_SEARCH, s0 + ARC_SEARCH + self.config.task.ahead_max)
        self._s: FloatArray = leader.path.arc_positions(self._p - self._offsets, window)
        self._success = False

    def _task_step(
        self, e_norm: FloatArray, progress: float, sensed: Sensing, u: FloatArray, success: bool
    ) -> tuple[FloatArray, BoolArray]:
        task, alive, leader = self.config.task, self._alive, self.leader
        window = (float(self._s.min()) - ARC_SEARCH, float(self._s.max()) + ARC_SEARCH)
        seen = leader.path.arc_positions(self._p - self._offsets, window)
        s_new = advance_arc(self._s, seen, leader.arc_position + task.ahead_max, task)
        ds = np.where(alive, s_new - self._s, 0.0)
        self._s = np.where(alive, s_new, self._s)
        hit, lost = sensed.collided, sensed.lost
        dies = lost if task.collision == "continue" else hit | lost
        if task.collision == "end_team" and (hit & alive).any():
            dies = alive.copy()
        terms = task_terms(
            ds, e_norm, sensed.min_obstacle, hit | lost, u, success,
            self.max_cycles - self._steps, task, self.config.safety, self.config.dynamics.u_max,
        )  # fmt: skip
        self._terms = terms
        self._success = success
        return total_reward(terms, check=False), dies

    def _infos(
        self, e_norm: FloatArray, sensed: Sensing, *, truncated: bool
    ) -> list[dict[str, Any]]:
        infos = super()._infos(e_norm, sensed, truncated=truncated)
        for info in infos:
            info["success"] = self._success
        return infos


raw_env = UAVFormationEnvV2
"""The raw (unwrapped) environment class; it is natively parallel."""


def parallel_env(**kwargs: Any) -> UAVFormationEnvV2:
    """The parallel environment; keyword arguments as :class:`UAVFormationEnv`."""
    return UAVFormationEnvV2(**kwargs)


def env(**kwargs: Any) -> Any:
    """The AEC version: ``parallel_to_aec`` (order-enforcing) of :func:`parallel_env`."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(UAVFormationEnvV2(**kwargs))


__all__ = ["UAVFormationEnvV2", "env", "parallel_env", "raw_env"]
