"""agents.ppo: PPO trains past episode ends, writes what it trained, reproduces from its seed,
and the trained model flies as a policy of the evaluation harness."""

from __future__ import annotations

import csv
import math
import pickle
import tempfile
from pathlib import Path

import numpy as np
import pytest

from tests.clients.clientkit import client
from tests.env.envkit import make_small_env

pytestmark = [
    pytest.mark.clients,
]

client("stable_baselines3", "clients")
client("supersuit", "clients")
torch = client("torch", "clients")

from agents.ppo import (  # noqa: E402 - after the skip-or-require of the client libraries
    PPOFactory,
    PPOPolicy,
    PPOSettings,
    plot_training,
    read_training,
    train_ppo,
)
from uav_env.config import load_config  # noqa: E402
from uav_env.experiments.evaluation import run_episode  # noqa: E402

MAX_CYCLES = 20  # env steps per episode: several episodes end in every training below
TINY = PPOSettings(total_timesteps=3 * 32 * 3, n_steps=32, batch_size=48, n_epochs=2)


def _weights(model: object) -> list[np.ndarray]:
    return [p.detach().numpy().copy() for p in model.policy.parameters()]  # type: ignore[attr-defined]


def test_training_runs_past_episode_ends_and_writes_what_it_trained(tmp_path: Path) -> None:
    env = make_small_env(max_cycles=MAX_CYCLES)
    run = train_ppo(env, TINY, tmp_path / "ppo", describe={"scenario": "small"})
    assert run.timesteps >= TINY.total_timesteps  # 3 rollouts of 32 steps × 3 UAV slots
    assert math.isfinite(run.last_mean_return)  # episodes ended and were recorded
    assert all(np.all(np.isfinite(w)) for w in _weights(run.model))
    out = tmp_path / "ppo"
    meta = read_training(out)
    assert meta["num_uavs"] == 3 and meta["max_cycles"] == MAX_CYCLES
    assert meta["observation_shape"] == list(env.observation_space("uav_0").shape)
    assert meta["action_shape"] == [3] and meta["scenario"] == "small"
    assert meta["settings"]["n_steps"] == 32 and meta["timesteps"] == run.timesteps
    assert load_config(out / "config.yaml") == env.config  # the env's whole configuration
    with (out / "progress.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3  # one row per rollout
    assert all(math.isfinite(float(r["rollout/ep_rew_mean"])) for r in rows)
    assert (out / "training.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"  # the curve
    env.close()


def test_the_same_seed_trains_the_same_weights(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where SB3 would put its logs
    runs = [
        train_ppo(make_small_env(max_cycles=MAX_CYCLES), PPOSettings(**{**vars(TINY), "seed": s}))
        for s in (0, 0, 1)
    ]
    same, other = _weights(runs[0].model), _weights(runs[1].model)
    assert all(np.array_equal(a, b) for a, b in zip(same, other, strict=True))
    assert not all(np.array_equal(a, b) for a, b in zip(same, _weights(runs[2].model), strict=True))
    assert not list(tmp_path.iterdir())  # no out_dir: nothing written anywhere


def test_the_trained_model_flies_an_episode_as_a_policy(tmp_path: Path) -> None:
    train_ppo(make_small_env(max_cycles=MAX_CYCLES), TINY, tmp_path)
    env = make_small_env(max_cycles=MAX_CYCLES)
    factory = pickle.loads(pickle.dumps(PPOFactory(tmp_path)))  # as a spawned worker gets it
    policy = factory(env)
    obs, _ = env.reset(seed=3)
    actions = policy(obs)
    assert set(actions) == set(env.agents)
    assert all(a.shape == (3,) and np.all(np.abs(a) <= 1.0) for a in actions.values())
    again = policy(obs)  # greedy: a function of the observation
    assert all(np.array_equal(actions[a], again[a]) for a in actions)
    result = run_episode(env, policy, seed=3)
    assert len(result.trajectory.t) == MAX_CYCLES + 1
    assert math.isfinite(result.summary["mean_formation_error"])
    env.close()


def test_a_model_for_other_spaces_or_no_model_is_refused_by_name(tmp_path: Path) -> None:
    train_ppo(make_small_env(max_cycles=MAX_CYCLES), TINY, tmp_path / "m")
    other = make_small_env(max_cycles=MAX_CYCLES, config={"env": {"n_lidar": 6}})
    with pytest.raises(ValueError, match=r"m: trained with observation_shape \[\d+\], the env"):
        PPOPolicy.for_env(other, tmp_path / "m")
    other.close()
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match=r"empty: not a trained PPO model folder \(no model"):
        PPOPolicy.load(tmp_path / "empty")
    (tmp_path / "m" / "progress.csv").write_text("time/total_timesteps,rollout/ep_rew_mean\n64,\n")
    with pytest.raises(ValueError, match=r"progress\.csv: no rollout finished an episode"):
        plot_training(tmp_path / "m")
    (tmp_path / "m" / "training.yaml").write_text("- just a list\n")
    with pytest.raises(ValueError, match=r"training\.yaml: no observation_shape"):
        read_training(tmp_path / "m")


@pytest.mark.parametrize(
    ("items", "message"),
    [
        ({"n_steps": 0}, r"PPOSettings\.n_steps: expected an integer ≥ 1, got 0"),
        ({"total_timesteps": 1.5}, r"PPOSettings\.total_timesteps: expected an integer"),
        ({"gamma": 1.5}, r"PPOSettings\.gamma: expected a number in \(0\.0, 1\.0\]"),
        ({"learning_rate": -1e-3}, r"PPOSettings\.learning_rate: expected a number"),
        ({"ent_coef": -0.1}, r"PPOSettings\.ent_coef: expected a number ≥ 0"),
        ({"net_arch": ()}, r"PPOSettings\.net_arch: expected widths ≥ 1"),
        ({"seed": -1}, r"PPOSettings\.seed: expected an integer ≥ 0, got -1"),
        ({"n_stepz": 5}, r"PPOSettings: unknown field\(s\) n_stepz \(known: total_timesteps"),
    ],
)
def test_bad_settings_name_the_field(items: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        PPOSettings.from_items(items)
