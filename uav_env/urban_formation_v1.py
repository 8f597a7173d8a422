"""``urban_formation_v1``: a UAV formation flying through a city (PettingZoo).

Usage::

    from uav_env import urban_formation_v1

    env = urban_formation_v1.parallel_env(scenario="paper_urban", num_uavs=5)
    obs, infos = env.reset(seed=0)
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        obs, rewards, terminations, truncations, infos = env.step(actions)

:func:`parallel_env` gives the native parallel environment, :func:`env` the AEC version
(``parallel_to_aec``), :data:`raw_env` the unwrapped class; all take the keyword arguments of
:class:`~uav_env.env.UAVFormationEnv` (``max_cycles`` among them) and reject unknown ones.
"""

from __future__ import annotations

from uav_env.env import UAVFormationEnv, env, parallel_env, raw_env

__all__ = ["UAVFormationEnv", "env", "parallel_env", "raw_env"]
