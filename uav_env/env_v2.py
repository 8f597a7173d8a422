"""``UAVFormationEnvV2``: the environment of ``urban_formation_v2``, a task a learner can win.

The scene, world, leader, dynamics, sensing and observations are ``urban_formation_v1``'s
(:class:`uav_env.env.UAVFormationEnv`, unchanged); v2 changes the reward and what a collision
does (:mod:`uav_env.task.rewards_v2`, the ``task`` group, docs/model.md §7.5).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from uav_env.config import Config
from uav_env.core import MissionBatch
from uav_env.env import BoolArray, FloatArray, UAVFormationEnv
from uav_env.sim.sensing import Sensing, as_batch
from uav_env.task.rewards import total_reward
from uav_env.task.rewards_v2 import advance_arc, task_terms

#: arc-length window around a UAV's last path position searched for its new one, m
#: (beyond ``task.progress_step``, the most it can move per step)
ARC_SEARCH = 5.0


def slot_arcs(
    core: MissionBatch, rows: Sequence[int], lo: FloatArray, hi: FloatArray
) -> FloatArray:
    """(R, N) each UAV's path position in the missions ``rows``: the arc length of the path
    point closest to ``p_i − d_i``, searched in the mission's window ``[lo, hi]`` ((R,) each,
    m); missions on one path at once."""
    idx = list(rows)
    out = np.empty((len(idx), core.num_uavs))
    for js in core.groups(idx, "path"):
        missions = [idx[j] for j in js]
        path = core.leader(missions[0]).path
        q = core.p[missions] - core.offsets[missions]
        out[js] = path.project_windows(q, lo[js], hi[js])[2]
    return out


def reset_arcs(config: Config, core: MissionBatch, rows: Sequence[int]) -> FloatArray:
    """(R, N) the UAVs' first path positions in the missions ``rows`` (just reset)."""
    s0 = core.lead.s[list(rows)]
    return slot_arcs(core, rows, s0 - ARC_SEARCH, s0 + ARC_SEARCH + config.task.ahead_max)


def task_v2(
    config: Config,
    core: MissionBatch,
    rows: Sequence[int],
    s: FloatArray,
    e_norm: FloatArray,
    sensed: Sensing,
    u: FloatArray,
    success: BoolArray,
) -> tuple[FloatArray, dict[str, FloatArray], FloatArray, BoolArray]:
    """The ``urban_formation_v2`` step of the missions ``rows`` (R of them) just stepped.

    Args:
        config: the ``task``, ``safety`` and ``dynamics`` groups.
        core: the missions' state (positions, offsets, leaders, steps, alive).
        rows: the missions.
        s: (R, N) the UAVs' path positions before the step, m.
        e_norm: (R, N) formation error norms, m.
        sensed: the missions' sensing, with a leading axis over ``rows``.
        u: (R, N, 3) the applied accelerations, m/s².
        success: (R,) the missions that succeeded this step.

    Returns:
        ``(s, terms, reward, dies)``: the (R, N) new path positions, the (R, N) reward terms,
        their (R, N) sum and the (R, N) UAVs whose episodes end (collided or lost, by
        ``task.collision``).
    """
    task, idx = config.task, list(rows)
    alive = core.alive[idx]
    seen = slot_arcs(core, idx, s.min(axis=1) - ARC_SEARCH, s.max(axis=1) + ARC_SEARCH)
    s_new = advance_arc(s, seen, (core.lead.s[idx] + task.ahead_max)[:, None], task)
    ds = np.where(alive, s_new - s, 0.0)
    s_out = np.where(alive, s_new, s)
    hit, lost = sensed.collided, sensed.lost
    dies: BoolArray = lost if task.collision == "continue" else hit | lost
    if task.collision == "end_team":
        team_hit = np.asarray((hit & alive).any(axis=1))
        dies = np.where(team_hit[:, None], alive, dies)
    steps_left = (core.max_cycles - core.steps[idx])[:, None]
    terms = task_terms(
        ds, e_norm, sensed.min_obstacle, hit | lost, u, success[:, None], steps_left, task,
        config.safety, config.dynamics.u_max,
    )  # fmt: skip
    return s_out, terms, total_reward(terms, check=False), dies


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
        self._s: FloatArray = reset_arcs(self.config, self.core, [0])[0]
        self._success = False

    def _task_step(
        self, e_norm: FloatArray, progress: float, sensed: Sensing, u: FloatArray, success: bool
    ) -> tuple[FloatArray, BoolArray]:
        s, terms, reward, dies = task_v2(
            self.config, self.core, [0], self._s[None], e_norm[None], as_batch(sensed),
            u[None], np.array([success]),
        )  # fmt: skip
        self._s = s[0]
        self._terms = {k: v[0] for k, v in terms.items()}
        self._success = success
        return reward[0], dies[0]

    def _infos(
        self, e_norm: FloatArray, sensed: Sensing, *, truncated: bool, trapped: bool
    ) -> list[dict[str, Any]]:
        infos = super()._infos(e_norm, sensed, truncated=truncated, trapped=trapped)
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
