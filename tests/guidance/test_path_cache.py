"""The path cache can never hand out a wrong path (issue 11 §4): content keys (mesh bytes),
corrupt entries ignored with a warning naming them, cache hits re-checked against the world."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from tests.env.envkit import SMALL_SCENE, StraightLinePlanner
from uav_env.config import Config, PlannerOptions
from uav_env.guidance import mission
from uav_env.guidance.mission import PathCache, plan_global_path, plan_key, scene_key
from uav_env.planning import Budget
from uav_env.scenario.scene import Mesh
from uav_env.sim.world import World

CUBE = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n" + (
    "f 1 2 3\nf 1 3 4\nf 5 7 6\nf 5 8 7\nf 1 5 6\nf 1 6 2\nf 2 6 7\nf 2 7 3\n"
    "f 3 7 8\nf 3 8 4\nf 4 8 5\nf 4 5 1\n"
)


def test_an_edited_mesh_is_another_scene(tmp_path: Path) -> None:
    obj = tmp_path / "block.obj"
    obj.write_text(CUBE)
    scene = dataclasses.replace(
        SMALL_SCENE, static=(Mesh(path=str(obj), scale=(2, 2, 2), position=(30, 2, 0)),)
    )
    before = scene_key(scene)
    obj.write_text(CUBE.replace("v 1 1 1", "v 1.5 1.5 1.5"))
    assert scene_key(scene) != before  # the path's repr is the same; the bytes are not
    cfg = Config()
    k1 = plan_key(scene, "x", cfg.planner, PlannerOptions(), Budget(10), 0)
    assert plan_key(scene, "x", cfg.planner, PlannerOptions(), Budget(10), 1) != k1


def test_a_corrupt_cache_file_is_ignored_with_a_warning_and_replaced(tmp_path: Path) -> None:
    cache = PathCache(tmp_path)
    (tmp_path / "abc.npy").write_bytes(b"\x93NUMPY garbage")
    with pytest.warns(UserWarning, match=r"abc\.npy: unreadable path cache entry ignored"):
        assert cache.get("abc") is None
    np.save(tmp_path / "one.npy", np.zeros((1, 3)))
    with pytest.warns(UserWarning, match=r"one\.npy: path cache entry of shape \(1, 3\)"):
        assert cache.get("one") is None
    cache.put("abc", np.array([[0.0, 0, 0], [1.0, 0, 0]]))
    assert PathCache(tmp_path).get("abc") is not None  # replaced on disk


def test_a_cached_path_that_collides_is_never_handed_out(tmp_path: Path) -> None:
    world = World(SMALL_SCENE)
    cfg = Config()
    planner = StraightLinePlanner()  # the straight start–goal line of SMALL_SCENE is free
    budget = Budget(iterations=1)
    cache = PathCache(tmp_path)
    key = plan_key(SMALL_SCENE, planner.name, cfg.planner, PlannerOptions(), budget, 0)
    through_a_building = np.array([[4.0, 10.0, 5.0], [15.0, 2.5, 5.0], [36.0, 10.0, 5.0]])
    cache.put(key, through_a_building)
    with pytest.warns(UserWarning, match=f"path cache entry {key} .* collides"):
        path, got = plan_global_path(
            world, planner=planner, planner_config=cfg.planner, budget=budget, seed=0,
            cache=cache,
        )  # fmt: skip
    assert got == key and planner.calls == 1  # planned again ...
    assert world.segments_free(path[:-1], path[1:], cfg.planner.delta_safe).all()
    np.testing.assert_array_equal(cache.get(key), path)  # ... and the entry replaced
    world.close()


def test_a_planned_path_that_collides_is_not_stored(tmp_path: Path) -> None:
    # a planner may return a path the cache's re-check refuses (this test planner ignores
    # obstacles); storing it would only make the next lookup warn and plan again
    world = World(SMALL_SCENE)
    cfg = Config()
    through_a_building = np.array([[4.0, 10.0, 5.0], [15.0, 2.5, 5.0], [36.0, 10.0, 5.0]])
    planner = StraightLinePlanner(path=through_a_building)
    cache = PathCache(tmp_path)
    for calls in (1, 2):
        path, key = plan_global_path(
            world, planner=planner, planner_config=cfg.planner, budget=Budget(iterations=1),
            seed=0, cache=cache,
        )  # fmt: skip
        np.testing.assert_array_equal(path, through_a_building)  # the planner's answer
        assert cache.get(key) is None and planner.calls == calls  # not stored: no warning
    assert not list(tmp_path.iterdir())
    world.close()


def test_the_env_replans_after_its_mesh_is_edited(tmp_path: Path) -> None:
    from uav_env.env import UAVFormationEnv

    obj = tmp_path / "block.obj"
    obj.write_text(CUBE)
    scene = dataclasses.replace(
        SMALL_SCENE,
        static=(*SMALL_SCENE.static, Mesh(path=str(obj), scale=(1, 1, 1), position=(10, 0, 0))),
    )
    mission._MEMORY_CACHE.clear()
    planner = StraightLinePlanner()
    env = UAVFormationEnv(
        scene, 3, planner=planner, config={"mission": {"cache_dir": str(tmp_path)}}
    )
    env.reset(seed=0)
    env.close()
    obj.write_text(CUBE.replace("v 1 1 1", "v 1 1.5 1"))
    mission._MEMORY_CACHE.clear()
    mission._DISK_CACHES.clear()
    env = UAVFormationEnv(
        scene, 3, planner=planner, config={"mission": {"cache_dir": str(tmp_path)}}
    )
    env.reset(seed=0)
    env.close()
    assert planner.calls == 2  # the edited mesh is a new scene: a new key, a new plan
    assert len(list(tmp_path.glob("*.npy"))) == 2


def test_the_memory_layer_forgets_the_least_recently_used_path_beyond_its_bound(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(mission, "MEMORY_PATHS_KEPT", 3)
    cache = PathCache()  # memory only: a forgotten path is gone
    line = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]])
    for k in "abc":
        cache.put(k, line)
    assert cache.get("a") is not None  # a is now the most recently used
    cache.put("d", line)
    assert len(cache) == 3 and cache.get("b") is None
    assert all(cache.get(k) is not None for k in "acd")


def test_a_fixed_scene_source_with_random_planner_seeds_keeps_a_bounded_set_of_paths(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(mission, "PATHS_KEPT", 2)
    monkeypatch.setattr(mission, "MEMORY_PATHS_KEPT", 2)
    cfg = dataclasses.replace(
        Config(), mission=dataclasses.replace(Config().mission, plan_seed=-1, cache_dir="")
    )
    mission.path_cache("").clear()
    planner = StraightLinePlanner()
    source = mission.FixedSceneSource(SMALL_SCENE, cfg, planner=planner)
    try:
        for k in range(3):  # three planner seeds, drawn from three generators
            source.sample(np.random.default_rng(k))
        assert planner.calls == 3
        source.sample(np.random.default_rng(2))  # kept: not planned again
        assert planner.calls == 3
        source.sample(np.random.default_rng(0))  # forgotten by both layers: planned again
        assert planner.calls == 4
    finally:
        source.close()
        mission.path_cache("").clear()


def test_random_cities_are_kept_up_to_a_bound() -> None:
    assert mission.random_city_scene.cache_info().maxsize == mission.CITY_SCENES_KEPT
