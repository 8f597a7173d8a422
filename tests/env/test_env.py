"""Behaviour of UAVFormationEnv: dynamics wiring, episode end, infos, bad input, determinism."""

from __future__ import annotations

import copy
import dataclasses
import math
import pickle
from typing import Any

import numpy as np
import pytest

from uav_env import urban_formation_v1
from uav_env.control.formation import formation_offsets
from uav_env.env import UAVFormationEnv
from uav_env.scenario.scene import Box, DynamicObstacle

from .envkit import SMALL_PATH, SMALL_SCENE, make_small_env

ZERO = np.zeros(3, dtype=np.float32)


def zeros(env: UAVFormationEnv) -> dict[str, np.ndarray]:
    return {a: ZERO for a in env.agents}


# A box whose face is 0.5 m from uav_2's start (2, 8, 5): closer than δ_safe = 0.8 m.
# uav_2 starts at (2, 8, 5), 1.0 m from a box that then shuttles at 8 m/s between y = 6.0
# and 6.5 (a loop through two waypoints, the second back at the start): one step (0.05 s)
# later it is 0.6 m away, a collision (δ_safe = 0.8 m). Every start is free (the env checks
# it), the crash is the first step.
CRASH_SCENE = dataclasses.replace(
    SMALL_SCENE,
    name="crash_test",
    dynamic=(
        *SMALL_SCENE.dynamic,
        DynamicObstacle(
            shape=Box(center=(2.0, 6.0, 5.0), size=(2.0, 2.0, 10.0)),
            velocity=(0.0, 8.0, 0.0),
            motion="waypoints",
            waypoints=((2.0, 6.5, 5.0), (2.0, 6.0, 5.0)),
        ),
    ),
)


# --------------------------------------------------------------------------------------------
# reset, spaces, observations
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 3, 5, 9])
def test_observation_size_is_independent_of_n(n: int) -> None:
    env = make_small_env(num_uavs=n)
    try:
        obs, infos = env.reset(seed=0)
        assert env.agents == [f"uav_{i}" for i in range(n)]
        assert set(obs) == set(infos) == set(env.agents)
        size = env.layout.size
        # fixed part, goal distance, anchor, 4 neighbours, 4 obstacles, 16 ranges
        assert size == 8 * 3 + 1 + 10 + 4 * 10 + 4 * 7 + 16 == 119
        for a in env.agents:
            assert obs[a].shape == (size,) and obs[a].dtype == np.float32
            assert env.observation_space(a).contains(obs[a])
            assert env.observation_space(a) is env.observation_space(a)
            assert env.action_space(a) is env.action_space(a)
    finally:
        env.close()


def test_reset_infos_are_hand_computed(small_env: UAVFormationEnv) -> None:
    _, infos = small_env.reset(seed=0)
    # scene formation: U1 (4,10,5), U2 (2,12,5), U3 (2,8,5); nearest obstacles > r_u = 5 m away
    for a in small_env.agents:
        assert infos[a]["formation_error"] == pytest.approx(0.0, abs=1e-12)
        assert infos[a]["min_obstacle_distance"] == pytest.approx(5.0)
        assert infos[a]["min_neighbour_distance"] == pytest.approx(math.sqrt(8.0))
        assert infos[a]["collision"] is False


def test_generated_formation_when_scene_n_differs() -> None:
    env = make_small_env(num_uavs=5)
    try:
        env.reset(seed=0)
        expected = np.asarray(SMALL_SCENE.formation.positions[0]) + formation_offsets(5, "v")
        np.testing.assert_allclose(env.positions, expected)
        np.testing.assert_allclose(env.offsets, formation_offsets(5, "v"))
    finally:
        env.close()


def test_formation_shape_argument_overrides_scene() -> None:
    env = make_small_env(num_uavs=3, formation="line", spacing=3.0)
    try:
        env.reset(seed=0)
        np.testing.assert_allclose(env.offsets, formation_offsets(3, "line", 3.0))
    finally:
        env.close()


def test_state_matches_positions(small_env: UAVFormationEnv) -> None:
    small_env.reset(seed=0)
    small_env.step({a: np.array([1, 0, 0], np.float32) for a in small_env.agents})
    s = small_env.state()
    n = 3
    assert s.shape == (7 * n + 9,) and s.dtype == np.float32
    assert small_env.state_space.contains(s)
    np.testing.assert_allclose(s[: 3 * n], small_env.positions.ravel(), rtol=1e-6)
    np.testing.assert_allclose(s[3 * n : 6 * n], small_env.velocities.ravel(), rtol=1e-6)
    np.testing.assert_array_equal(s[6 * n : 7 * n], 1.0)
    np.testing.assert_allclose(s[7 * n : 7 * n + 3], small_env.leader.p, rtol=1e-6)


# --------------------------------------------------------------------------------------------
# dynamics wiring
# --------------------------------------------------------------------------------------------


def test_action_scaling_hand_computed(small_env: UAVFormationEnv) -> None:
    small_env.reset(seed=0)
    p0 = small_env.positions
    actions = {
        "uav_0": np.array([1.0, 0.0, 0.0], np.float32),
        "uav_1": np.array([1.0, 1.0, 0.0], np.float32),
        "uav_2": np.array([0.0, 0.0, 0.0], np.float32),
    }
    small_env.step(actions)
    dt, u_max = 0.05, 6.0
    # from rest: v = u dt, p = p0 + v dt; uav_1's (6, 6, 0) is saturated to norm 6
    v0 = np.array([u_max * dt, 0, 0])
    v1 = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0) * u_max * dt
    np.testing.assert_allclose(small_env.velocities[0], v0, atol=1e-12)
    np.testing.assert_allclose(small_env.velocities[1], v1, atol=1e-12)
    np.testing.assert_allclose(small_env.velocities[2], 0.0, atol=1e-12)
    np.testing.assert_allclose(small_env.positions[0], p0[0] + v0 * dt, atol=1e-12)
    np.testing.assert_allclose(small_env.positions[1], p0[1] + v1 * dt, atol=1e-12)


def test_out_of_range_actions_are_clipped() -> None:
    a, b = make_small_env(), make_small_env()
    try:
        a.reset(seed=0)
        b.reset(seed=0)
        a.step({ag: np.array([5.0, -3.0, 0.5], np.float32) for ag in a.agents})
        b.step({ag: np.array([1.0, -1.0, 0.5], np.float32) for ag in b.agents})
        np.testing.assert_array_equal(a.positions, b.positions)
    finally:
        a.close()
        b.close()


def test_dt_argument_changes_step() -> None:
    env = make_small_env(dt=0.1)
    try:
        env.reset(seed=0)
        env.step({ag: np.array([1.0, 0, 0], np.float32) for ag in env.agents})
        np.testing.assert_allclose(env.velocities[0], [0.6, 0, 0], atol=1e-12)
        assert env.mission.world.time == pytest.approx(0.1)
    finally:
        env.close()


def test_leader_moves_along_path(small_env: UAVFormationEnv) -> None:
    small_env.reset(seed=0)
    x0 = small_env.leader.p[0]
    for _ in range(20):
        small_env.step(zeros(small_env))
    assert small_env.leader.p[0] > x0  # the path runs along +x
    # followers did not move: their error is the leader's displacement
    _, _, _, _, infos = small_env.step(zeros(small_env))
    disp = np.linalg.norm(small_env.leader.p - np.asarray(SMALL_SCENE.formation.positions[0]))
    assert infos["uav_0"]["formation_error"] == pytest.approx(disp, rel=1e-9)


# --------------------------------------------------------------------------------------------
# episode end
# --------------------------------------------------------------------------------------------


def test_truncation_at_max_cycles() -> None:
    env = make_small_env(max_cycles=7)
    try:
        env.reset(seed=0)
        for k in range(7):
            _obs, _rew, term, trunc, infos = env.step(zeros(env))
            if k < 6:
                assert not any(trunc.values()) and env.agents
        assert all(trunc.values()) and not any(term.values())
        assert all(infos[a]["TimeLimit.truncated"] for a in infos)
        assert env.agents == []
        summary = env.episode_summary
        assert summary is not None and summary["target_reached"] is False
        assert summary["collisions"] == 0
        with pytest.raises(RuntimeError, match="ended"):
            env.step({})
    finally:
        env.close()


def test_success_ends_episode_for_all_at_the_step_it_arrives() -> None:
    # the leader starts within the goal tolerance and the UAVs in their slots: the first
    # step arrives (docs/model.md §6.1), and the summary's success is that step's
    path = np.array([[4.0, 10.0, 5.0], [6.0, 10.0, 5.0]])
    scene = dataclasses.replace(SMALL_SCENE, goal=(6.0, 10.0, 5.0))
    env = UAVFormationEnv(scene, 3, path=path, max_cycles=100)
    try:
        env.reset(seed=0)
        _obs, rew, term, trunc, infos = env.step(zeros(env))
        assert all(term.values()) and not any(trunc.values())
        assert env.agents == []
        # the goal bonus (w_goal = 10) is in the last reward
        assert all(r > 5.0 for r in rew.values())
        s = env.episode_summary
        assert s is not None and s["success"] is True and s["target_reached"] is True
        assert s["num_steps"] == 2 and s["flight_time"] == pytest.approx(env.config.dynamics.dt)
        assert s["trapped"] is False and s["trapped_at"] is None
        assert infos["uav_1"]["TimeLimit.truncated"] is False
        assert infos["uav_1"]["trapped"] is False
    finally:
        env.close()


def test_a_uav_outside_the_goal_tolerance_of_its_slot_keeps_the_mission_flying() -> None:
    path = np.array([[4.0, 10.0, 5.0], [6.0, 10.0, 5.0]])
    scene = dataclasses.replace(SMALL_SCENE, goal=(6.0, 10.0, 5.0))
    env = UAVFormationEnv(scene, 3, path=path, max_cycles=10)
    try:
        env.reset(seed=0)
        slots = env.trajectory().p[0]
        moved = slots.copy()
        moved[2, 1] += 1.1 * env.config.planner.eps_goal  # uav_2 beyond ε_goal of its slot
        env.reset(seed=0, options={"positions": moved})
        for _ in range(10):
            _obs, _rew, term, trunc, _infos = env.step(zeros(env))
        assert not any(term.values()) and all(trunc.values())
        s = env.episode_summary
        assert s is not None and s["target_reached"] is False and s["success"] is False
    finally:
        env.close()


def test_collision_terminates_agent_and_later_actions_are_ignored() -> None:
    env = UAVFormationEnv(CRASH_SCENE, 3, path=SMALL_PATH, max_cycles=20)
    try:
        _, infos = env.reset(seed=0)
        assert infos["uav_2"]["collision"] is False  # every start is free
        assert infos["uav_2"]["min_obstacle_distance"] == pytest.approx(1.0, abs=1e-3)
        _, rew, term, trunc, infos = env.step(zeros(env))
        assert term == {"uav_0": False, "uav_1": False, "uav_2": True}
        assert not any(trunc.values())
        assert infos["uav_2"]["collision"] is True
        assert infos["uav_2"]["min_obstacle_distance"] == pytest.approx(0.6, abs=1e-3)
        assert rew["uav_2"] < rew["uav_0"] - 5.0  # collision penalty w_collision = 10
        assert env.agents == ["uav_0", "uav_1"]
        frozen = env.positions[2]
        # an action (even NaN) for the finished agent is ignored
        actions = {**zeros(env), "uav_2": np.array([np.nan, 1, 1])}
        obs, rew, term, _trunc, infos = env.step(actions)
        assert set(obs) == {"uav_0", "uav_1"}
        np.testing.assert_array_equal(env.positions[2], frozen)
        assert env.alive.tolist() == [True, True, False]
        assert env.state()[6 * 3 + 2] == 0.0
        # the trajectory shows uav_2 flying in its crash step, and gone after it
        tr = env.trajectory()
        assert tr.alive[:, 2].tolist() == [True, True, False]
        while env.agents:
            env.step(zeros(env))
        summary = env.episode_summary
        assert summary is not None
        assert summary["obstacle_collisions"] >= 1
        assert summary["min_obstacle_distance"] == pytest.approx(0.6, abs=1e-3)
    finally:
        env.close()


def test_leaving_the_map_is_penalised_like_a_collision_and_never_pays() -> None:
    # uav_2 climbs out of the 10 m high map box (lost once 2 m beyond it); the others hover.
    # Its lost step costs the collision penalty, and its return until then stays below a
    # hovering UAV's: leaving can never be a way to stop paying the formation penalty.
    cfg = {"env": {"lost_margin": 2.0}}
    env = make_small_env(max_cycles=400, config=cfg)
    try:
        env.reset(seed=0)
        up = {**zeros(env), "uav_2": np.array([0.0, 0.0, 1.0], np.float32)}
        returns = dict.fromkeys(env.agents, 0.0)
        while "uav_2" in env.agents:
            _, rew, term, trunc, infos = env.step({a: up[a] for a in env.agents})
            for a, r in rew.items():
                returns[a] += r
            assert not any(trunc.values()), "uav_2 never left the map"
        assert infos["uav_2"]["lost"] is True and infos["uav_2"]["collision"] is False
        assert term["uav_2"] is True and not term["uav_0"]
        assert env.positions[2, 2] > SMALL_SCENE.bounds_max[2] + 2.0
        w = env.config.reward.w_collision
        assert rew["uav_2"] < rew["uav_1"] - 0.9 * w  # the lost step pays the penalty
        assert returns["uav_2"] < returns["uav_1"]
        assert env.agents == ["uav_0", "uav_1"]
    finally:
        env.close()


def test_collision_penalised_but_continues_when_configured() -> None:
    from uav_env.config import Config, override

    cfg = override(Config(), {"env": {"terminate_on_collision": False}})
    env = UAVFormationEnv(CRASH_SCENE, 3, path=SMALL_PATH, max_cycles=20, config=cfg)
    try:
        env.reset(seed=0)
        _, rew, term, _, infos = env.step(zeros(env))
        assert not any(term.values())
        assert infos["uav_2"]["collision"] is True
        assert rew["uav_2"] < rew["uav_0"] - 5.0
        assert env.agents == ["uav_0", "uav_1", "uav_2"]
    finally:
        env.close()


def test_inter_uav_collision_terminates_both() -> None:
    from uav_env.config import Config, override

    cfg = override(Config(), {"safety": {"r_s": 3.0}})  # start spacing 2.83 m < r_s
    env = UAVFormationEnv(SMALL_SCENE, 3, path=SMALL_PATH, max_cycles=20, config=cfg)
    try:
        env.reset(seed=0)
        _, _, term, _, _infos = env.step(zeros(env))
        assert all(term.values())  # every UAV is within 2.83 m of another
        assert env.agents == []
        assert env.episode_summary is not None
    finally:
        env.close()


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------


def test_step_before_reset_raises(small_env: UAVFormationEnv) -> None:
    with pytest.raises(RuntimeError, match="before reset"):
        small_env.step({})
    with pytest.raises(RuntimeError, match="before reset"):
        small_env.state()
    with pytest.raises(RuntimeError, match="before reset"):
        small_env.trajectory()


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        (np.array([np.nan, 0, 0], np.float32), "uav_1.*not finite"),
        (np.array([0, np.inf, 0]), "uav_1.*not finite"),
        (np.zeros(2, np.float32), r"uav_1.*shape \(3,\)"),
        (np.zeros((1, 3), np.float32), r"uav_1.*shape \(3,\)"),
        (np.array(["a", "b", "c"]), "uav_1.*dtype"),
        (np.array([1 + 1j, 0, 0]), "uav_1.*dtype"),
        (np.array([True, False, True]), "uav_1.*dtype"),
        ([0.0, None, 0.0], "uav_1.*dtype"),
    ],
)
def test_bad_action_raises_and_changes_nothing(
    small_env: UAVFormationEnv, bad: Any, match: str
) -> None:
    small_env.reset(seed=0)
    small_env.step(zeros(small_env))
    before = (small_env.state().copy(), small_env.mission.world.time, len(small_env.trajectory().t))
    actions = {**zeros(small_env), "uav_1": bad}
    with pytest.raises(ValueError, match=match):
        small_env.step(actions)
    np.testing.assert_array_equal(small_env.state(), before[0])
    assert small_env.mission.world.time == before[1]
    assert len(small_env.trajectory().t) == before[2]
    # and the env still steps exactly like an untouched twin
    twin = make_small_env()
    try:
        twin.reset(seed=0)
        twin.step(zeros(twin))
        o1, *_ = small_env.step(zeros(small_env))
        o2, *_ = twin.step(zeros(twin))
        for a in o1:
            np.testing.assert_array_equal(o1[a], o2[a])
    finally:
        twin.close()


def test_unknown_agent_raises_key_error(small_env: UAVFormationEnv) -> None:
    small_env.reset(seed=0)
    with pytest.raises(KeyError, match="uav_7"):
        small_env.step({**zeros(small_env), "uav_7": ZERO})


def test_missing_action_raises(small_env: UAVFormationEnv) -> None:
    small_env.reset(seed=0)
    with pytest.raises(ValueError, match=r"missing.*uav_2"):
        small_env.step({"uav_0": ZERO, "uav_1": ZERO})


def test_actions_not_a_dict_raises(small_env: UAVFormationEnv) -> None:
    small_env.reset(seed=0)
    with pytest.raises(ValueError, match="dict"):
        small_env.step([ZERO, ZERO, ZERO])  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"num_uavs": 0}, ValueError, "num_uavs"),
        ({"num_uavs": 2.5}, ValueError, "num_uavs"),
        ({"num_uavs": True}, ValueError, "num_uavs"),
        ({"render_mode": "ansi"}, ValueError, "render_mode"),
        ({"max_cycles": 0}, ValueError, "max_cycles"),
        ({"formation": "circle"}, ValueError, "formation"),
        ({"dt": -0.1}, ValueError, "dt"),
        ({"path": np.zeros((1, 3))}, ValueError, "path"),
        ({"path": np.array([[0, 0, 0], [np.nan, 0, 0]])}, ValueError, "path: waypoint 1"),
        ({"scenario": 42}, ValueError, "scenario"),
        ({"scenario": "no_such_scene_xyz"}, ValueError, "no_such_scene_xyz"),
        ({"scenario": "random_city", "path": SMALL_PATH}, ValueError, "random_city"),
        ({"speed": 3}, TypeError, "speed"),
    ],
)
def test_bad_constructor_arguments(kwargs: dict[str, Any], exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        make_small_env(**kwargs)


def test_module_factories_reject_unknown_keywords() -> None:
    with pytest.raises(TypeError, match="colour"):
        urban_formation_v1.parallel_env(colour="red")
    with pytest.raises(TypeError, match="colour"):
        urban_formation_v1.env(colour="red")


def test_render_without_mode_warns(small_env: UAVFormationEnv) -> None:
    small_env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode=None"):
        assert small_env.render() is None


# --------------------------------------------------------------------------------------------
# observations, determinism, copies
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [3, 5, 9])
def test_observations_stay_in_space_for_whole_episode(n: int) -> None:
    env = make_small_env(num_uavs=n, max_cycles=60)
    try:
        obs, _ = env.reset(seed=n)
        rng = np.random.default_rng(n)
        steps = 0
        while env.agents:
            for a, o in obs.items():
                assert env.observation_space(a).contains(o), (a, steps)
            assert env.state_space.contains(env.state())
            obs, *_ = env.step({a: rng.uniform(-1, 1, 3).astype(np.float32) for a in env.agents})
            steps += 1
        assert steps == 60
    finally:
        env.close()


def test_observations_do_not_share_buffers(small_env: UAVFormationEnv) -> None:
    obs0, _ = small_env.reset(seed=0)
    kept = {a: o.copy() for a, o in obs0.items()}
    obs1, *_ = small_env.step({a: np.array([1, 0, 0], np.float32) for a in small_env.agents})
    for a in obs0:
        np.testing.assert_array_equal(obs0[a], kept[a])
        assert not np.shares_memory(obs0[a], obs1[a])
    obs1["uav_0"][:] = 0.5  # a caller scribbling on its observation changes nothing else
    assert not np.all(obs1["uav_1"] == 0.5)


def _rollout(seed: int, steps: int = 30) -> list[Any]:
    env = make_small_env(num_uavs=5, max_cycles=steps, config={"env": {"init_noise": 0.3}})
    try:
        obs, _ = env.reset(seed=seed)
        for a in env.possible_agents:
            env.action_space(a).seed(seed)
        out: list[Any] = [obs]
        while env.agents:
            out.append(env.step({a: env.action_space(a).sample() for a in env.agents}))
        out.append(env.trajectory())
        return out
    finally:
        env.close()


def test_same_seed_same_trajectory_different_seed_differs() -> None:
    from gymnasium.utils.env_checker import data_equivalence

    a, b, c = _rollout(3), _rollout(3), _rollout(4)
    assert len(a) == 32
    for x, y in zip(a[:-1], b[:-1], strict=True):
        assert data_equivalence(x, y)
    np.testing.assert_array_equal(a[-1].p, b[-1].p)
    assert not np.array_equal(a[-1].p, c[-1].p)


@pytest.mark.parametrize("seed", [-1, 1.5, "7", True])
def test_a_seed_that_is_not_a_non_negative_integer_is_refused_by_name(seed: object) -> None:
    env = make_small_env()
    try:
        env.reset(seed=3)
        p = env.positions
        with pytest.raises(ValueError, match=r"seed: expected a non-negative integer or None"):
            env.reset(seed=seed)  # type: ignore[arg-type]
        np.testing.assert_array_equal(env.positions, p)  # nothing changed
        env.reset(seed=np.int64(3))
        np.testing.assert_array_equal(env.positions, p)
    finally:
        env.close()


def test_step_after_close_says_reset_flies_again() -> None:
    env = make_small_env()
    try:
        env.reset(seed=0)
        env.close()
        with pytest.raises(RuntimeError, match=r"after close\(\); call reset\(\) to fly again"):
            env.step({a: np.zeros(3) for a in env.agents})
        env.reset(seed=0)
        env.step({a: np.zeros(3) for a in env.agents})  # reopened
    finally:
        env.close()


def test_reset_without_seed_continues_generator() -> None:
    env = make_small_env(config={"env": {"init_noise": 0.5}})
    try:
        env.reset(seed=1)
        p1 = env.positions
        env.reset()
        p2 = env.positions
        env.reset(seed=1)
        np.testing.assert_array_equal(env.positions, p1)
        assert not np.array_equal(p1, p2)
    finally:
        env.close()


@pytest.mark.parametrize("clone", [pickle.loads, copy.deepcopy])
def test_pickled_and_copied_envs_are_independent(clone: Any) -> None:
    env = make_small_env()
    try:
        env.reset(seed=0)
        env.step(zeros(env))
        twin = clone(pickle.dumps(env)) if clone is pickle.loads else clone(env)
        acts = {a: np.array([0.5, -0.2, 0.1], np.float32) for a in env.agents}
        o1, *_ = env.step(acts)
        env.close()  # closing the original must not break the copy (own PyBullet client)
        o2, *_ = twin.step(acts)
        for a in o1:
            np.testing.assert_array_equal(o1[a], o2[a])
        twin.close()
    finally:
        env.close()


def test_trajectory_records_every_step(small_env: UAVFormationEnv) -> None:
    small_env.reset(seed=0)
    for _ in range(5):
        small_env.step(zeros(small_env))
    tr = small_env.trajectory()
    assert tr.p.shape == (6, 3, 3) and tr.alive.shape == (6, 3)
    np.testing.assert_allclose(np.diff(tr.t), 0.05)
    np.testing.assert_array_equal(tr.p[-1], small_env.positions)


# --------------------------------------------------------------------------------------------
# mission layer: planning, caching, random-city pool
# --------------------------------------------------------------------------------------------


def _fresh_caches() -> None:
    from uav_env.guidance import mission

    mission.path_cache().clear()
    mission._DISK_CACHES.clear()


def test_global_path_is_planned_once_per_scene_and_seed() -> None:

    from .envkit import StraightLinePlanner

    _fresh_caches()
    planner = StraightLinePlanner()
    envs = [UAVFormationEnv(SMALL_SCENE, 3, planner=planner) for _ in range(2)]
    for env in envs:
        env.reset(seed=0)
        env.reset(seed=1)
    assert planner.calls == 1
    np.testing.assert_allclose(envs[0].mission.path[0], SMALL_SCENE.start)
    np.testing.assert_allclose(envs[0].mission.path[-1], SMALL_SCENE.goal)
    other = UAVFormationEnv(SMALL_SCENE, 3, planner=planner, config={"mission": {"plan_seed": 5}})
    other.reset(seed=0)
    assert planner.calls == 2  # another planner seed is another plan
    for env in (*envs, other):
        env.close()


def test_plan_seed_minus_one_draws_from_reset_generator() -> None:

    from .envkit import StraightLinePlanner

    _fresh_caches()
    planner = StraightLinePlanner()
    env = UAVFormationEnv(SMALL_SCENE, 3, planner=planner, config={"mission": {"plan_seed": -1}})
    env.reset(seed=0)
    env.reset(seed=0)
    assert planner.calls == 1
    env.reset(seed=1)
    assert planner.calls == 2
    env.close()


def test_disk_cache_survives_the_memory_cache(tmp_path: Any) -> None:

    from .envkit import StraightLinePlanner

    _fresh_caches()
    planner = StraightLinePlanner()
    mcfg = {"mission": {"cache_dir": str(tmp_path)}}
    env = UAVFormationEnv(SMALL_SCENE, 3, planner=planner, config=mcfg)
    env.reset(seed=0)
    files = list(tmp_path.glob("*.npy"))
    assert len(files) == 1
    _fresh_caches()  # as in a new process
    env2 = UAVFormationEnv(SMALL_SCENE, 3, planner=planner, config=mcfg)
    env2.reset(seed=0)
    assert planner.calls == 1
    np.testing.assert_array_equal(env2.mission.path, np.load(files[0]))
    env.close()
    env2.close()


def test_planning_failure_names_scene_and_planner() -> None:

    from .envkit import StraightLinePlanner

    _fresh_caches()
    planner = StraightLinePlanner(solved=False)
    env = UAVFormationEnv(SMALL_SCENE, 3, planner=planner, config={"mission": {"plan_attempts": 3}})
    with pytest.raises(RuntimeError, match=r"small_test.*straight_line_test.*0\.\.2"):
        env.reset(seed=0)
    assert planner.calls == 3
    env.close()


def test_scene_key_ignores_source_and_sees_content(tmp_path: Any) -> None:
    from uav_env.guidance.mission import scene_key

    same = dataclasses.replace(SMALL_SCENE, source=tmp_path / "x.yaml")
    moved = dataclasses.replace(SMALL_SCENE, goal=(35.0, 10.0, 5.0))
    assert scene_key(same) == scene_key(SMALL_SCENE)
    assert scene_key(moved) != scene_key(SMALL_SCENE)


def test_random_city_pool(monkeypatch: pytest.MonkeyPatch) -> None:
    from uav_env.guidance import mission

    from .envkit import StraightLinePlanner

    _fresh_caches()
    built: list[int] = []

    def fake_city(seed: int) -> Any:
        built.append(seed)
        return dataclasses.replace(SMALL_SCENE, name=f"city_{seed}", goal=(20.0 + seed, 10, 5))

    monkeypatch.setattr(mission, "random_city_scene", fake_city)
    planner = StraightLinePlanner()
    env = UAVFormationEnv(
        "random_city", 3, planner=planner, config={"mission": {"pool_size": 3, "pool_seed": 10}}
    )
    goals = set()
    for k in range(30):
        env.reset(seed=k)
        goals.add(env.mission.scene.goal)
    assert sorted(built) == [10, 11, 12]  # every pooled city was generated once
    assert planner.calls == 3
    assert goals == {(30.0, 10, 5), (31.0, 10, 5), (32.0, 10, 5)}
    env.close()


def test_random_city_without_pool_makes_a_city_per_reset(monkeypatch: pytest.MonkeyPatch) -> None:
    from uav_env.guidance import mission

    from .envkit import StraightLinePlanner

    _fresh_caches()
    built: list[int] = []

    def fake_city(seed: int) -> Any:
        built.append(seed)
        return dataclasses.replace(SMALL_SCENE, name=f"city_{seed}")

    monkeypatch.setattr(mission, "random_city_scene", fake_city)
    env = UAVFormationEnv(
        "random_city", 3, planner=StraightLinePlanner(), config={"mission": {"pool_size": 0}}
    )
    for k in range(4):
        env.reset(seed=k)
    assert len(set(built)) == 4
    env.close()


def test_random_city_pool_replaces_unplannable_cities(monkeypatch: pytest.MonkeyPatch) -> None:
    from uav_env.guidance import mission

    from .envkit import StraightLinePlanner

    _fresh_caches()

    class PickyPlanner(StraightLinePlanner):
        def _solve(self, problem: Any, budget: Any, rng: Any) -> Any:
            result = super()._solve(problem, budget, rng)
            if problem.goal[0] == 31.0:  # city 1 cannot be planned
                result.solved = False
            return result

    monkeypatch.setattr(
        mission,
        "random_city_scene",
        lambda seed: dataclasses.replace(SMALL_SCENE, name=f"c{seed}", goal=(30.0 + seed, 10, 5)),
    )
    env = UAVFormationEnv(
        "random_city", 3, planner=PickyPlanner(),
        config={"mission": {"pool_size": 2, "plan_attempts": 1}},
    )  # fmt: skip
    goals = set()
    for k in range(20):
        env.reset(seed=k)
        goals.add(env.mission.scene.goal[0])
    assert goals == {30.0, 32.0}  # city 1 was replaced by the next spare seed, 2
    env.close()


@pytest.mark.slow
def test_registered_planner_gives_a_free_path_on_paper_urban() -> None:
    """Through the registry with a real planner (RRT*, N_max = 7000): a collision-free path."""
    from uav_env.scenario.io import get_scene

    scene = get_scene("paper_urban")
    env = UAVFormationEnv(scene, 5, config={"mission": {"planner": "rrt_star"}}, max_cycles=5)
    try:
        env.reset(seed=0)
        path = env.mission.path
        np.testing.assert_allclose(path[0], scene.start)
        assert np.linalg.norm(path[-1] - np.asarray(scene.goal)) <= env.config.planner.eps_goal
        world = env.mission.world
        assert world.segments_free(
            path[:-1], path[1:], margin=0.75
        ).all()  # δ_safe = 0.8 less the check quantum
        length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
        assert 143.0 < length < 250.0  # straight line 143 m, blocked
        env.reset(seed=1)  # cached: same path
        np.testing.assert_array_equal(env.mission.path, path)
    finally:
        env.close()


# --------------------------------------------------------------------------------------------
# configuration: lidar, config files
# --------------------------------------------------------------------------------------------


def test_lidar_sees_the_nearby_building() -> None:
    from uav_env.config import Config, override

    cfg = override(Config(), {"env": {"n_lidar": 64}})
    env = UAVFormationEnv(CRASH_SCENE, 3, path=SMALL_PATH, config=cfg)
    try:
        obs, _ = env.reset(seed=0)
        assert env.layout.size == 119 + 64
        lidar = env.layout.decode(obs["uav_2"])["lidar"]
        assert lidar.shape == (64,) and np.all((lidar >= 0) & (lidar <= 1))
        # the box face is 1.0 m away along -y: the ray closest to -y hits at ≈ 1.0 / 10 m
        from uav_env.sim.sensing import lidar_directions

        dirs = lidar_directions(64)
        k = int(np.argmax(dirs @ np.array([0.0, -1.0, 0.0])))
        cos = float(dirs[k] @ np.array([0.0, -1.0, 0.0]))
        assert lidar[k] == pytest.approx(1.0 / cos / 10.0, abs=0.01)
        lidar0 = env.layout.decode(obs["uav_0"])["lidar"]
        assert lidar0.min() > lidar.min()
        for a in env.agents:
            assert env.observation_space(a).contains(obs[a])
    finally:
        env.close()


def test_config_file_overrides(tmp_path: Any) -> None:
    file = tmp_path / "run.yaml"
    file.write_text("env:\n  k_neighbours: 2\n  k_obstacles: 1\ndynamics:\n  u_max: 3.0\n")
    env = make_small_env(config=file)
    try:
        obs, _ = env.reset(seed=0)
        assert env.layout.size == 24 + 1 + 10 + 2 * 10 + 1 * 7 + 16
        assert obs["uav_0"].shape == (env.layout.size,)
        env.step({a: np.array([1.0, 0, 0], np.float32) for a in env.agents})
        np.testing.assert_allclose(env.velocities[0], [3.0 * 0.05, 0, 0], atol=1e-12)
    finally:
        env.close()
    bad = tmp_path / "bad.yaml"
    bad.write_text("env:\n  k_neighbors: 2\n")
    with pytest.raises(ValueError, match=r"bad\.yaml.*k_neighbors"):
        make_small_env(config=bad)


# --------------------------------------------------------------------------------------------
# reset options, reward terms
# --------------------------------------------------------------------------------------------


def test_reset_positions_option(small_env: UAVFormationEnv) -> None:
    start = np.array([[5.0, 11.0, 5.0], [3.0, 14.0, 5.0], [3.0, 6.0, 4.0]])
    _, infos = small_env.reset(seed=0, options={"positions": start})
    np.testing.assert_array_equal(small_env.positions, start)
    e = start - (np.asarray(SMALL_SCENE.formation.positions[0]) + small_env.offsets)
    assert infos["uav_2"]["formation_error"] == pytest.approx(float(np.linalg.norm(e[2])))
    small_env.reset(seed=0)  # without the option: the formation slots again
    np.testing.assert_array_equal(small_env.positions, np.asarray(SMALL_SCENE.formation.positions))


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"positions": np.zeros((2, 3))}, r"positions.*\(3, 3\)"),
        ({"positions": [[0, 0, 0], [1, 1, np.nan], [2, 2, 2]]}, r"positions'\]\[1\]"),
        ({"city": 0}, "random_city"),
        ("positions", "dict"),
    ],
)
def test_bad_reset_options(small_env: UAVFormationEnv, options: Any, match: str) -> None:
    small_env.reset(seed=0)
    small_env.step(zeros(small_env))
    before = small_env.state().copy()
    with pytest.raises(ValueError, match=match):
        small_env.reset(seed=1, options=options)
    np.testing.assert_array_equal(small_env.state(), before)


def test_unknown_reset_option_warns(small_env: UAVFormationEnv) -> None:
    with pytest.warns(UserWarning, match=r"unknown keys \['colour'\]"):
        small_env.reset(seed=0, options={"colour": 1})
    assert small_env.agents


def test_reset_city_option(monkeypatch: pytest.MonkeyPatch) -> None:
    from uav_env.guidance import mission

    from .envkit import StraightLinePlanner

    _fresh_caches()
    monkeypatch.setattr(
        mission,
        "random_city_scene",
        lambda seed: dataclasses.replace(SMALL_SCENE, name=f"c{seed}", goal=(30.0 + seed, 10, 5)),
    )
    env = UAVFormationEnv(
        "random_city", 3, planner=StraightLinePlanner(), config={"mission": {"pool_size": 3}}
    )
    try:
        for k in (2, 0, 1, 2):
            env.reset(seed=0, options={"city": k})
            assert env.mission.scene.goal[0] == 30.0 + k
        for bad in (3, -1, 1.0, True):
            with pytest.raises(ValueError, match="city"):
                env.reset(options={"city": bad})
    finally:
        env.close()


def test_reward_terms_sum_to_the_reward(small_env: UAVFormationEnv) -> None:
    small_env.reset(seed=0)
    assert small_env.reward_terms == {}
    _, rew, *_ = small_env.step({a: np.array([0.5, 0, 0], np.float32) for a in small_env.agents})
    terms = small_env.reward_terms
    assert {"formation", "progress", "proximity", "collision", "control", "goal"} <= set(terms)
    total = sum(terms.values())
    for i, a in enumerate(small_env.possible_agents):
        assert rew[a] == pytest.approx(float(total[i]))
    # control term: w_control ‖u‖² / u_max² with u = 0.5 u_max along x
    assert terms["control"][0] == pytest.approx(-0.01 * 0.25)


@pytest.mark.parametrize("as_str", [False, True])
def test_scenario_from_a_scene_file(as_str: bool) -> None:
    from pathlib import Path

    import uav_env.scenario

    from .envkit import StraightLinePlanner

    file = Path(uav_env.scenario.__file__).parent / "data" / "paper_urban.yaml"
    env = UAVFormationEnv(str(file) if as_str else file, 5, planner=StraightLinePlanner())
    try:
        env.reset(seed=0)
        assert env.mission.scene.name == "paper_urban"
        assert len(env.mission.scene.dynamic) == 2
        np.testing.assert_allclose(env.positions[0], (2.0, 30.0, 5.0))  # paper Table 5, U1
    finally:
        env.close()


# --------------------------------------------------------------------------------------------
# the step's unchecked fast paths give what the validated public functions give
# --------------------------------------------------------------------------------------------


def test_step_equals_the_validated_functions_on_the_env_state() -> None:
    from uav_env.config import Config, override
    from uav_env.sim.dynamics import integrate, saturate_norm
    from uav_env.sim.sensing import lidar_directions
    from uav_env.task.observation import ObservationScale, encode_observations
    from uav_env.task.rewards import reward_terms, total_reward

    cfg = override(Config(), {"env": {"n_lidar": 6, "k_neighbours": 2}})
    env = UAVFormationEnv(CRASH_SCENE, 4, path=SMALL_PATH, config=cfg, max_cycles=60)
    scale = ObservationScale.from_config(cfg)
    dirs = lidar_directions(6) * cfg.env.lidar_range
    rng = np.random.default_rng(0)
    try:
        env.reset(seed=0)
        dead_seen = False
        while env.agents:
            actions = {a: rng.uniform(-1.2, 1.2, 3).astype(np.float32) for a in env.agents}
            p0, v0, alive0 = env.positions, env.velocities, env.alive
            obs, rew, *_ = env.step(actions)
            # dynamics: the UAVs that flew moved as integrate() says
            a_full = np.zeros((4, 3))
            for a, act in actions.items():
                a_full[env.possible_agents.index(a)] = act
            u = saturate_norm(np.clip(a_full, -1, 1) * cfg.dynamics.u_max, cfg.dynamics.u_max)
            p1, v1 = integrate(p0, v0, u, cfg.dynamics)
            np.testing.assert_array_equal(env.positions[alive0], p1[alive0])
            np.testing.assert_array_equal(env.velocities[alive0], v1[alive0])
            # observations: the validated encoder on the env's state and fresh world queries
            leader, world = env.leader, env.mission.world
            p, v = env.positions, env.velocities
            hits = world.nearby_obstacles(p, cfg.safety.r_u, cfg.env.k_ranges)
            origins = np.repeat(p, 6, axis=0)
            lidar = world.ray_cast(origins, origins + np.tile(dirs, (4, 1))).fraction
            e_p = p - (leader.p + env.offsets)
            want = encode_observations(
                env.layout, p, v, e_p, v - leader.v, leader.p, leader.v, leader.local_target,
                env.path_points(), np.asarray(env.mission.scene.goal), hits.point,
                hits.velocity, np.isfinite(hits.distance), alive0, lidar.reshape(4, 6), scale,
            )  # fmt: skip
            # rewards: the validated reward terms of the same quantities
            terms = env.reward_terms
            want_terms = reward_terms(
                np.linalg.norm(e_p, axis=1), terms["progress"][0] / cfg.reward.w_progress,
                np.minimum(hits.distance[:, 0], cfg.safety.r_u), terms["collision"] < 0, u,
                bool(terms["goal"][0] > 0), cfg.reward, cfg.safety, cfg.dynamics.u_max,
            )  # fmt: skip
            total = total_reward(want_terms)
            for a in obs:
                i = env.possible_agents.index(a)
                np.testing.assert_array_equal(obs[a], want[i])
                assert rew[a] == pytest.approx(total[i], rel=1e-12, abs=1e-12)
            dead_seen |= not env.alive.all()
        assert dead_seen  # uav_2 crashed into the box beside it: masking paths ran too
    finally:
        env.close()
