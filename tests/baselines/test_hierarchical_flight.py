"""The hierarchical controller (baselines.hierarchical) flying the env: the drag feed-forward
option, every policy with the default gains, and a full paper_urban mission (slow)."""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from baselines import POLICIES, HierarchicalController
from tests.env.envkit import SMALL_PATH, SMALL_SCENE
from uav_env import urban_formation_v1
from uav_env.config import override
from uav_env.env import UAVFormationEnv


def _small_env(config: dict[str, object] | None = None) -> UAVFormationEnv:
    return UAVFormationEnv(SMALL_SCENE, 3, path=SMALL_PATH, max_cycles=300, config=config)


def _fly(env: UAVFormationEnv, steps: int) -> dict[str, npt.NDArray[np.float32]]:
    """Fly ``steps`` steps with the env's own controller; the observations then."""
    policy = HierarchicalController.for_env(env)
    obs, _ = env.reset(seed=0)
    for _ in range(steps):
        obs, *_ = env.step(policy(obs))
    return obs


def test_drag_ff_adds_the_drag_at_the_leaders_velocity() -> None:
    env = _small_env()
    obs = _fly(env, 60)  # the leader is cruising
    v0 = env.leader.v
    assert np.linalg.norm(v0) > 0.5
    x = np.stack([obs[a] for a in env.agents]).astype(np.float64)
    idx = np.arange(len(env.agents))
    u = {}
    for ff in (0.0, 0.5, 1.0):
        cfg = override(env.config, {"controller": {"drag_ff": ff}})
        ctrl = HierarchicalController(env.possible_agents, env.layout, env.observation_scale, cfg)
        u[ff] = ctrl.control(x, idx)[0]
    drag = env.config.dynamics.gamma * np.tile(v0, (3, 1))
    # the observation is float32: v_0 is read back to about 1e-6 m/s
    np.testing.assert_allclose(u[1.0] - u[0.0], drag, atol=1e-5)
    np.testing.assert_allclose(u[0.5] - u[0.0], 0.5 * drag, atol=1e-5)
    env.close()


@pytest.mark.parametrize("bad", [-0.1, 1.5])
def test_drag_ff_out_of_range_is_an_error(bad: float) -> None:
    with pytest.raises(ValueError, match="drag_ff"):
        _small_env({"controller": {"drag_ff": bad}})


def test_drag_ff_removes_the_steady_lag_behind_a_cruising_leader() -> None:
    """In open space the paper's law (drag_ff = 0) leaves U1 behind the cruising leader by
    about γ v_0 / k1f (the drag it meets is balanced by its position error); with the
    feed-forward the lag is a small fraction of that."""
    lag = {}
    for ff in (0.0, 1.0):
        env = _small_env({"controller": {"drag_ff": ff}})
        _fly(env, 120)
        v0 = env.leader.v
        e1 = env.positions[0] - env.leader.p  # U1's offset is zero
        lag[ff] = -float(e1 @ v0) / float(np.linalg.norm(v0))  # behind the leader > 0
        cfg = env.config
        expected = cfg.dynamics.gamma * float(np.linalg.norm(v0)) / cfg.controller.k1f
        env.close()
    assert lag[0.0] > 0.6 * expected
    assert abs(lag[1.0]) < 0.3 * lag[0.0]


@pytest.mark.parametrize("name", ["traditional_apf", "no_dual_mode", "hierarchical"])
def test_every_policy_flies_with_the_default_gains(name: str) -> None:
    env = _small_env()
    policy = POLICIES[name].for_env(env)
    obs, _ = env.reset(seed=0)
    steps = 0
    while env.agents and steps < 150:
        actions = policy(obs)
        assert all(np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1.0) for a in actions.values())
        obs, *_ = env.step(actions)
        steps += 1
    assert steps == 150
    env.close()


@functools.cache
def _paper_urban_summary(policy_name: str) -> dict[str, Any]:
    """The episode summary of ``policy_name`` flying paper_urban's 5-UAV mission on plan seed
    5, which the gains were not tuned on (docs/results/controller_tuning.md). Flown once per
    process: the episode is a function of the policy (seed 0), and the two tests below read
    the hierarchical controller's (make test's --dist loadgroup runs them on one worker)."""
    env = urban_formation_v1.parallel_env(
        scenario="paper_urban", num_uavs=5, config={"mission": {"plan_seed": 5}}
    )
    policy = POLICIES[policy_name].for_env(env)
    obs, _ = env.reset(seed=0)
    while env.agents:
        obs, *_ = env.step(policy(obs))
    s = env.episode_summary
    env.close()
    assert s is not None
    return s


PAPER_URBAN_FLIGHTS = pytest.mark.xdist_group("hierarchical_paper_urban_flights")


@pytest.mark.slow
@PAPER_URBAN_FLIGHTS
def test_paper_urban_mission_on_a_held_out_plan_seed() -> None:
    """The standard mission of paper §5.2 (Table 8 A) with the default gains."""
    s = _paper_urban_summary("hierarchical")
    assert s["success"]
    assert s["collisions"] == 0
    assert s["mean_formation_error"] <= 3.0


@pytest.mark.slow
@PAPER_URBAN_FLIGHTS
def test_the_traditional_apf_loses_on_table_7s_metrics() -> None:
    """Paper Table 7: the traditional APF does not reach the target and comes closer to the
    obstacles than the improved controller (ours by collisions, not by being trapped:
    docs/results/formation.md)."""
    improved, traditional = (_paper_urban_summary(n) for n in ("hierarchical", "traditional_apf"))
    assert improved["target_reached"] and not traditional["target_reached"]
    assert traditional["min_obstacle_distance"] < improved["min_obstacle_distance"]
    assert traditional["collisions"] > improved["collisions"] == 0
