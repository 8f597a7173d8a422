"""``urban_formation_v2``: the return orders behaviours as a user would, and the collision
semantics of ``task.collision``.

The ordering test flies the shipped defaults (paper_urban and random cities, DASRRT* paths,
the default ``max_cycles``) with four policies and compares their returns: the controller
flying the mission, hovering in place (to the time limit: the truncation path), drifting
into the nearest obstacle at a quarter of u_max, and flying into it at full thrust from step
1 (both the dead-agent path: each UAV ends at its own collision, the others fly on).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from baselines import HierarchicalController
from uav_env import urban_formation_v1, urban_formation_v2
from uav_env.config import TaskConfig
from uav_env.env_v2 import UAVFormationEnvV2
from uav_env.task.rewards_v2 import TERMS, advance_arc, task_terms

from .envkit import SMALL_PATH, SMALL_SCENE

Policy = Callable[[Mapping[str, Any]], dict[str, npt.NDArray[np.float64]]]


def toward_nearest_obstacle(env: UAVFormationEnvV2, thrust: float) -> Policy:
    """Accelerate every live UAV at ``thrust`` (a fraction of u_max) toward the nearest
    obstacle point of the world (searched without a range limit)."""
    world = env.mission.world

    def act(obs: Mapping[str, Any]) -> dict[str, npt.NDArray[np.float64]]:
        p = env.positions
        hits = world.closest_obstacles(p, radius=1e6)
        out = {}
        for a in obs:
            i = env.possible_agents.index(a)
            d = hits.point[i] - p[i]
            out[a] = thrust * d / np.linalg.norm(d)
        return out

    return act


def hover(obs: Mapping[str, Any]) -> dict[str, npt.NDArray[np.float64]]:
    return {a: np.zeros(3) for a in obs}


def returns(env: UAVFormationEnvV2, make_policy: Callable[[], Policy], seed: int) -> np.ndarray:
    """(N,) each UAV's undiscounted return over one whole episode."""
    obs, _ = env.reset(seed=seed)
    policy = make_policy()
    reset = getattr(policy, "reset", None)
    if reset is not None:
        reset(seed=seed)
    total = dict.fromkeys(env.possible_agents, 0.0)
    while env.agents:
        obs, rew, *_ = env.step(policy(obs))
        for a, r in rew.items():
            total[a] += r
    return np.array([total[a] for a in env.possible_agents])


# paper_urban: two planner seeds; ten random cities the controller was not tuned on
ORDERING_CASES = [("paper_urban", 5), ("paper_urban", 6)] + [
    (f"random_city:{k}", 5) for k in range(10)
]


@pytest.mark.slow
@pytest.mark.parametrize(("scenario", "seed"), ORDERING_CASES)
def test_the_return_orders_controller_hover_drift_crash(scenario: str, seed: int) -> None:
    env = urban_formation_v2.parallel_env(
        scenario=scenario, num_uavs=5, config={"mission": {"plan_seed": seed}}
    )
    try:
        got = {
            "controller": returns(env, lambda: HierarchicalController.for_env(env), seed),
            "hover": returns(env, lambda: hover, seed),
            "drift": returns(env, lambda: toward_nearest_obstacle(env, 0.25), seed),
            "crash": returns(env, lambda: toward_nearest_obstacle(env, 1.0), seed),
        }
    finally:
        env.close()
    order = ["controller", "hover", "drift", "crash"]
    means = [float(got[k].mean()) for k in order]
    sums = [float(got[k].sum()) for k in order]
    for values in (means, sums):
        shown = dict(zip(order, values, strict=True))
        assert values == sorted(values, reverse=True) and len(set(values)) == 4, shown


# --------------------------------------------------------------------------------------------
# the terms
# --------------------------------------------------------------------------------------------


def _safety() -> Any:
    from uav_env.config import SafetyConfig

    return SafetyConfig()  # r_u = 5 m, δ_safe = 0.8 m


def test_terms_by_hand() -> None:
    cfg = TaskConfig()
    u = np.array([[6.0, 0.0, 0.0], [0.0, 0.0, 0.0]])  # full thrust, none
    terms = task_terms(
        ds=np.array([0.1, -0.05]),
        e_p_norm=np.array([5.0, 20.0]),  # half the formation scale, beyond it
        min_obs_dist=np.array([np.inf, 0.8]),  # nothing sensed, at δ_safe
        penalised=np.array([False, True]),
        u=u,
        success=False,
        steps_left=100,
        cfg=cfg,
        safety=_safety(),
        u_max=6.0,
    )
    assert set(terms) == set(TERMS)
    np.testing.assert_allclose(terms["progress"], [0.1, -0.05])
    np.testing.assert_allclose(terms["alive"], [0.022, 0.022])
    np.testing.assert_allclose(terms["formation"], [-0.005, -0.01])
    np.testing.assert_allclose(terms["proximity"], [0.0, -0.01])
    np.testing.assert_allclose(terms["control"], [-0.002, 0.0])
    np.testing.assert_allclose(terms["collision"], [0.0, -10.0])
    np.testing.assert_allclose(terms["goal"], [0.0, 0.0])


def test_the_shaping_of_a_live_uav_lies_between_zero_and_alive() -> None:
    cfg = TaskConfig()
    rng = np.random.default_rng(0)
    n = 2000
    u = rng.normal(size=(n, 3))
    u *= (6.0 * rng.uniform(0, 1, n) / np.linalg.norm(u, axis=1))[:, None]  # ‖u‖ ≤ u_max
    terms = task_terms(
        np.zeros(n), rng.uniform(0, 30, n), rng.uniform(-1, 8, n), np.zeros(n, bool), u,
        False, 0, cfg, _safety(), 6.0,
    )  # fmt: skip
    shaping = terms["alive"] + terms["formation"] + terms["proximity"] + terms["control"]
    assert shaping.min() >= 0.0 and shaping.max() <= cfg.alive + 1e-12
    assert shaping.min() < 0.1 * cfg.alive and shaping.max() > 0.9 * cfg.alive  # both ends met


def test_success_credits_the_alive_reward_of_the_steps_it_saves() -> None:
    cfg = TaskConfig()
    terms = task_terms(
        np.zeros(3), np.zeros(3), np.full(3, np.inf), np.zeros(3, bool), np.zeros((3, 3)),
        True, 250, cfg, _safety(), 6.0,
    )  # fmt: skip
    np.testing.assert_allclose(terms["goal"], cfg.w_goal + 250 * cfg.alive)


def test_advance_arc_is_capped_ahead_of_the_leader_and_rate_limited() -> None:
    cfg = TaskConfig(progress_step=0.5, ahead_max=5.0)
    s = advance_arc(
        np.array([10.0, 10.0, 10.0, 10.0]),
        np.array([10.2, 30.0, 2.0, 14.0]),  # a step, a jump ahead, a jump back, ahead
        s_cap=12.0,
        cfg=cfg,
    )
    np.testing.assert_allclose(s, [10.2, 10.5, 9.5, 10.5])


# --------------------------------------------------------------------------------------------
# the env
# --------------------------------------------------------------------------------------------


def small_v2(**kwargs: Any) -> UAVFormationEnvV2:
    kwargs.setdefault("max_cycles", 60)
    return urban_formation_v2.parallel_env(
        scenario=SMALL_SCENE, num_uavs=3, path=SMALL_PATH, **kwargs
    )


def test_progress_telescopes_to_the_path_position_moved() -> None:
    """Σ_t progress_i = w_progress (s_i(T) − s_i(0)) with s_i the UAV's own path position."""
    env = small_v2(max_cycles=80)
    env.reset(seed=0)
    path = env.leader.path
    s0 = path.arc_positions(env.positions - env.offsets)
    total = np.zeros(3)
    rng = np.random.default_rng(1)
    while env.agents:
        act = {a: np.array([0.6, 0.0, 0.0]) + rng.normal(0, 0.2, 3) for a in env.agents}
        env.step(act)
        total += env.reward_terms["progress"]
    s1 = path.arc_positions(env.positions - env.offsets)
    assert (s1 - s0).min() > 5.0  # they flew along the path
    np.testing.assert_allclose(total, s1 - s0, atol=1e-9)
    env.close()


def _fly_uav2_into_the_box(env: UAVFormationEnvV2) -> list[dict[str, Any]]:
    """uav_2 (starting at (2, 8, 5)) accelerates toward the box at (15, 2.5); the others
    hover. Returns every step's terminations, truncations, rewards, infos and agents."""
    env.reset(seed=0)
    steps = []
    target = np.array([15.0, 2.5, 5.0])
    while env.agents:
        act = {}
        for a in env.agents:
            i = env.possible_agents.index(a)
            d = target - env.positions[i]
            act[a] = d / np.linalg.norm(d) if a == "uav_2" else np.zeros(3)
        _, rew, term, trunc, info = env.step(act)
        steps.append({"term": term, "trunc": trunc, "rew": rew, "agents": list(env.agents),
                      "info": info})  # fmt: skip
    return steps


def _first_collision(steps: list[dict[str, Any]]) -> int:
    return next(k for k, s in enumerate(steps) if s["info"].get("uav_2", {}).get("collision"))


def test_end_uav_ends_the_colliding_uav_and_the_others_fly_on() -> None:
    env = small_v2(max_cycles=150, config={"task": {"collision": "end_uav"}})
    steps = _fly_uav2_into_the_box(env)
    k = _first_collision(steps)
    assert steps[k]["term"]["uav_2"] is True and steps[k]["rew"]["uav_2"] < -9.0
    assert steps[k]["agents"] == ["uav_0", "uav_1"]
    assert steps[-1]["trunc"] == {"uav_0": True, "uav_1": True}  # to the time limit
    env.close()


def test_end_team_ends_every_uav_at_the_first_collision() -> None:
    env = small_v2(max_cycles=150, config={"task": {"collision": "end_team"}})
    steps = _fly_uav2_into_the_box(env)
    k = _first_collision(steps)
    assert k == len(steps) - 1
    assert steps[k]["term"] == {"uav_0": True, "uav_1": True, "uav_2": True}
    assert steps[k]["rew"]["uav_2"] < -9.0 < steps[k]["rew"]["uav_0"]  # only the collider pays
    assert env.episode_summary is not None
    env.close()


def test_continue_penalises_every_step_in_contact_and_flies_on() -> None:
    env = small_v2(max_cycles=150, config={"task": {"collision": "continue"}})
    steps = _fly_uav2_into_the_box(env)
    k = _first_collision(steps)
    in_contact = [s["rew"]["uav_2"] < -9.0 for s in steps if s["info"]["uav_2"]["collision"]]
    assert len(in_contact) > 1 and all(in_contact)
    assert "uav_2" in steps[k]["agents"]
    assert all(not s["term"]["uav_2"] for s in steps if "uav_2" in s["term"])
    env.close()


def test_infos_have_the_same_keys_every_step_and_success() -> None:
    env = small_v2(max_cycles=20)
    _, infos = env.reset(seed=0)
    keys = set(infos["uav_0"])
    assert "success" in keys and infos["uav_0"]["success"] is False
    while env.agents:
        *_, infos = env.step({a: np.zeros(3) for a in env.agents})
        assert all(set(i) == keys for i in infos.values())
    env.close()


def test_v1_keeps_its_reward() -> None:
    """The same flight in v1 and v2: same observations, v1's rewards its own terms."""
    v1 = urban_formation_v1.parallel_env(scenario=SMALL_SCENE, num_uavs=3, path=SMALL_PATH)
    v2 = small_v2()
    o1, _ = v1.reset(seed=0)
    o2, _ = v2.reset(seed=0)
    for _ in range(10):
        act = {a: np.array([0.5, 0.1, 0.0]) for a in v1.agents}
        o1, r1, *_ = v1.step(act)
        o2, r2, *_ = v2.step(act)
        for a in o1:
            np.testing.assert_array_equal(o1[a], o2[a])
        assert r1 != r2
        assert set(v1.reward_terms) == {
            "formation", "progress", "proximity", "collision", "control", "goal",
        }  # fmt: skip
    assert v1.metadata["name"] == "urban_formation_v1"
    assert v2.metadata["name"] == "urban_formation_v2"
    v1.close()
    v2.close()


def test_a_bad_collision_mode_is_refused_naming_the_field() -> None:
    with pytest.raises(ValueError, match=r"task\.collision: 'crash' is not one of"):
        small_v2(config={"task": {"collision": "crash"}})


def test_the_episode_summary_counts_a_uav_that_left_the_map() -> None:
    env = urban_formation_v1.parallel_env(
        scenario=SMALL_SCENE, num_uavs=3, path=SMALL_PATH, max_cycles=300
    )
    env.reset(seed=0)
    while env.agents:
        env.step({a: np.array([0.0, 0.0, 1.0 if a == "uav_2" else 0.0]) for a in env.agents})
    summary = env.episode_summary
    assert summary is not None and summary["lost"] == 1 and summary["success"] is False
    env.close()


# --------------------------------------------------------------------------------------------
# PettingZoo's own suites on v2 (the shell is v1's; these hold its infos and episode ends)
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("collision", ["end_uav", "end_team", "continue"])
def test_pettingzoo_suites_pass_on_v2(collision: str) -> None:
    import functools
    import warnings

    from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test
    from pettingzoo.utils import parallel_to_aec

    from tests.env.test_env import CRASH_SCENE

    def make(**kwargs: Any) -> UAVFormationEnvV2:
        return urban_formation_v2.parallel_env(
            scenario=CRASH_SCENE, num_uavs=3, path=SMALL_PATH, max_cycles=25,
            config={"task": {"collision": collision}, "env": {"init_noise": 0.2}}, **kwargs,
        )  # fmt: skip

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the suites' notes on optional features
        parallel_api_test(make(), num_cycles=25)
        api_test(parallel_to_aec(make()), num_cycles=25)
        parallel_seed_test(functools.partial(make), num_cycles=25)
