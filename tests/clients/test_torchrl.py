"""TorchRL's ``PettingZooWrapper`` on urban_formation_v1 (issue #11 §1).

TorchRL builds the info spec from the infos of ``reset()`` and fills every step's infos into
it, so the keys (and shapes) must be the same on every step: v0's last step added
``"episode"`` and a rollout died at the first episode end (``TypeError: 'NoneType' object
does not support item assignment`` in ``torchrl/envs/libs/pettingzoo.py``). The episode
summary is ``env.episode_summary`` (TorchRL forwards attribute access to the wrapped env).

``torchrl.envs.PettingZooEnv`` builds its env from a task name in PettingZoo's own registry,
which does not hold urban_formation_v1: wrap an instance with ``PettingZooWrapper``.
"""

from __future__ import annotations

from typing import Any

import pytest

from tests.env.envkit import SMALL_PATH, make_small_env
from tests.env.test_env import CRASH_SCENE
from uav_env.env import UAVFormationEnv

from .clientkit import all_finite, client

pytestmark = [
    pytest.mark.clients,
    pytest.mark.filterwarnings("ignore:PettingZoo in TorchRL is tested using version"),
]

torchrl_envs = client("torchrl.envs", "clients")

MAX_CYCLES = 20  # steps per episode
STEPS = 50  # rollout length: two episode ends and an automatic reset in between
INFO_KEYS = (
    "formation_error", "min_obstacle_distance", "min_neighbour_distance", "collision", "lost",
    "trapped", "TimeLimit.truncated",
)  # fmt: skip


def _check_rollout(td: Any) -> None:
    """Every observation, reward and info entry of the rollout is finite."""
    nxt = td["next", "uav"]
    assert td.batch_size == (STEPS,)
    assert all_finite(nxt["observation"], nxt["reward"])
    keys = set(nxt["info"].keys())  # a TensorDict iterates over its batch, not its keys
    assert keys == set(INFO_KEYS)
    for key in keys:
        assert all_finite(nxt["info", key]), key


def test_rollout_without_mask_runs_through_episode_ends() -> None:
    env = torchrl_envs.PettingZooWrapper(make_small_env(max_cycles=MAX_CYCLES), use_mask=False)
    td = env.rollout(STEPS, break_when_any_done=False)
    _check_rollout(td)
    ends = td["next", "done"].squeeze(-1).nonzero().squeeze(-1).tolist()
    assert ends == [MAX_CYCLES - 1, 2 * MAX_CYCLES - 1]  # truncations, each followed by reset
    assert td["next", "uav", "info", "TimeLimit.truncated"][ends].all()
    env.close()


def test_rollout_with_mask_runs_through_an_agent_loss_and_episode_ends() -> None:
    """``uav_2`` of the crash scene hits a wall in the first step; with ``use_mask`` (and
    ``done_on_any=False``) the other two fly on to the truncation."""
    base = UAVFormationEnv(CRASH_SCENE, 3, path=SMALL_PATH, max_cycles=MAX_CYCLES)
    env = torchrl_envs.PettingZooWrapper(base, use_mask=True, done_on_any=False)
    td = env.rollout(STEPS, break_when_any_done=False)
    _check_rollout(td)
    mask = td["next", "uav", "mask"]
    assert mask[0].tolist() == [True, True, False]  # uav_2 gone after its crash step
    assert mask[MAX_CYCLES].tolist() == [True, True, False]  # and again after the reset
    ends = td["next", "done"].squeeze(-1).nonzero().squeeze(-1).tolist()
    assert ends == [MAX_CYCLES - 1, 2 * MAX_CYCLES - 1]
    env.close()


def test_episode_summary_survives_the_automatic_reset() -> None:
    """A rollout resets the env as soon as an episode ends, so the summary of the finished
    episode must still be there after that reset."""
    env = torchrl_envs.PettingZooWrapper(make_small_env(max_cycles=MAX_CYCLES))
    env.rollout(MAX_CYCLES + 5, break_when_any_done=False)  # one episode end, then 5 steps
    summary = env.episode_summary
    assert summary is not None
    assert summary["target_reached"] is False and summary["collisions"] == 0
    env.close()


def test_the_batched_env_rolls_out_past_mission_ends_as_the_vector_env_flies() -> None:
    """``FormationTorchEnv``: TorchRL's own spec check, then a rollout of B = 3 missions
    through two episode ends each; replayed with its actions, the vector env gives the same
    observations, rewards, masks and ends (the last observation at an end, the new first one
    after TorchRL's reset)."""
    import numpy as np
    from torchrl.envs.utils import check_env_specs

    from agents.torchrl_env import FormationTorchEnv
    from uav_env import make_vector_env

    kwargs = {"num_envs": 3, "num_uavs": 4, "max_cycles": MAX_CYCLES, "version": 2}
    env = FormationTorchEnv(make_vector_env(**kwargs), seed=3)
    check_env_specs(env)
    env.set_seed(7)
    td = env.rollout(STEPS, break_when_any_done=False)
    env.close()
    assert td.batch_size == (3, STEPS)
    done = td["next", "done"][..., 0].numpy()
    assert (done.sum(axis=1) == 2).all() and done[:, MAX_CYCLES - 1].all()
    assert td["next", "truncated"][..., 0].numpy()[:, MAX_CYCLES - 1].all()
    actions = td["uav", "action"].numpy()
    venv = make_vector_env(**kwargs)
    obs, _ = venv.reset(seed=7)
    np.testing.assert_array_equal(td["uav", "observation"][:, 0].numpy(), obs)
    for t in range(STEPS):
        obs, rewards, _, _, infos = venv.step(actions[:, t])
        nxt = td["next", "uav"]
        last = np.where(infos["final"][..., None], infos["final_observation"], obs)
        last[infos["mission_done"]] = infos["final_observation"][infos["mission_done"]]
        np.testing.assert_array_equal(nxt["observation"][:, t].numpy(), last)
        np.testing.assert_allclose(nxt["reward"][:, t, :, 0].numpy(), rewards, rtol=1e-6)
        np.testing.assert_array_equal(nxt["mask"][:, t, :, 0].numpy(), infos["acted"])
        np.testing.assert_array_equal(done[:, t], infos["mission_done"])
        if t + 1 < STEPS:  # after a reset, the new episode's first observation
            np.testing.assert_array_equal(td["uav", "observation"][:, t + 1].numpy(), obs)
    venv.close()
