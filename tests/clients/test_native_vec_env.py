"""The README's native Stable-Baselines3 recipe (``FormationVecEnv`` + ``MaskedPPO``) on the
small crash scene: SB3's ``learn()`` past crashes and time limits, one row per UAV."""

from __future__ import annotations

import pytest

from tests.env.envkit import StraightLinePlanner
from tests.env.test_env import CRASH_SCENE

from .clientkit import all_finite, client

pytestmark = [pytest.mark.clients]

torch = client("torch", "clients")
client("stable_baselines3", "clients")

MAX_CYCLES = 20  # several team episodes end within the learn() below


def test_the_readme_native_recipe_learns_past_crashes_and_time_limits() -> None:
    from agents.training import MaskedPPO
    from agents.vec_env import EnvMaker, FixedScenario, FormationVecEnv
    from uav_env.config import Config

    torch.set_num_threads(1)
    maker = EnvMaker(Config(), max_cycles=MAX_CYCLES, planner=StraightLinePlanner())
    venv = FormationVecEnv(maker, 2, FixedScenario(CRASH_SCENE, 3), seed=0)
    model = MaskedPPO("MlpPolicy", venv, n_steps=64, batch_size=64, seed=0, device="cpu")
    model.learn(total_timesteps=2 * 64 * venv.num_envs)
    lengths = {int(ep["l"]) for ep in model.ep_info_buffer}
    assert {1, MAX_CYCLES} <= lengths  # uav_2's crash at step 1 and the others' time limit
    assert len(venv.team_ends) >= 6
    assert all(all_finite(p) for p in model.policy.parameters())
    venv.close()
