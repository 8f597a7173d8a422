"""Ray RLlib PPO on urban_formation_v1 through ``ParallelPettingZooEnv`` (issue #11 §1).

Two env runners (separate processes) sample the small test scene for one shared policy and
``train()`` runs twice, past several episode ends. ``ray[rllib]`` pins gymnasium to one
release (1.2.2 for Ray 2.61), so this test runs in ``.venv/rllib``, the low end of the
gymnasium range the project declares (see ``test_gymnasium_range.py``).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import pytest

from .clientkit import REPO_ROOT, client

pytestmark = [pytest.mark.clients, pytest.mark.rllib]

MAX_CYCLES = 40  # steps per episode
FRAGMENT = 100  # steps each env runner samples per train() iteration


def make_env(_config: Any) -> Any:
    """RLlib's env creator: the small test scene, wrapped for RLlib (runs in each runner)."""
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    from tests.env.envkit import make_small_env

    return ParallelPettingZooEnv(make_small_env(max_cycles=MAX_CYCLES))


@pytest.fixture
def local_ray(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """A local Ray on 2 CPUs, no dashboard, no usage report; the env runners import the
    test helpers from the repository. (Ray is imported here, not at module level, so that a
    run deselecting ``rllib`` does not report this module as skipped.)"""
    ray = client("ray", "rllib")
    client("ray.rllib", "rllib")
    monkeypatch.setenv("RAY_USAGE_STATS_ENABLED", "0")
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        object_store_memory=200 * 1024**2,
        runtime_env={"env_vars": {"PYTHONPATH": str(REPO_ROOT), "RAY_USAGE_STATS_ENABLED": "0"}},
    )
    yield
    ray.shutdown()


def test_ppo_trains_with_two_env_runners(local_ray: None) -> None:
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.tune.registry import register_env

    register_env("urban_formation_v1", make_env)
    config = (
        PPOConfig()
        .environment("urban_formation_v1")
        .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent_id, *a, **kw: "shared")
        .env_runners(num_env_runners=2, rollout_fragment_length=FRAGMENT)
        .training(train_batch_size_per_learner=2 * FRAGMENT, minibatch_size=FRAGMENT, num_epochs=1)
    )
    algo = config.build_algo()
    try:
        assert algo.env_runner_group.num_healthy_remote_workers() == 2
        for _ in range(2):
            result = algo.train()
    finally:
        algo.stop()
    runners = result["env_runners"]
    assert runners["num_env_steps_sampled_lifetime"] >= 4 * FRAGMENT
    assert runners["num_episodes"] >= 1  # episodes of MAX_CYCLES steps ended in the last one
    assert runners["episode_len_mean"] == MAX_CYCLES
    assert math.isfinite(runners["episode_return_mean"])
    learner = result["learners"]["shared"]
    assert all(math.isfinite(learner[k]) for k in ("total_loss", "policy_loss", "vf_loss"))
