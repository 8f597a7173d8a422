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
    "TimeLimit.truncated",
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
