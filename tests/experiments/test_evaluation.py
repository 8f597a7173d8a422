"""The evaluation harness: any policy, the summary it owns, streaming rows, the report."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tests.env.envkit import SMALL_PATH, SMALL_SCENE
from tests.experiments.policies import Hover, NaNPolicy, ScriptedModes
from uav_env.config import Config
from uav_env.env import UAVFormationEnv
from uav_env.experiments.evaluation import (
    EpisodeSpec,
    Policy,
    evaluate,
    evaluation_table,
    run_episode,
)
from uav_env.experiments.stats import wilson_interval
from uav_env.guidance.mission import expand_scenarios, parse_random_city
from uav_env.scenario.io import save_scene
from uav_env.task.metrics import formation_summary, summary_kwargs


def _env(max_cycles: int = 30) -> UAVFormationEnv:
    return UAVFormationEnv(SMALL_SCENE, 3, path=SMALL_PATH, max_cycles=max_cycles)


def test_a_hovering_policy_gives_the_envs_own_summary() -> None:
    env = _env()
    policy = Hover()
    assert isinstance(policy, Policy)
    result = run_episode(env, policy, seed=4)
    assert policy.seed == 4
    want = formation_summary(env.trajectory(), **summary_kwargs(env.config))
    for k, v in want.items():
        got = result.summary[k]
        assert got == v or (isinstance(v, float) and math.isnan(v) and math.isnan(got)), k
    assert result.summary["mode_switches"] is None  # no diagnostics, no modes
    assert result.summary["sim_time_s"] == pytest.approx(30 * env.config.dynamics.dt)
    assert 0 <= result.summary["plan_time_s"] <= result.summary["wall_time_s"]
    assert len(result.trajectory.t) == 31 and result.diagnostics == {}
    env.close()


def test_the_policys_modes_reach_the_summary_aligned_with_the_steps() -> None:
    # Mode 2 on the first 5 calls (states 0..4), Mode 1 from state 5: one switch into the
    # emergency mode at the start and one out of it at step 5
    env = _env()
    result = run_episode(env, ScriptedModes(3, emergency=5), seed=0)
    modes = result.trajectory.modes
    assert modes is not None and modes.shape == (31, 3)
    assert modes[:5].tolist() == [[2, 2, 2]] * 5 and modes[5:].tolist() == [[1, 1, 1]] * 26
    assert result.summary["mode_switches"] == 1
    assert result.summary["uav_mode_switches"] == 3
    assert result.diagnostics["mode"].shape == (31, 3)
    env.close()


def test_a_policy_that_gives_nan_is_an_error_not_a_zero() -> None:
    env = _env()
    with pytest.raises(ValueError, match=r"actions\['uav_0'\]: not finite"):
        run_episode(env, NaNPolicy(), seed=0)
    env.close()


@pytest.fixture(scope="module")
def small_scene_file(tmp_path_factory: pytest.TempPathFactory) -> str:
    return str(save_scene(SMALL_SCENE, tmp_path_factory.mktemp("scene") / "small.yaml"))


def test_evaluate_streams_rows_resumes_and_reports(small_scene_file: str, tmp_path: Path) -> None:
    from uav_env.config import override

    cfg = override(Config(), {"env": {"max_cycles": 20}, "mission": {"planner": "rrt_star"},
                         "planner": {"n_max": 400}})  # fmt: skip
    eps = [EpisodeSpec(small_scene_file, s, 3, label="small") for s in range(3)]
    out = tmp_path / "eval"
    rows = evaluate("hover", Hover.for_env, eps, config=cfg, processes=1, out_dir=out)
    assert [r["seed"] for r in rows] == ["0", "1", "2"]
    assert all(r["failure"] == "" and r["success"] == "False" for r in rows)
    text = (out / "episodes.csv").read_text().splitlines()
    assert len(text) == 4 and text[0].startswith("label,scenario,seed")
    assert (out / "config.yaml").is_file() and (out / "run.yaml").is_file()
    summary = (out / "summary.md").read_text()
    assert "success: **0/3**" in summary and "mean_formation_error" in summary
    # a resume runs nothing again (the rows are read back) and a changed config is refused
    again = evaluate("hover", Hover.for_env, eps, config=cfg, processes=1, out_dir=out,
                     resume=True)  # fmt: skip
    assert again == rows
    other = override(cfg, {"env": {"max_cycles": 21}})
    with pytest.raises(ValueError, match=r"config\.env\.max_cycles"):
        evaluate("hover", Hover.for_env, eps, config=other, processes=1, out_dir=out,
                 resume=True)  # fmt: skip


def test_an_episodes_plan_seed_gives_it_its_own_path(small_scene_file: str) -> None:
    # Without a plan seed every seed of a scenario flies the config's one path (and a
    # deterministic policy without start noise flies the same episode); with plan_seed = seed
    # each seed plans its own path, and the leader, followed by the hovering UAVs' errors,
    # goes another way.
    from uav_env.config import override

    cfg = override(Config(), {"env": {"max_cycles": 60}, "mission": {"planner": "rrt_star"},
                         "planner": {"n_max": 400}})  # fmt: skip
    same = [EpisodeSpec(small_scene_file, s, 3) for s in range(2)]
    own = [EpisodeSpec(small_scene_file, s, 3, plan_seed=s + 7) for s in range(2)]
    a = evaluate("hover", Hover.for_env, same, config=cfg, processes=1)
    b = evaluate("hover", Hover.for_env, own, config=cfg, processes=1)
    assert [r["plan_seed"] for r in a] == ["0", "0"] and [r["plan_seed"] for r in b] == ["7", "8"]
    assert a[0]["mean_formation_error"] == a[1]["mean_formation_error"]
    assert b[0]["mean_formation_error"] != b[1]["mean_formation_error"]


def test_evaluate_in_worker_processes_gives_the_same_rows(small_scene_file: str) -> None:
    from uav_env.config import override

    cfg = override(Config(), {"env": {"max_cycles": 15}})
    eps = [EpisodeSpec(small_scene_file, s, 3) for s in range(2)]
    here = evaluate("modes", ScriptedModes.for_env, eps, config=cfg, processes=1)
    there = evaluate("modes", ScriptedModes.for_env, eps, config=cfg, processes=2)
    drop = ("plan_time_s", "wall_time_s")
    assert [{k: v for k, v in r.items() if k not in drop} for r in here] == [
        {k: v for k, v in r.items() if k not in drop} for r in there
    ]
    assert here[0]["mode_switches"] == "1"


def test_evaluate_rejects_no_episodes() -> None:
    with pytest.raises(ValueError, match="at least one episode"):
        evaluate("hover", Hover.for_env, [])


def test_wilson_interval_by_hand() -> None:
    lo, hi = wilson_interval(95, 100)
    assert (lo, hi) == (pytest.approx(0.8883, abs=1e-4), pytest.approx(0.9785, abs=1e-4))
    lo0, hi0 = wilson_interval(0, 10)
    assert lo0 == 0.0 and hi0 == pytest.approx(0.2775, abs=1e-4)
    assert wilson_interval(10, 10)[1] == pytest.approx(1.0)  # exactly 1 in exact arithmetic
    assert all(math.isnan(x) for x in wilson_interval(0, 0))
    with pytest.raises(ValueError, match="successes"):
        wilson_interval(3, 2)


def test_the_report_counts_failures_apart() -> None:
    rows = [
        {"label": "A", "success": "True", "mean_formation_error": "2.0", "failure": ""},
        {"label": "A", "success": "False", "mean_formation_error": "4.0", "failure": ""},
        {"label": "A", "success": "", "failure": "worker died (signal 11)"},
    ]
    text = evaluation_table(rows)
    assert "success: **1/2**" in text and "1 failed runs" in text
    assert "| mean_formation_error | 3 | [" in text


@pytest.mark.parametrize(
    ("spec", "want"),
    [("random_city:7", (7, 7)), ("random_city:0-99", (0, 99)), ("paper_urban", None),
     ("random_city", None)],
)  # fmt: skip
def test_random_city_names(spec: str, want: tuple[int, int] | None) -> None:
    assert parse_random_city(spec) == want


@pytest.mark.parametrize(
    "bad", ["random_city:", "random_city:x", "random_city:5-2", "random_city:-3", "random_city:1-"]
)
def test_bad_random_city_names_are_errors(bad: str) -> None:
    with pytest.raises(ValueError, match="random_city:SEED or random_city:A-B"):
        parse_random_city(bad)


def test_ranges_expand_into_cities() -> None:
    assert expand_scenarios(["paper_urban", "random_city:3-5", "random_city:9"]) == [
        "paper_urban", "random_city:3", "random_city:4", "random_city:5", "random_city:9"
    ]  # fmt: skip
    np.testing.assert_equal(expand_scenarios([]), [])
