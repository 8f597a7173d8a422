"""The batched vector env as SB3 rows: SB3's own checks, a real learn(), the row rules."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from stable_baselines3.common.vec_env import VecCheckNan

from agents.batched import BatchedVecEnv
from agents.training import MaskedPPO
from uav_env import make_vector_env

pytestmark = pytest.mark.clients


def _rows(b: int = 2, n: int = 3, max_cycles: int = 30, **kwargs: Any) -> BatchedVecEnv:
    env = make_vector_env(num_envs=b, num_uavs=n, max_cycles=max_cycles, **kwargs)
    return BatchedVecEnv(env, seed=0)


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"version": 2, "config": {"env": {"sensing": "analytic"}}}],
    ids=["v1", "v2-analytic"],
)
def test_ppo_learns_on_the_batched_rows_past_episode_ends_under_sb3s_nan_check(
    kwargs: dict[str, Any],
) -> None:
    venv = VecCheckNan(_rows(**kwargs), raise_exception=True)
    model = MaskedPPO("MlpPolicy", venv, n_steps=32, batch_size=48, n_epochs=1, device="cpu")
    model.learn(total_timesteps=2 * 6 * 32)  # 64 steps of 2 missions: two episodes each
    assert model.num_timesteps >= 2 * 6 * 32
    lengths = [ep["l"] for ep in model.ep_info_buffer]
    assert len(lengths) >= 12 and max(lengths) == 30  # every UAV's truncation reported
    venv.close()


def test_an_ended_row_reports_its_end_once_then_stays_masked_until_its_mission_restarts() -> None:
    venv = _rows(b=2, n=3, max_cycles=200)
    obs = venv.reset()
    assert obs.shape == (6, venv.observation_space.shape[0]) and venv.active.all()
    push = np.zeros((6, 3), dtype=np.float32)
    push[4] = [0.0, 0.0, -1.0]  # mission 1's uav_1 dives until it leaves the map
    ended_at = None
    for t in range(200):
        obs, rewards, dones, infos = venv.step(push)
        if dones[4] and ended_at is None:
            ended_at = t
            assert "terminal_observation" in infos[4] and infos[4]["episode"]["l"] == t + 1
            assert not infos[4]["TimeLimit.truncated"]
        elif ended_at is not None and t < 199:
            # masked: zero observation, no reward, done, no new episode record
            assert dones[4] and rewards[4] == 0.0 and not obs[4].any() and infos[4] == {}
            assert not venv.acted_mask[4] and not venv.active[4]
            assert venv.active[3] and venv.active[5]
    assert ended_at is not None and ended_at < 199
    # the step limit ended both missions: every row starts again
    assert venv.active.all()
    venv.close()


def test_bad_actions_are_refused_by_shape_and_by_row() -> None:
    venv = _rows()
    venv.reset()
    with pytest.raises(ValueError, match=r"expected shape \(6, 3\)"):
        venv.step(np.zeros((3, 3)))
    bad = np.zeros((6, 3))
    bad[5, 1] = np.inf
    with pytest.raises(ValueError, match=r"mission 1, uav_2"):
        venv.step(bad)
    venv.close()
