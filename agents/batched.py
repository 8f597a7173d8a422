"""``BatchedVecEnv``: the batched vector env as a stable-baselines3 ``VecEnv``, one row per UAV.

:class:`uav_env.vector.FormationVectorEnv` steps B missions of N UAVs in one process; SB3
trains one policy on the rows of a ``VecEnv``. Row ``b · N + i`` is UAV ``uav_i`` of mission b,
with the conventions of :class:`agents.vec_env.FormationVecEnv` (whose lanes step one
PettingZoo env each):

* a UAV's episode end is its row's ``done``, with ``terminal_observation``,
  ``TimeLimit.truncated`` (truncated and not terminated), SB3's ``episode = {"r", "l", "t"}``
  and ``is_success`` (its mission succeeded);
* the row of a UAV that ended while its team flies on is inactive until the mission's next
  episode: zero observation, reward 0, ``done`` every step (no return chained through it),
  :attr:`acted_mask` False, so :class:`agents.training.MaskedPPO` drops it from its buffer;
* missions reset on their own, in the same step (the vector env's auto-reset).

    from stable_baselines3 import PPO
    from agents.batched import BatchedVecEnv
    from uav_env import make_vector_env

    venv = BatchedVecEnv(make_vector_env(num_envs=32, scenario="paper_urban", num_uavs=5))
    PPO("MlpPolicy", venv).learn(100_000)
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import numpy.typing as npt
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

from agents.vec_env import RowVecEnv
from uav_env.vector import FormationVectorEnv


class BatchedVecEnv(RowVecEnv):
    """A :class:`~uav_env.vector.FormationVectorEnv` of B missions × N UAVs as B·N SB3 rows.

    Args:
        venv: the batched env (owned: :meth:`close` closes it).
        seed: the seed of the first :meth:`reset` (mission b gets ``seed + b``); SB3's
            :meth:`seed` sets it too.

    Attributes:
        active: (B·N,) rows whose observation is a flying UAV's.
        acted_mask: (B·N,) rows that flew when the last actions were taken.
    """

    def __init__(self, venv: FormationVectorEnv, seed: int | None = None) -> None:
        self.venv = venv
        b, n = venv.num_envs, venv.num_agents
        self._shape = (b, n)
        self._seed = seed
        self._actions: npt.NDArray[np.float32] | None = None
        self._returns = np.zeros(b * n)
        self._lengths = np.zeros(b * n, dtype=np.int64)
        self._started = time.monotonic()
        self.active = np.zeros(b * n, dtype=bool)
        self.acted_mask = np.zeros(b * n, dtype=bool)
        super().__init__(b * n, venv.single_observation_space, venv.single_action_space)

    def reset(self) -> VecEnvObs:
        """Start every mission; (B·N, size) observations."""
        obs, infos = self.venv.reset(seed=self._seed)
        self._seed = None  # later resets continue the missions' generators
        self._returns[:] = 0.0
        self._lengths[:] = 0
        self._started = time.monotonic()
        self.active = infos["active"].reshape(-1)
        self.acted_mask = self.active.copy()
        return obs.reshape(self.num_envs, -1)

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions, dtype=np.float32)
        if a.shape != (self.num_envs, 3):
            raise ValueError(f"actions: expected shape ({self.num_envs}, 3), got {a.shape}")
        # rows of finished UAVs carry no action: whatever the policy gave them is ignored
        self._actions = np.where(self.active[:, None], a, np.float32(0.0))

    def step_wait(self) -> VecEnvStepReturn:
        assert self._actions is not None, "step_async() first"
        b, n = self._shape
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions.reshape(b, n, 3))
        self._actions = None
        acted = info["acted"].reshape(-1)
        ended = info["final"].reshape(-1)
        rew = rewards.reshape(-1)
        self._returns += rew
        self._lengths += acted
        dones = ~acted | ended
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if ended.any():
            final = info["final_observation"].reshape(self.num_envs, -1)
            trunc = (truncated & ~terminated).reshape(-1)
            success = np.repeat(info["success"], n)
            elapsed = round(time.monotonic() - self._started, 6)
            for row in np.flatnonzero(ended).tolist():
                infos[row] = {
                    "terminal_observation": final[row],
                    "TimeLimit.truncated": bool(trunc[row]),
                    "episode": {
                        "r": float(self._returns[row]),
                        "l": int(self._lengths[row]),
                        "t": elapsed,
                    },
                    "is_success": bool(success[row]),
                }
        restarted = np.repeat(info["mission_done"], n)
        self._returns[restarted] = 0.0
        self._lengths[restarted] = 0
        self.acted_mask = acted
        self.active = info["active"].reshape(-1)
        return obs.reshape(self.num_envs, -1), rew.astype(np.float32), dones, infos

    def seed(self, seed: int | None = None) -> list[int | None]:
        """The seed of the next :meth:`reset` (mission b gets ``seed + b``)."""
        self._seed = seed
        return [None if seed is None else seed + k for k in range(self._shape[0])]

    def close(self) -> None:
        """Close the batched env (idempotent)."""
        self.venv.close()


__all__ = ["BatchedVecEnv"]
