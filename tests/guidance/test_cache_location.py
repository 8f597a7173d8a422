"""Planning paid once: the on-disk path cache is on by default, in a documented folder, shared
by every process; it changes no result and the tests never write into the real home."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

from tests.env.envkit import SMALL_SCENE, StraightLinePlanner
from uav_env.config import Config, MissionConfig, PlannerOptions
from uav_env.guidance import mission
from uav_env.guidance.mission import (
    CACHE_ENV,
    PathCache,
    cache_directory,
    code_digest,
    default_cache_dir,
    path_cache,
    plan_global_path,
    plan_key,
)
from uav_env.planning import Budget, Planner, PlanningProblem, PlanResult
from uav_env.scenario.io import save_scene
from uav_env.sim.world import World

ROOT = Path(__file__).resolve().parents[2]


def _fresh() -> None:
    """As in a new process: no path in memory, no cache object."""
    mission.path_cache().clear()
    mission._DISK_CACHES.clear()


def test_the_default_is_the_documented_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert MissionConfig().cache_dir == "auto"
    home = tmp_path / "home"
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.delenv(CACHE_ENV)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    assert default_cache_dir() == home / ".cache" / "uav-formation" / "paths"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/cache")  # not absolute: ignored (XDG rule)
    assert default_cache_dir() == home / ".cache" / "uav-formation" / "paths"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "uav-formation" / "paths"
    monkeypatch.setenv(CACHE_ENV, "")  # empty: as if unset
    assert default_cache_dir() == tmp_path / "xdg" / "uav-formation" / "paths"
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "mine"))
    assert default_cache_dir() == tmp_path / "mine" / "paths"
    assert cache_directory("auto") == tmp_path / "mine" / "paths"
    assert cache_directory("") is None
    assert cache_directory("~/paths") == home / "paths"
    assert cache_directory("runs/paths") == Path("runs/paths")


def test_the_tests_keep_the_cache_in_a_temporary_folder(
    tmp_path_factory: pytest.TempPathFactory,
) -> None:
    folder = default_cache_dir()
    assert folder is not None
    assert folder.is_relative_to(tmp_path_factory.getbasetemp())
    assert not folder.is_relative_to(Path.home() / ".cache")


def test_the_default_config_plans_once_into_the_default_folder_and_empty_disables_it(
    tmp_path: Path,
) -> None:
    from uav_env.env import UAVFormationEnv

    folder = default_cache_dir()
    assert folder is not None and not folder.exists()
    _fresh()
    planner = StraightLinePlanner()
    env = UAVFormationEnv(SMALL_SCENE, 3, planner=planner)
    env.reset(seed=0)
    env.close()
    files = list(folder.glob("*.npy"))
    assert len(files) == 1 and planner.calls == 1
    _fresh()  # a new process finds the path on disk
    env = UAVFormationEnv(SMALL_SCENE, 3, planner=planner)
    env.reset(seed=0)
    np.testing.assert_array_equal(env.mission.path, np.load(files[0]))
    env.close()
    assert planner.calls == 1
    _fresh()
    env = UAVFormationEnv(SMALL_SCENE, 3, planner=planner, config={"mission": {"cache_dir": ""}})
    env.reset(seed=0)
    env.close()
    assert planner.calls == 2 and len(list(folder.glob("*.npy"))) == 1  # planned, not stored


def test_a_new_process_does_not_plan_again_and_flies_the_same_path(tmp_path: Path) -> None:
    scene = save_scene(SMALL_SCENE, tmp_path / "small.yaml")
    script = textwrap.dedent(
        """
        import json, sys
        from uav_env.planning.rrt_star import RRTStar
        calls = []
        solve = RRTStar.solve
        RRTStar.solve = lambda self, *a, **k: calls.append(1) or solve(self, *a, **k)
        from uav_env.env import UAVFormationEnv
        cfg = {"mission": {"planner": "rrt_star"}, "planner": {"n_max": 400}}
        env = UAVFormationEnv(sys.argv[1], 3, config=cfg)
        env.reset(seed=0)
        print(json.dumps({"plans": len(calls), "path": env.mission.path.tolist()}))
        """
    )

    def run() -> dict[str, object]:
        import json
        import os

        env = {**os.environ, "PYTHONPATH": str(ROOT)}  # the test's cache folder is inherited
        done = subprocess.run(
            [sys.executable, "-c", script, str(scene)], capture_output=True, text=True,
            env=env, cwd=tmp_path, timeout=300, check=True,
        )  # fmt: skip
        out: dict[str, object] = json.loads(done.stdout.strip().splitlines()[-1])
        return out

    first, second = run(), run()
    assert first["plans"] >= 1  # type: ignore[operator]
    assert second["plans"] == 0 and second["path"] == first["path"]


def test_an_unwritable_folder_warns_once_and_keeps_the_paths_in_memory(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    cache = PathCache(blocker / "paths")
    path = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    with pytest.warns(
        UserWarning, match=r"file/paths: path cache not written .*paths stay in memory"
    ):
        cache.put("a", path)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # once: the next put is quiet
        cache.put("b", 2 * path)
    np.testing.assert_array_equal(cache.get("a"), path)
    np.testing.assert_array_equal(cache.get("b"), 2 * path)


def test_a_store_leaves_no_temporary_file_and_every_cache_shares_the_memory(
    tmp_path: Path,
) -> None:
    _fresh()
    a = path_cache(str(tmp_path / "a"))
    path = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    a.put("k", path)
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["k.npy"]
    b = path_cache(str(tmp_path / "b"))  # another folder: the same process memory
    np.testing.assert_array_equal(b.get("k"), path)
    assert path_cache(str(tmp_path / "a")) is a
    mission.path_cache().clear()  # clearing the process memory clears every cache's
    assert b.get("k") is None
    np.testing.assert_array_equal(a.get("k"), path)  # ... the file is still there


def test_code_that_plans_otherwise_is_another_key(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "planning").mkdir()
    planner = tmp_path / "planning" / "rrt.py"
    planner.write_text("STEP = 1.0\n")
    before = code_digest(tmp_path, ["planning/*.py"], ["numpy"])
    assert code_digest(tmp_path, ["planning/*.py"], ["numpy"]) == before
    planner.write_text("STEP = 2.0\n")  # an edited planner
    edited = code_digest(tmp_path, ["planning/*.py"], ["numpy"])
    assert edited != before
    assert code_digest(tmp_path, ["planning/*.py"], ["numpy", "no-such-lib"]) != edited

    cfg = Config()
    args = (SMALL_SCENE, "rrt_star", cfg.planner, PlannerOptions(), Budget(400), 0)
    key = plan_key(*args)
    monkeypatch.setattr(mission, "planning_code_digest", lambda: "other")
    assert plan_key(*args) != key


def test_config_dump_documents_the_default(capsys: pytest.CaptureFixture[str]) -> None:
    from uav_env.cli import config as config_cli

    assert config_cli.main(["--dump"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if "cache_dir:" in x)
    assert line.lstrip().startswith("cache_dir: auto  #")
    for part in ("$UAV_FORMATION_CACHE/paths", "$XDG_CACHE_HOME/uav-formation/paths",
                 "~/.cache/uav-formation/paths", "empty keeps paths in memory only"):  # fmt: skip
        assert part in line, part


class SeedPath(Planner):
    """A test planner whose path depends on its seed (a free dog-leg of SMALL_SCENE through
    y = 10 + rng.uniform(-0.5, 0.5) at x = 20); seeds in ``fails`` find none. ``calls``
    (class-wide: registered planners are built anew for every plan) lists the seeds planned.
    """

    name = "seed_path_test"
    calls: ClassVar[list[int]] = []
    fails: ClassVar[set[int]] = set()

    def __init__(self, config: object = None, **_: object) -> None:
        pass

    def _solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator
    ) -> PlanResult:
        seed = int(rng.integers(1 << 30))  # the same for the same seed
        SeedPath.calls.append(seed)
        solved = seed not in SeedPath.fails
        mid = np.array([20.0, 10.0 + (seed % 1000) / 1000 - 0.5, 5.0])
        path = np.stack([problem.start, mid, problem.goal]) if solved else np.zeros((0, 3))
        return PlanResult(
            planner=self.name, solved=solved, path=path, cost=1.0 if solved else np.inf,
            iterations=0, num_nodes=0, time_first_solution=0.0, total_time=0.0,
        )  # fmt: skip


def _draw(seed: int) -> int:
    return int(np.random.default_rng(seed).integers(1 << 30))


@pytest.fixture
def seed_path(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    from uav_env.planning import PLANNERS

    monkeypatch.setitem(PLANNERS, SeedPath.name, (__name__, "SeedPath"))
    SeedPath.calls, SeedPath.fails = [], set()
    yield


def _plan(
    cache: PathCache, seed: int, *, attempts: int = 3, seconds: float | None = None
) -> np.ndarray:
    world = World(SMALL_SCENE)
    try:
        path, _ = plan_global_path(
            world, planner=SeedPath.name, planner_config=Config().planner,
            budget=Budget(iterations=10, seconds=seconds), seed=seed, attempts=attempts,
            cache=cache,
        )  # fmt: skip
    finally:
        world.close()
    return path


def test_a_cached_later_seed_never_stands_in_for_an_earlier_one(
    tmp_path: Path, seed_path: None
) -> None:
    # planner seed 1 first (an episode of plan seed 1), then plan seed 0 with 3 attempts:
    # seed 0 solves, so its own path is the answer, not seed 1's that the cache holds (the
    # cache answered with seed 1's before: results depended on which episode flew first)
    cache = PathCache(tmp_path)
    one = _plan(cache, 1)
    zero = _plan(cache, 0)
    assert SeedPath.calls == [_draw(1), _draw(0)]
    assert not np.array_equal(zero, one)
    np.testing.assert_array_equal(zero, _plan(PathCache(None), 0))  # planning alone


def test_a_failed_attempt_is_recorded_and_not_paid_again(tmp_path: Path, seed_path: None) -> None:
    SeedPath.fails = {_draw(0)}
    path = _plan(PathCache(tmp_path), 0)
    assert SeedPath.calls == [_draw(0), _draw(1)]  # seed 0 finds none, seed 1 solves
    assert sorted(p.suffix for p in tmp_path.iterdir()) == [".npy", ".unsolved"]
    again = _plan(PathCache(tmp_path), 0)  # a new process: nothing planned again
    assert SeedPath.calls == [_draw(0), _draw(1)]
    np.testing.assert_array_equal(again, path)
    # a time cap makes a failure chance: it is planned again and not recorded
    SeedPath.calls = []
    _plan(PathCache(tmp_path / "timed"), 0, seconds=60.0)
    _plan(PathCache(tmp_path / "timed"), 0, seconds=60.0)
    assert SeedPath.calls == [_draw(0), _draw(1), _draw(0)]
    assert [p.suffix for p in (tmp_path / "timed").iterdir()] == [".npy"]


def test_a_planner_instance_failing_is_not_recorded(tmp_path: Path) -> None:
    # an instance is keyed by its name, and another instance of that name may solve
    cache = PathCache(tmp_path)
    world = World(SMALL_SCENE)
    kw = {"planner_config": Config().planner, "budget": Budget(iterations=1), "seed": 0,
          "cache": cache}  # fmt: skip
    try:
        with pytest.raises(RuntimeError, match="found no path"):
            plan_global_path(world, planner=StraightLinePlanner(solved=False), **kw)
        solver = StraightLinePlanner()
        plan_global_path(world, planner=solver, **kw)
    finally:
        world.close()
    assert solver.calls == 1 and [p.suffix for p in tmp_path.iterdir()] == [".npy"]
