"""agents.training and agents.ppo: SB3 learn() on the native vector env past crashes and
time limits, only flying rows in the gradient, the residual's step 0 is the controller,
same seed → same weights, save/load → same actions, checkpoints and resume."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.clients.clientkit import client
from tests.env.envkit import SMALL_SCENE, StraightLinePlanner
from tests.env.test_env import CRASH_SCENE

pytestmark = [pytest.mark.clients]

client("stable_baselines3", "clients")
torch = client("torch", "clients")

from agents.plots import read_progress  # noqa: E402
from agents.ppo import LearnedPolicy, read_training  # noqa: E402
from agents.training import (  # noqa: E402
    ContinuedCSV,
    MaskedPPO,
    MaskedRolloutBuffer,
    TrainSettings,
    read_state,
    train,
    zero_output_layer,
)
from agents.vec_env import EnvMaker, FixedScenario, FormationVecEnv  # noqa: E402
from baselines import HierarchicalController  # noqa: E402
from uav_env import urban_formation_v2  # noqa: E402
from uav_env.config import Config  # noqa: E402
from uav_env.experiments.evaluation import run_episode  # noqa: E402

# 3 rows × 2 lanes × 32 steps a rollout; episodes of 12 steps: crashes and truncations in each
TINY = TrainSettings(
    total_timesteps=400, lanes=2, n_steps=32, batch_size=64, n_epochs=2, checkpoint_every=0
)


def maker(max_cycles: int = 12) -> EnvMaker:
    return EnvMaker(Config(), max_cycles=max_cycles, planner=StraightLinePlanner())


def weights(model: MaskedPPO) -> list[np.ndarray]:
    return [p.detach().numpy().copy() for p in model.policy.parameters()]


def test_learn_runs_past_crashes_and_time_limits_on_flying_rows_only(tmp_path: Path) -> None:
    run = train("ppo", maker(), FixedScenario(CRASH_SCENE, 3), TINY, tmp_path)
    assert run.samples >= TINY.total_timesteps and run.team_episodes >= 4
    ends = list(run.model.ep_info_buffer)
    lengths = sorted({int(e["l"]) for e in ends})
    assert 1 in lengths and 12 in lengths  # uav_2's crash at step 1, the others' time limit
    for name in ("model.zip", "training.yaml", "config.yaml", "progress.csv", "state.json"):
        assert (tmp_path / name).stat().st_size > 0, name
    meta = read_training(tmp_path, "ppo")
    assert meta["samples"] == run.samples and meta["env_observation_size"] == 119
    crashes = read_progress(tmp_path)["rollout/crash_rate"]
    assert np.nanmin(crashes) >= 1 / 3 - 1e-12  # uav_2 crashes in every team episode
    assert np.isfinite(weights(run.model)[0]).all()


def test_the_masked_buffer_yields_only_the_rows_that_flew() -> None:
    venv = FormationVecEnv(maker(6), 1, FixedScenario(CRASH_SCENE, 3), seed=0)
    model = MaskedPPO("MlpPolicy", venv, n_steps=8, batch_size=4, n_epochs=1, device="cpu")
    buffer = model.rollout_buffer
    assert isinstance(buffer, MaskedRolloutBuffer)
    model.learn(total_timesteps=8 * 3)
    flat_masks = buffer.masks  # (8 · 3,) after get(): swapped as the other arrays
    # uav_2 is hit at step 1 of each 6-step team episode: 3 rows fly that step, 2 the rest
    assert int(flat_masks.sum()) == (3 + 5 * 2) + (3 + 2)
    yielded = np.concatenate([b.observations.numpy() for b in buffer.get(4)])
    assert len(yielded) == int(flat_masks.sum()) < 24
    assert np.abs(yielded).sum(axis=1).min() > 0  # no masked (all-zero) row among them
    venv.close()


def test_the_untrained_residual_flies_exactly_the_controller() -> None:
    venv = FormationVecEnv(maker(), 1, FixedScenario(SMALL_SCENE, 3), residual_scale=0.3)
    model = MaskedPPO("MlpPolicy", venv, n_steps=8, device="cpu", seed=0)
    zero_output_layer(model)
    venv.close()
    runs = []
    for residual in (False, True):
        env = urban_formation_v2.parallel_env(
            scenario=SMALL_SCENE, num_uavs=3, max_cycles=150, planner=StraightLinePlanner()
        )
        ctrl = HierarchicalController.for_env(env)
        policy = LearnedPolicy(model, "residual", residual_scale=0.3, controller=ctrl)
        result = run_episode(env, policy if residual else ctrl, seed=4)
        runs.append(result.trajectory)
        env.close()
    assert len(runs[0].t) > 100
    np.testing.assert_array_equal(runs[0].p, runs[1].p)
    np.testing.assert_array_equal(runs[0].v, runs[1].v)


def test_the_same_seed_trains_the_same_weights(tmp_path: Path) -> None:
    a = train("residual", maker(), FixedScenario(CRASH_SCENE, 3), TINY)
    b = train("residual", maker(), FixedScenario(CRASH_SCENE, 3), TINY)
    c = train("residual", maker(), FixedScenario(CRASH_SCENE, 3), TrainSettings(
        **{**TINY.__dict__, "seed": 1}
    ))  # fmt: skip
    for wa, wb in zip(weights(a.model), weights(b.model), strict=True):
        np.testing.assert_array_equal(wa, wb)
    assert any(not np.array_equal(x, y) for x, y in zip(weights(a.model), weights(c.model),
                                                        strict=True))  # fmt: skip


def test_a_saved_model_loads_and_acts_as_it_did(tmp_path: Path) -> None:
    run = train("residual", maker(), FixedScenario(SMALL_SCENE, 3), TINY, tmp_path)
    env = urban_formation_v2.parallel_env(
        scenario=SMALL_SCENE, num_uavs=3, max_cycles=40, planner=StraightLinePlanner()
    )
    loaded = LearnedPolicy.for_env(env, tmp_path)
    assert loaded.kind == "residual" and loaded.residual_scale == 0.3
    live = LearnedPolicy(
        run.model, "residual", residual_scale=0.3, controller=HierarchicalController.for_env(env)
    )
    obs, _ = env.reset(seed=0)
    loaded.reset(0)
    live.reset(0)
    for _ in range(20):
        a, b = loaded(obs), live(obs)
        for agent in a:
            np.testing.assert_array_equal(a[agent], b[agent])
        obs, *_ = env.step(a)
    env.close()


def test_checkpoints_resume_the_sample_count_and_weights(tmp_path: Path) -> None:
    settings = TrainSettings(**{**TINY.__dict__, "checkpoint_every": 100})
    first = train("ppo", maker(), FixedScenario(CRASH_SCENE, 3), settings, tmp_path)
    checkpoints = sorted((tmp_path / "checkpoints").iterdir())
    assert len(checkpoints) >= 2
    state = read_state(checkpoints[0], "ppo")
    assert 100 <= state["samples"] < first.samples
    env = urban_formation_v2.parallel_env(
        scenario=SMALL_SCENE, num_uavs=3, max_cycles=5, planner=StraightLinePlanner()
    )
    policy = LearnedPolicy.for_env(env, checkpoints[0])  # a checkpoint flies as a model
    assert read_training(checkpoints[0], "ppo")["samples"] == state["samples"]
    obs, _ = env.reset(seed=0)
    assert set(policy(obs)) == set(obs)
    env.close()
    before = read_progress(tmp_path)["time/flying_samples"]
    longer = TrainSettings(**{**settings.__dict__, "total_timesteps": 800})
    second = train("ppo", maker(), FixedScenario(CRASH_SCENE, 3), longer, tmp_path, resume=tmp_path)
    assert second.samples >= 800
    assert json.loads((tmp_path / "state.json").read_text())["samples"] == second.samples
    after = read_progress(tmp_path)["time/flying_samples"]  # the log goes on, nothing lost
    np.testing.assert_array_equal(after[: len(before)], before)
    assert len(after) > len(before) and np.all(np.diff(after) > 0)  # new rows, in order
    # from an earlier checkpoint: the rows logged after it are flown again, so they go
    third = train(
        "ppo", maker(), FixedScenario(CRASH_SCENE, 3), longer, tmp_path, resume=checkpoints[0]
    )
    log = read_progress(tmp_path)["time/flying_samples"]
    kept = before[before <= state["samples"]]
    np.testing.assert_array_equal(log[: len(kept)], kept)
    assert len(log) > len(kept) and np.all(np.diff(log) > 0) and log[-1] <= third.samples


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda d: None, r"not a checkpoint of uav-formation train \(no model.zip\)"),
        (lambda d: (d / "model.zip").write_text("x"), r"no state.json"),
        (
            lambda d: [
                (d / "model.zip").write_text("x"),
                (d / "state.json").write_text('{"kind": "residual", "samples": 5}'),
            ],
            "a residual checkpoint, this training is ppo",
        ),
    ],
)
def test_a_missing_or_foreign_checkpoint_is_refused_by_name(
    tmp_path: Path, make: object, message: str
) -> None:
    make(tmp_path)  # type: ignore[operator]
    with pytest.raises(ValueError, match=message):
        read_state(tmp_path, "ppo")


def test_a_model_for_another_observation_or_kind_is_refused_by_name(tmp_path: Path) -> None:
    train("ppo", maker(), FixedScenario(SMALL_SCENE, 3), TINY, tmp_path)
    env = urban_formation_v2.parallel_env(
        scenario=SMALL_SCENE, num_uavs=3, planner=StraightLinePlanner(),
        config={"env": {"k_obstacles": 2}},
    )  # fmt: skip
    with pytest.raises(ValueError, match=r"trained on observations of 119 numbers .* has 105"):
        LearnedPolicy.for_env(env, tmp_path)
    with pytest.raises(ValueError, match=r"a ppo model, not residual"):
        read_training(tmp_path, "residual")
    env.close()


@pytest.mark.parametrize(
    ("items", "message"),
    [
        ({"n_step": 4}, r"unknown setting\(s\) n_step \(known: total_timesteps"),
        ({"lanes": 0}, r"TrainSettings.lanes: expected an integer ≥ 1"),
        ({"gamma": 1.5}, r"TrainSettings.gamma: expected a number in \(0.0, 1.0\]"),
        ({"residual_scale": -1}, r"TrainSettings.residual_scale"),
        ({"net_arch": [0]}, r"TrainSettings.net_arch: expected widths ≥ 1"),
        ({"log_std_init": 3}, r"TrainSettings.log_std_init"),
    ],
)
def test_bad_settings_name_the_field(items: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        TrainSettings.from_items(items)


def test_an_unknown_kind_is_refused() -> None:
    with pytest.raises(ValueError, match="kind: 'sac' is not one of ppo, residual"):
        train("sac", maker(), FixedScenario(SMALL_SCENE, 3), TINY)


def test_a_resumed_log_that_is_not_a_training_log_is_refused_by_name(tmp_path: Path) -> None:
    log = tmp_path / "progress.csv"
    log.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match=r"progress.csv: no time/flying_samples column"):
        ContinuedCSV(log, 100)
    assert log.read_text() == "a,b\n1,2\n"  # left as it was
