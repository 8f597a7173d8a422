"""``FormationTorchEnv``: the batched vector env as a TorchRL ``EnvBase``.

TorchRL's multi-agent convention (its VMAS wrapper's): the batch is the B missions, and one
agent group ``"uav"`` holds the N UAVs of each::

    td["uav", "observation"]   (B, N, size) float32
    td["uav", "action"]        (B, N, 3)    in [-1, 1]
    td["uav", "reward"]        (B, N, 1)
    td["uav", "mask"]          (B, N, 1)    bool: the row is a flying UAV's
    td["done"], td["terminated"], td["truncated"]   (B, 1): the mission ended

A mission's episode ends (``done``) when every UAV of it has ended; it is terminated unless
the step limit ended it. A UAV that ends while its team flies on is masked from the next step
(zero observation, reward 0, ``mask`` False) until its mission starts again, as in
:class:`agents.batched.BatchedVecEnv`. The vector env starts a finished mission in the same
step; this env hands TorchRL the last observation then, and the new episode's first at the
``reset`` TorchRL asks for.

    from agents.torchrl_env import FormationTorchEnv
    from uav_env import make_vector_env

    env = FormationTorchEnv(make_vector_env(num_envs=8, num_uavs=5, version=2), seed=0)
    rollout = env.rollout(100, break_when_any_done=False)   # batch (8, 100)
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Binary, Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from uav_env.vector import FormationVectorEnv

GROUP = "uav"


class FormationTorchEnv(EnvBase):
    """A :class:`~uav_env.vector.FormationVectorEnv` of B missions × N UAVs for TorchRL.

    Args:
        venv: the batched env (owned: :meth:`close` closes it).
        seed: the seed of the first reset (mission b gets ``seed + b``); TorchRL's
            ``set_seed`` sets it too. Later full resets continue from entropy, as the vector
            env's ``reset(seed=None)``.
    """

    def __init__(self, venv: FormationVectorEnv, seed: int | None = None) -> None:
        super().__init__(batch_size=torch.Size([venv.num_envs]), device="cpu")
        self.venv = venv
        self._seed = seed
        n, size = venv.num_agents, venv.layout.size
        self._first: np.ndarray | None = None  # the new episodes' first observations
        self._active = np.zeros((venv.num_envs, n), dtype=bool)
        self.full_observation_spec_unbatched = Composite(
            {
                GROUP: Composite(
                    {
                        "observation": Unbounded(shape=(n, size), dtype=torch.float32),
                        "mask": Binary(n=1, shape=(n, 1), dtype=torch.bool),
                    },
                    shape=(n,),
                )
            }
        )
        self.full_action_spec_unbatched = Composite(
            {
                GROUP: Composite(
                    {"action": Bounded(-1.0, 1.0, shape=(n, 3), dtype=torch.float32)},
                    shape=(n,),
                )
            }
        )
        self.full_reward_spec_unbatched = Composite(
            {GROUP: Composite({"reward": Unbounded(shape=(n, 1))}, shape=(n,))}
        )
        flag = Categorical(n=2, shape=(1,), dtype=torch.bool)
        self.full_done_spec_unbatched = Composite(
            {"done": flag.clone(), "terminated": flag.clone(), "truncated": flag.clone()}
        )

    # ------------------------------------------------------------------------ EnvBase

    def _set_seed(self, seed: int | None) -> None:
        self._seed = seed

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        b = self.venv.num_envs
        mask = None
        # a TensorDict is a batch: membership is asked of its keys
        if tensordict is not None and "_reset" in tensordict.keys():  # noqa: SIM118
            mask = tensordict.get("_reset").reshape(b).numpy()
        if mask is None or mask.all() or self._first is None:
            obs, infos = self.venv.reset(seed=self._seed)
            self._seed = None
            self._active = infos["active"]
        else:  # the missions that ended were started again by the vector env's step
            obs = self._first
        self._first = None
        return self._out(obs, self._active, None, np.zeros(b, dtype=bool), np.zeros(b, bool))

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get((GROUP, "action")).detach().cpu().numpy()
        obs, rewards, _, truncated, infos = self.venv.step(action)
        done = infos["mission_done"]
        # a row that ended this step shows its last observation; a finished mission's new
        # first observations wait for TorchRL's reset
        last = np.where(infos["final"][..., None], infos["final_observation"], obs)
        last[done] = infos["final_observation"][done]
        self._first = obs
        self._active = infos["active"]
        cut = done & (truncated.any(axis=1))
        return self._out(last, infos["acted"], rewards, done & ~cut, cut)

    def _out(
        self,
        obs: np.ndarray,
        mask: np.ndarray,
        rewards: np.ndarray | None,
        terminated: np.ndarray,
        truncated: np.ndarray,
    ) -> TensorDictBase:
        b, n = self.venv.num_envs, self.venv.num_agents
        group = {
            "observation": torch.as_tensor(obs, dtype=torch.float32),
            "mask": torch.as_tensor(mask[..., None], dtype=torch.bool),
        }
        if rewards is not None:
            group["reward"] = torch.as_tensor(rewards[..., None], dtype=torch.float32)
        done = terminated | truncated
        return TensorDict(
            {
                GROUP: TensorDict(group, batch_size=(b, n)),
                "done": torch.as_tensor(done[:, None]),
                "terminated": torch.as_tensor(terminated[:, None]),
                "truncated": torch.as_tensor(truncated[:, None]),
            },
            batch_size=self.batch_size,
        )

    def close(self, *, raise_if_closed: bool = True) -> None:
        """Close the vector env (its PyBullet clients)."""
        self.venv.close()
        super().close(raise_if_closed=raise_if_closed)


__all__ = ["GROUP", "FormationTorchEnv"]
