"""``urban_formation_v2``: ``urban_formation_v1``'s mission with a task a learner can win.

Usage::

    from uav_env import urban_formation_v2

    env = urban_formation_v2.parallel_env(scenario="paper_urban", num_uavs=5)
    obs, infos = env.reset(seed=0)
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        obs, rewards, terminations, truncations, infos = env.step(actions)

The same spaces, scenes and arguments as v1; the reward and the collision semantics are the
``task`` group's (:class:`~uav_env.env_v2.UAVFormationEnvV2`, docs/model.md §7.5).
:func:`parallel_env` gives the native parallel environment, :func:`env` the AEC version,
:data:`raw_env` the unwrapped class.
"""

from __future__ import annotations

from uav_env.env_v2 import UAVFormationEnvV2, env, parallel_env, raw_env

__all__ = ["UAVFormationEnvV2", "env", "parallel_env", "raw_env"]
