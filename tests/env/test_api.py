"""The ecosystem's own test suites (PettingZoo, SuperSuit) on urban_formation_v1.

The suites test the environment shell, so the global path comes from the obstacle-blind
``StraightLinePlanner`` (fast, independent of the planners' state); planning through the
registry with a real planner is tested in ``test_env.py``.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    state_test,
)
from pettingzoo.utils import parallel_to_aec
from pettingzoo.utils.wrappers import BlackDeathParallelV4

from uav_env.env import UAVFormationEnv
from uav_env.scenario.scene import Scene

from .envkit import SMALL_PATH, SMALL_SCENE, StraightLinePlanner, env_module


@functools.lru_cache(maxsize=1)
def paper_scene() -> Scene:
    from uav_env.scenario.io import get_scene

    return get_scene("paper_urban")


def _random_city_available() -> bool:
    try:
        import uav_env.scenario.random_city  # noqa: F401
    except ImportError:
        return False
    return True


needs_random_city = pytest.mark.skipif(
    not _random_city_available(), reason="uav_env.scenario.random_city is not there yet"
)

SCENARIOS = ["small", "paper_urban", pytest.param("random_city", marks=needs_random_city)]


def make_env(scenario: str, num_uavs: int = 5, **kwargs: Any) -> UAVFormationEnv:
    """An env on one of the test scenarios; the path is a straight line (no planning)."""
    kwargs.setdefault("max_cycles", 25)
    kwargs.setdefault("config", {"env": {"init_noise": 0.2}})
    if scenario == "small":
        return UAVFormationEnv(SMALL_SCENE, num_uavs, path=SMALL_PATH, **kwargs)
    if scenario == "paper_urban":
        return UAVFormationEnv(paper_scene(), num_uavs, planner=StraightLinePlanner(), **kwargs)
    config = {**kwargs.pop("config"), "mission": {"pool_size": 3}}
    return UAVFormationEnv(
        "random_city", num_uavs, planner=StraightLinePlanner(), config=config, **kwargs
    )


@pytest.fixture(autouse=True)
def _quiet() -> Iterator[None]:
    # the suites warn about optional features (e.g. "observation is all zeros"); they are
    # informational and not failures.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("n", [3, 5, 9])
def test_parallel_api(scenario: str, n: int) -> None:
    env = make_env(scenario, n)
    parallel_api_test(env, num_cycles=25)
    env.close()


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("n", [3, 5, 9])
def test_aec_api(scenario: str, n: int) -> None:
    env = parallel_to_aec(make_env(scenario, n, max_cycles=15))
    api_test(env, num_cycles=15)
    env.close()


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("n", [3, 5, 9])
def test_parallel_seed(scenario: str, n: int) -> None:
    parallel_seed_test(functools.partial(make_env, scenario, n), num_cycles=25)


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("n", [3, 5, 9])
def test_max_cycles(scenario: str, n: int) -> None:
    max_cycles_test(env_module(make_env, scenario=scenario, num_uavs=n))


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("n", [3, 5, 9])
def test_state(scenario: str, n: int) -> None:
    aec = parallel_to_aec(make_env(scenario, n))
    par = make_env(scenario, n)
    state_test(aec, par, num_cycles=10)
    aec.close()
    par.close()


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("n", [3, 5, 9])
def test_render(scenario: str, n: int, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")

    def fn(render_mode: str | None = None) -> Any:
        return parallel_to_aec(make_env(scenario, n, render_mode=render_mode))

    render_test(fn)


def test_module_max_cycles_with_default_factories(monkeypatch: pytest.MonkeyPatch) -> None:
    """``max_cycles_test(urban_formation_v1)`` itself, with planning replaced by a fixed path.

    The path must be free: a cache hit is re-checked against the world, so a colliding path
    (the straight line is blocked on paper_urban) would be planned again.
    """
    from uav_env import urban_formation_v1
    from uav_env.guidance.mission import path_cache
    from uav_env.planning import Budget, PlanningProblem, make_planner
    from uav_env.sim.world import World

    path_cache().clear()
    world = World(paper_scene())
    free = make_planner("dasrrt_star").solve(
        PlanningProblem.from_world(world, goal_tolerance=3.0, margin=0.8), Budget(7000),
        np.random.default_rng(0),
    ).path  # fmt: skip
    world.close()
    planner = StraightLinePlanner(path=free)
    real = UAVFormationEnv.__init__

    def init(self: UAVFormationEnv, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("planner", planner)
        real(self, *args, **kwargs)

    monkeypatch.setattr(UAVFormationEnv, "__init__", init)
    max_cycles_test(urban_formation_v1)
    assert planner.calls == 1  # the second env reused the cached path


# --------------------------------------------------------------------------------------------
# wrappers used for vectorised RL
# --------------------------------------------------------------------------------------------


def _crash_env(**kwargs: Any) -> UAVFormationEnv:
    from .test_env import CRASH_SCENE

    return UAVFormationEnv(CRASH_SCENE, 3, path=SMALL_PATH, **{"max_cycles": 10, **kwargs})


def test_black_death_keeps_all_agents_until_the_end() -> None:
    env = BlackDeathParallelV4(_crash_env())
    obs, _ = env.reset(seed=0)
    zero = np.zeros(3, np.float32)
    for k in range(10):
        obs, rew, term, trunc, _infos = env.step({a: zero for a in env.agents})
        assert set(obs) == {"uav_0", "uav_1", "uav_2"}
        if k >= 1:  # uav_2 crashed on the first step: zero observation from then on
            assert not obs["uav_2"].any() and rew["uav_2"] == 0.0
    assert env.agents == []
    assert term["uav_2"] is True and trunc["uav_0"] is True
    parallel_api_test(BlackDeathParallelV4(_crash_env()), num_cycles=10)
    env.close()


def test_supersuit_vector_env() -> None:
    ss = pytest.importorskip("supersuit")
    venv = ss.pettingzoo_env_to_vec_env_v1(BlackDeathParallelV4(_crash_env()))
    venv = ss.concat_vec_envs_v1(venv, 2, num_cpus=0, base_class="gymnasium")
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (6, 119) and obs.dtype == np.float32
    steps = 0
    done_seen = False
    while steps < 25:
        actions = np.zeros((6, 3), np.float32)
        obs, _rew, term, trunc, _infos = venv.step(actions)
        assert obs.shape == (6, 119)
        done_seen |= bool(np.all(np.asarray(term) | np.asarray(trunc)))
        steps += 1
    assert done_seen  # episodes end (max_cycles = 10) and the vector env auto-resets
    venv.close()


Factory = Callable[..., UAVFormationEnv]


@pytest.mark.slow
def test_module_defaults_plan_with_dasrrt_star() -> None:
    """The factories' defaults: paper_urban, 5 UAVs, DASRRT* global path (planned once)."""
    from uav_env import urban_formation_v1

    max_cycles_test(urban_formation_v1)
    env = urban_formation_v1.parallel_env(max_cycles=20)
    parallel_api_test(env, num_cycles=20)
    path = env.mission.path
    np.testing.assert_allclose(path[0], env.mission.scene.start)
    assert env.mission.world.segments_free(path[:-1], path[1:], margin=0.75).all()
    env.close()


@pytest.mark.parametrize(
    "scenario", ["paper_urban", pytest.param("random_city", marks=needs_random_city)]
)
def test_pickled_env_steps_like_the_original(scenario: str) -> None:
    import pickle

    env = make_env(scenario, 5)
    env.reset(seed=3)
    twin = pickle.loads(pickle.dumps(env))
    rng = np.random.default_rng(0)
    for _ in range(10):
        acts = {a: rng.uniform(-1, 1, 3).astype(np.float32) for a in env.agents}
        o1, r1, *_ = env.step(acts)
        o2, r2, *_ = twin.step(acts)
        assert r1 == r2
        for a in o1:
            np.testing.assert_array_equal(o1[a], o2[a])
    assert twin.mission.world.client_id != env.mission.world.client_id
    env.close()
    twin.close()
