"""The one definition of how a mission ends (docs/model.md §6.1): the pure rules, and the env
ending its episodes at exactly the steps the episode summary finds."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.env.envkit import SMALL_PATH, SMALL_SCENE
from uav_env.env import UAVFormationEnv
from uav_env.scenario.scene import Box
from uav_env.task.metrics import Trajectory, formation_summary
from uav_env.task.outcome import (
    NEVER_HELD,
    arrived,
    flying_mean,
    since_held,
    slot_distances,
    trap_steps,
    trapped,
)
from uav_env.vector import make_vector_env


def test_arrived_needs_the_leader_and_every_flying_uav_within_the_tolerance() -> None:
    slots = np.array([[1.0, 2.9, 5.0], [1.0, 2.9, 5.0], [1.0, 3.1, 0.0]])
    alive = np.array([[True, True, False], [True, True, True], [True, True, True]])
    got = arrived(np.array([2.0, 2.0, 2.0]), slots, alive, 3.0)
    assert got.tolist() == [True, False, False]  # a finished UAV is not waited for
    assert not arrived(np.array([3.5]), slots[:1], alive[:1], 3.0)[0]  # the leader too far
    assert not arrived(np.array([0.0]), slots[:1], np.zeros((1, 3), bool), 3.0)[0]  # nobody


def test_slot_distances_and_the_flying_mean() -> None:
    e_p = np.array([[[1.0, 0.0, 0.0], [0.0, -2.0, 0.0]]])  # (1, 2, 3)
    d = slot_distances(e_p, np.array([[3.0, 4.0, 0.0]]), np.array([3.0, 0.0, 0.0]))
    np.testing.assert_allclose(d, [[np.hypot(1.0, 4.0), 2.0]])
    assert flying_mean(d, np.array([[False, True]]))[0] == 2.0
    assert np.isnan(flying_mean(d, np.zeros((1, 2), bool))[0])


def test_trapped_needs_both_the_leader_and_the_uavs_stalled() -> None:
    here, there = np.zeros((3, 3)), np.array([[0.5, 0.0, 0.0], [0.5, 0, 0], [5.0, 0, 0]])
    then, now = np.array([10.0, 10.0, 10.0]), np.array([9.5, 8.0, 9.5])
    assert trapped(then, now, here, there, 1.0).tolist() == [True, False, False]
    assert not trapped(np.array([np.nan]), np.array([np.nan]), here[:1], here[:1], 1.0)[0]


@pytest.mark.parametrize(("window", "dt"), [(0.0, 0.05), (20.0, 0.0), (float("nan"), 0.05)])
def test_trap_steps_refuses_a_window_or_step_that_is_not_positive(window: float, dt: float) -> None:
    with pytest.raises(ValueError, match="window and dt"):
        trap_steps(window, dt)


def test_trap_steps_rounds_the_window_to_steps() -> None:
    assert trap_steps(20.0, 0.05) == 400 and trap_steps(0.01, 0.05) == 1


# A wall across SMALL_SCENE at x = 20 with no gap: the path (the leader's) goes through it;
# hovering UAVs never follow, so the leader waits for them (F_form) and the mission stalls.
WALL_SCENE = dataclasses.replace(
    SMALL_SCENE,
    name="wall_test",
    static=(Box(center=(20.0, 10.0, 5.0), size=(1.0, 20.0, 10.0)),),
    dynamic=(),
)


def _fly_hovering(env: UAVFormationEnv, steps: int) -> tuple[int, dict[str, object]]:
    env.reset(seed=0)
    zero = np.zeros(3, dtype=np.float32)
    for k in range(1, steps + 1):
        _o, _r, term, trunc, infos = env.step({a: zero for a in env.agents})
        if not env.agents:
            return k, {"term": term, "trunc": trunc, "infos": infos}
    return steps, {}


def test_the_env_ends_a_trapped_mission_at_the_step_its_summary_finds() -> None:
    cfg = {"metrics": {"trap_window": 2.0}}
    env = UAVFormationEnv(WALL_SCENE, 3, path=SMALL_PATH, max_cycles=2000, config=cfg)
    try:
        k, end = _fly_hovering(env, 2000)
        assert end and k < 2000  # ended early, not at the step limit
        assert all(end["trunc"].values()) and not any(end["term"].values())  # type: ignore[attr-defined]
        assert all(i["trapped"] for i in end["infos"].values())  # type: ignore[attr-defined]
        s = env.episode_summary
        assert s is not None and s["trapped"] is True and s["success"] is False
        traj = env.trajectory()
        assert s["num_steps"] == k + 1 and s["trapped_time"] == traj.t[-1] - traj.t[0]
        np.testing.assert_array_equal(s["trapped_at"], traj.leader_p[-1])
    finally:
        env.close()


def test_without_end_trapped_the_mission_flies_on_and_the_summary_finds_the_same_step() -> None:
    cfg = {"metrics": {"trap_window": 2.0}}
    ends = {}
    for end_trapped in (True, False):
        config = {**cfg, "env": {"end_trapped": end_trapped}}
        env = UAVFormationEnv(WALL_SCENE, 3, path=SMALL_PATH, max_cycles=600, config=config)
        try:
            k, _ = _fly_hovering(env, 600)
            s = env.episode_summary
            assert s is not None and s["trapped"] is True
            ends[end_trapped] = (k, s["trapped_time"], s["trapped_at"])
        finally:
            env.close()
    assert ends[False][0] == 600 > ends[True][0]  # flew to the step limit
    assert ends[False][1:] == ends[True][1:]  # the same trapped step, found afterwards


def test_since_held_counts_the_steps_since_the_leader_last_waited() -> None:
    held = np.array([False, True, False, False, True, False])
    got = since_held(held)
    assert got[1:].tolist() == [0, 1, 2, 0, 1] and got[0] == NEVER_HELD


def _stalled(steps: int, held: np.ndarray | None) -> Trajectory:
    """A hovering 2-UAV formation 10 m from the goal: no step makes progress."""
    t = np.arange(steps) * 0.5
    p = np.zeros((steps, 2, 3))
    return Trajectory(
        t=t, p=p, v=np.zeros_like(p), e_p=np.zeros_like(p), leader_p=np.zeros((steps, 3)),
        min_obs_dist=np.full((steps, 2), 5.0), modes=None, alive=np.ones((steps, 2), bool),
        goal=np.array([10.0, 0.0, 0.0]), leader_held=held,
    )  # fmt: skip


def test_a_wait_for_a_moving_obstacle_does_not_count_toward_trapped() -> None:
    kw = {"goal_tolerance": 3.0, "r_s": 0.3, "delta_safe": 0.8, "settle_threshold": 1.0,
          "settle_steps": 2, "trap_window": 2.0, "trap_progress": 1.0}  # fmt: skip
    # K = 4 steps of 0.5 s
    assert formation_summary(_stalled(12, None), **kw)["trapped_time"] == 2.0
    held = np.zeros(12, dtype=bool)
    held[2] = True  # the leader waited at step 2: trapped from step 6 (2 + K) only
    assert formation_summary(_stalled(12, held), **kw)["trapped_time"] == 3.0
    held[::3] = True  # a wait every 3 steps: never K quiet steps
    assert formation_summary(_stalled(12, held), **kw)["trapped"] is False
    with pytest.raises(ValueError, match="leader_held"):
        _stalled(12, np.zeros(11, dtype=bool))


def test_the_vector_env_ends_a_trapped_mission_at_the_parallel_envs_step() -> None:
    cfg = {"metrics": {"trap_window": 2.0}}
    env = UAVFormationEnv(WALL_SCENE, 3, path=SMALL_PATH, max_cycles=2000, config=cfg)
    try:
        k, _ = _fly_hovering(env, 2000)
    finally:
        env.close()
    venv = make_vector_env(2, WALL_SCENE, num_uavs=3, path=SMALL_PATH, max_cycles=2000,
                           config=cfg)  # fmt: skip
    try:
        venv.reset(seed=0)
        for step in range(1, k + 1):
            _obs, _rew, term, trunc, infos = venv.step(np.zeros((2, 3, 3), dtype=np.float32))
            if step < k:
                assert not infos["mission_done"].any()
        assert infos["mission_done"].all() and infos["trapped"].all()
        assert trunc.all() and not term.any() and not infos["success"].any()
    finally:
        venv.close()
