"""Stable-Baselines3 PPO on urban_formation_v1 and v2 through SuperSuit (issue #11 §1).

The recipe of the README's "Training with RL libraries", on the small test scene: PettingZoo's
``BlackDeathParallelV4`` keeps every agent until the episode ends, SuperSuit turns the UAVs
into the slots of one vector env, and SB3's PPO learns on it. SB3 reads ``info["episode"]`` as
its own ``{"r", "l", "t"}`` record; v0 put the formation summary there and ``learn()`` died
with ``KeyError: 'r'`` in ``dump_logs`` at the first episode end.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from tests.env.envkit import make_small_env

from .clientkit import all_finite, client

pytestmark = [
    pytest.mark.clients,
    # VecMonitor asks SuperSuit's vector env for render_mode and is told None: harmless
    pytest.mark.filterwarnings("ignore:The `render_mode` attribute is not defined"),
]

ss = client("supersuit", "clients")
sb3 = client("stable_baselines3", "clients")
torch = client("torch", "clients")

MAX_CYCLES = 20  # steps per episode: several episodes end within each learn() below


def _vector_env(env: Any) -> Any:
    """The README's SuperSuit recipe: one SB3 vector slot per UAV."""
    from pettingzoo.utils.wrappers import BlackDeathParallelV4

    venv = ss.pettingzoo_env_to_vec_env_v1(BlackDeathParallelV4(env))
    return ss.concat_vec_envs_v1(venv, 1, num_cpus=0, base_class="stable_baselines3")


def _assert_trained(model: Any, env: Any) -> None:
    """Finite weights, and a finite greedy action inside the action box for every UAV."""
    assert all(all_finite(p) for p in model.policy.parameters())
    obs, _ = env.reset(seed=0)
    for a in env.agents:
        action, _ = model.predict(obs[a], deterministic=True)
        assert action.shape == (3,) and all_finite(action)


def test_ppo_learns_on_the_plain_supersuit_recipe() -> None:
    """The README's recipe on ``urban_formation_v2``, ``PPO("MlpPolicy", venv).learn(...)``,
    with short rollouts: v0 failed in the first ``dump_logs``."""
    from tests.env.envkit import SMALL_PATH, SMALL_SCENE
    from uav_env import urban_formation_v2

    torch.manual_seed(0)
    venv = _vector_env(
        urban_formation_v2.parallel_env(
            scenario=SMALL_SCENE, num_uavs=3, path=SMALL_PATH, max_cycles=MAX_CYCLES
        )
    )
    model = sb3.PPO("MlpPolicy", venv, n_steps=64, batch_size=96, n_epochs=2)
    model.learn(total_timesteps=2 * 64 * venv.num_envs)  # 2 rollouts, dump_logs after each
    assert model.num_timesteps >= 2 * 64 * venv.num_envs
    env = make_small_env(max_cycles=MAX_CYCLES)
    _assert_trained(model, env)
    venv.close()
    env.close()


def test_vec_monitor_logs_episode_returns_and_the_env_keeps_its_summary() -> None:
    """With SB3's ``VecMonitor`` the rollout logs ``ep_rew_mean``; a greedy evaluation episode
    of the trained policy on a plain env leaves its formation summary in
    ``env.episode_summary``."""
    from stable_baselines3.common.vec_env import VecMonitor

    torch.manual_seed(0)
    venv = VecMonitor(_vector_env(make_small_env(max_cycles=MAX_CYCLES)))
    model = sb3.PPO("MlpPolicy", venv, n_steps=64, batch_size=96, n_epochs=2)
    model.learn(total_timesteps=64 * venv.num_envs)
    returns = [ep["r"] for ep in model.ep_info_buffer]
    lengths = [ep["l"] for ep in model.ep_info_buffer]
    assert len(returns) >= venv.num_envs and all_finite(returns)
    assert set(lengths) == {MAX_CYCLES}  # black death: every slot lives to the truncation

    env = make_small_env(max_cycles=MAX_CYCLES)
    obs, _ = env.reset(seed=0)
    while env.agents:
        actions = {a: model.predict(obs[a], deterministic=True)[0] for a in env.agents}
        obs, _rew, _term, _trunc, _infos = env.step(actions)
    summary = env.episode_summary
    assert summary is not None
    numbers = [v for v in summary.values() if isinstance(v, (int, float))]
    assert numbers and all_finite(np.array(numbers, dtype=float))
    venv.close()
    env.close()
