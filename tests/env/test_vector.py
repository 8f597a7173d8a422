"""The batched vector env: B missions fly the episodes of B parallel envs, to 1e-9."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from uav_env import make_vector_env, urban_formation_v1, urban_formation_v2
from uav_env.vector import FormationVectorEnv

#: the analytic sensing of boxes and cylinders, all missions on one scene at once
ANALYTIC = {"env": {"sensing": "analytic"}}


def _copies_rollout(
    kwargs: dict[str, Any], b: int, seed: int, actions: np.ndarray
) -> dict[str, np.ndarray]:
    """B parallel envs reset with seed + k, reset without a seed when done, stepped with the
    (T, B, N, 3) actions: positions, rewards, ends, observations as the vector env lays them."""
    version = kwargs.get("version", 1)
    module = urban_formation_v1 if version == 1 else urban_formation_v2
    envs = [
        module.parallel_env(**{k: v for k, v in kwargs.items() if k != "version"}) for _ in range(b)
    ]
    n = envs[0].num_uavs
    first = [e.reset(seed=seed + k)[0] for k, e in enumerate(envs)]
    out: dict[str, list[Any]] = {k: [] for k in ("p", "obs", "reward", "term", "trunc", "done")}
    agents = envs[0].possible_agents
    out["first"] = [np.stack([np.stack([o[a] for a in agents]) for o in first])]
    for t in range(len(actions)):
        rows: dict[str, list[Any]] = {k: [] for k in out if k != "first"}
        for k, env in enumerate(envs):
            flying = enumerate(env.possible_agents)
            act = {a: actions[t, k, i] for i, a in flying if a in env.agents}
            ob, rew, term, trunc, _ = env.step(act)
            r, te, tr = np.zeros(n), np.zeros(n, bool), np.zeros(n, bool)
            for a, i in ((a, int(a.split("_")[1])) for a in rew):
                r[i], te[i], tr[i] = rew[a], term[a], trunc[a]
            rows["p"].append(env.positions)
            done = not env.agents
            if done:
                ob, _ = env.reset()
            o = np.zeros((n, env.layout.size), dtype=np.float32)
            for a in env.agents:
                o[int(a.split("_")[1])] = ob[a]
            rows["obs"].append(o)
            rows["reward"].append(r)
            rows["term"].append(te)
            rows["trunc"].append(tr)
            rows["done"].append(done)
        for key, value in rows.items():
            out[key].append(np.stack(value))
    for env in envs:
        env.close()
    return {k: np.stack(v) for k, v in out.items()}


def _vector_rollout(
    kwargs: dict[str, Any], b: int, seed: int, actions: np.ndarray
) -> dict[str, np.ndarray]:
    venv = make_vector_env(num_envs=b, **kwargs)
    first, _ = venv.reset(seed=seed)
    out: dict[str, list[Any]] = {k: [] for k in ("p", "obs", "reward", "term", "trunc", "done")}
    out["first"] = [first]
    for t in range(len(actions)):
        obs, rew, term, trunc, info = venv.step(actions[t])
        out["obs"].append(obs)
        out["reward"].append(rew)
        out["term"].append(term)
        out["trunc"].append(trunc)
        out["done"].append(info["mission_done"])
        out["p"].append(info["positions"])
    venv.close()
    return {k: np.stack(v) for k, v in out.items()}


@pytest.mark.parametrize(
    ("kwargs", "b", "steps"),
    [
        ({"scenario": "paper_urban", "num_uavs": 4, "max_cycles": 90}, 3, 200),
        ({"scenario": "random_city", "num_uavs": 3, "max_cycles": 80}, 4, 120),
        ({"scenario": "paper_urban", "num_uavs": 4, "max_cycles": 90, "config": ANALYTIC}, 3, 200),
        ({"scenario": "random_city", "num_uavs": 3, "max_cycles": 80, "config": ANALYTIC}, 4, 120),
        ({"scenario": "paper_urban", "num_uavs": 4, "max_cycles": 90, "version": 2}, 3, 200),
        (
            {
                "scenario": "random_city",
                "num_uavs": 3,
                "max_cycles": 80,
                "version": 2,
                "config": {"task": {"collision": "end_team"}},
            },
            4,
            120,
        ),
    ],
    ids=[
        "paper_urban",
        "random_city",
        "paper_urban-analytic",
        "random_city-analytic",
        "paper_urban-v2",
        "random_city-v2-end_team",
    ],
)
def test_b_missions_fly_the_episodes_of_b_parallel_envs(
    kwargs: dict[str, Any], b: int, steps: int
) -> None:
    rng = np.random.default_rng(5)
    n = kwargs["num_uavs"]
    # a drift per UAV (so UAVs crash and leave the map) plus noise
    drift = rng.choice([-1.0, 1.0], (1, b, n, 3))
    actions = np.clip(drift + rng.normal(0.0, 0.3, (steps, b, n, 3)), -1, 1).astype(np.float32)
    ours = _vector_rollout(kwargs, b, 17, actions)
    copies = _copies_rollout(kwargs, b, 17, actions)
    assert copies["done"].any() and copies["term"].any()  # the streams cover both ends
    for key in ours:
        if ours[key].dtype == np.bool_:
            np.testing.assert_array_equal(ours[key], copies[key], err_msg=key)
        else:
            np.testing.assert_allclose(ours[key], copies[key], rtol=0, atol=1e-9, err_msg=key)


def test_missions_on_fresh_random_cities_fly_on_when_another_mission_resets() -> None:
    """pool_size = 0: every reset builds a new city; one mission's reset must not close the
    world another mission still flies."""
    venv = make_vector_env(
        num_envs=3, scenario="random_city", num_uavs=2, max_cycles=8,
        config={"mission": {"pool_size": 0}},
    )  # fmt: skip
    venv.reset(seed=0)
    worlds = {id(venv._core.mission(k).world) for k in range(3)}
    assert len(worlds) == 3  # three cities at once
    for _ in range(20):  # past two rounds of resets
        venv.step(np.zeros((3, 2, 3)))
    assert venv.episodes >= 6
    venv.close()
    venv.reset(seed=1)  # close() then reset() opens them again
    venv.step(np.zeros((3, 2, 3)))
    venv.close()


def test_actions_are_checked_at_the_boundary_naming_mission_and_uav() -> None:
    venv = make_vector_env(num_envs=2, num_uavs=3, max_cycles=20)
    venv.reset(seed=0)
    before = venv.positions
    bad = np.zeros((2, 3, 3))
    bad[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match=r"actions\[1, 2\] \(mission 1, uav_2\): not finite"):
        venv.step(bad)
    with pytest.raises(ValueError, match=r"expected shape \(2, 3, 3\), got \(2, 3\)"):
        venv.step(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="expected real numbers, got dtype <U1"):
        venv.step(np.full((2, 3, 3), "a"))
    np.testing.assert_array_equal(venv.positions, before)  # nothing moved
    venv.close()


@pytest.mark.parametrize("bad", [0, -1, 1.5, True])
def test_a_bad_count_is_named(bad: Any) -> None:
    with pytest.raises(ValueError, match="num_envs"):
        FormationVectorEnv(bad)


@pytest.mark.parametrize("bad", [0, 3, "2", True])
def test_a_bad_version_is_named(bad: Any) -> None:
    with pytest.raises(ValueError, match="version: expected 1 or 2"):
        FormationVectorEnv(2, version=bad)


def test_the_version_names_the_env() -> None:
    venv = make_vector_env(num_envs=1, num_uavs=2, version=2)
    assert venv.metadata["name"] == "urban_formation_v2"
    assert FormationVectorEnv.metadata["name"] == "urban_formation_v1"  # the class unchanged
    venv.close()


def test_step_before_reset_and_after_close() -> None:
    venv = make_vector_env(num_envs=1, num_uavs=2)
    with pytest.raises(RuntimeError, match="before reset"):
        venv.step(np.zeros((1, 2, 3)))
    venv.reset(seed=0)
    venv.close()
    with pytest.raises(RuntimeError, match="after close"):
        venv.step(np.zeros((1, 2, 3)))
    venv.reset(seed=0)  # reset opens it again
    venv.step(np.zeros((1, 2, 3)))
    venv.close()
