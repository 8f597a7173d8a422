"""The evaluation harness: any policy, the summary it owns, streaming rows, the report."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tests.env.envkit import SMALL_PATH, SMALL_SCENE
from tests.experiments.policies import Climb, Hover, NaNPolicy, ScriptedModes
from uav_env.config import Config
from uav_env.env import UAVFormationEnv
from uav_env.experiments.evaluation import (
    EpisodeSpec,
    Policy,
    evaluate,
    evaluate_policies,
    evaluation_table,
    run_episode,
)
from uav_env.experiments.stats import wilson_interval
from uav_env.guidance.mission import expand_scenarios, parse_random_city
from uav_env.scenario.io import save_scene
from uav_env.task.metrics import formation_summary, lost_box_of, summary_kwargs


def _env(max_cycles: int = 30) -> UAVFormationEnv:
    return UAVFormationEnv(SMALL_SCENE, 3, path=SMALL_PATH, max_cycles=max_cycles)


def test_a_hovering_policy_gives_the_envs_own_summary() -> None:
    env = _env()
    policy = Hover()
    assert isinstance(policy, Policy)
    result = run_episode(env, policy, seed=4)
    assert policy.seed == 4
    want = formation_summary(env.trajectory(), **summary_kwargs(env.config))
    assert want["lost"] == 0  # the env's trajectory carries the mission's lost box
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


def _climbing_env() -> UAVFormationEnv:
    # uav_2 climbs out of SMALL_SCENE's 10 m high map box, 1 m past it at step 41
    return UAVFormationEnv(
        SMALL_SCENE, 3, path=SMALL_PATH, max_cycles=80, config={"env": {"lost_margin": 1.0}}
    )


def test_a_uav_flown_off_the_map_is_counted_lost_as_the_env_saw_it() -> None:
    # the env's own per-step `lost` infos, flown by hand ...
    env = _climbing_env()
    obs, infos = env.reset(seed=0)
    seen = [[infos[a]["lost"] for a in env.possible_agents]]
    policy = Climb()
    while env.agents:
        obs, _, _, _, infos = env.step(policy(obs))
        seen.append([bool(infos.get(a, {}).get("lost", False)) for a in env.possible_agents])
    env.close()
    # ... are the flags of the harness's trajectory, and its summary counts that UAV
    env = _climbing_env()
    result = run_episode(env, Climb(), seed=0)
    env.close()
    flags = result.trajectory.lost_flags()
    assert flags is not None and flags.tolist() == seen
    assert np.flatnonzero(flags[:, 2]).tolist() == [41] and not flags[:, :2].any()
    assert result.summary["lost"] == 1
    assert result.summary["collisions"] == 0 and result.summary["success"] is False
    box = result.trajectory.lost_box
    assert box is not None
    np.testing.assert_array_equal(
        box, lost_box_of(SMALL_SCENE.bounds_min, SMALL_SCENE.bounds_max, 1.0)
    )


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
    assert "| metric | hover |" in summary and "| success | **0/3** = 0 % (Wilson 95 %" in summary
    assert "| mean_formation_error |" in summary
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
    with pytest.raises(ValueError, match="at least one policy"):
        evaluate_policies({}, [EpisodeSpec("paper_urban", 0)])


def test_policies_fly_the_same_episodes_side_by_side_and_resume(
    small_scene_file: str, tmp_path: Path
) -> None:
    from uav_env.config import override

    cfg = override(Config(), {"env": {"max_cycles": 50, "lost_margin": 1.0},
                         "mission": {"planner": "rrt_star"},
                         "planner": {"n_max": 400}})  # fmt: skip
    eps = [EpisodeSpec(small_scene_file, s, 3, label="small", plan_seed=s) for s in range(2)]
    out = tmp_path / "eval"
    policies = {"hover": Hover.for_env, "climb": Climb.for_env}
    rows = evaluate_policies(policies, eps, config=cfg, processes=1, out_dir=out)
    # each episode by every policy, in turn, with the same seed and planner seed
    assert [(r["seed"], r["policy"]) for r in rows] == [
        ("0", "hover"), ("0", "climb"), ("1", "hover"), ("1", "climb")
    ]  # fmt: skip
    assert all(r["plan_seed"] == r["seed"] for r in rows)
    assert [r["lost"] for r in rows] == ["0", "1", "0", "1"]
    assert {r["collisions"] for r in rows} == {"0"} and {r["success"] for r in rows} == {"False"}
    header = (out / "episodes.csv").read_text().splitlines()[0].split(",")
    assert "policy" in header and header[header.index("collisions") + 1] == "lost"
    summary = (out / "summary.md").read_text()
    assert "| metric | hover | climb |" in summary
    assert "| episodes with a UAV lost | 0/2 | 2/2 |" in summary
    # the climbing policy's 0 collisions stand beside its lost UAVs, row by row
    assert "| collisions | 0 [0, 0] | 0 [0, 0] |\n| lost | 0 [0, 0] | 1 [1, 1] |" in summary
    again = evaluate_policies(policies, eps, config=cfg, processes=1, out_dir=out, resume=True)
    assert again == rows
    with pytest.raises(
        ValueError, match=r"policies \(stored \['hover', 'climb'\], given \['hover'\]\)"
    ):
        evaluate_policies(
            {"hover": Hover.for_env}, eps, config=cfg, processes=1, out_dir=out, resume=True
        )


def test_wilson_interval_by_hand() -> None:
    lo, hi = wilson_interval(95, 100)
    assert (lo, hi) == (pytest.approx(0.8883, abs=1e-4), pytest.approx(0.9785, abs=1e-4))
    lo0, hi0 = wilson_interval(0, 10)
    assert lo0 == 0.0 and hi0 == pytest.approx(0.2775, abs=1e-4)
    assert wilson_interval(10, 10)[1] == pytest.approx(1.0)  # exactly 1 in exact arithmetic
    # ... and exactly 0 and 1 in floating point too (0/3 gave a low end of 5.55e-17, which the
    # report printed as "[5.55e-15, 56.1] %")
    for n in range(1, 60):
        assert wilson_interval(0, n)[0] == 0.0 and wilson_interval(n, n)[1] == 1.0, n
    assert "[0, 56.1] %" in evaluation_table([{"success": "False", "failure": ""}] * 3)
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
    assert "| episodes | 2 (+ 1 failed run) |" in text
    lo, hi = wilson_interval(1, 2)
    assert f"| success | **1/2** = 50 % (Wilson 95 % [{100 * lo:.3g}, {100 * hi:.3g}] %) |" in text
    # mean 3 m, the t interval 3 ± 12.7 · 1.41 / √2 clipped at 0
    assert "| mean_formation_error | 3 [0, 15.7] |" in text


def test_the_report_has_a_column_per_policy_and_says_how_many_define_a_metric() -> None:
    rows = [
        {"label": "A", "policy": "ours", "success": "True", "lost": "0", "recovery_time": "2.0",
         "failure": ""},
        {"label": "A", "policy": "ours", "success": "True", "lost": "0", "recovery_time": "",
         "failure": ""},
        {"label": "A", "policy": "ppo:runs/x", "success": "False", "lost": "3",
         "recovery_time": "", "failure": ""},
        {"label": "B", "policy": "ours", "success": "False", "lost": "1", "failure": ""},
    ]  # fmt: skip
    text = evaluation_table(rows)
    a, b = text.split("### B")
    assert a.startswith("### A") and "| metric | ours | ppo:runs/x |" in a
    assert "| episodes with a UAV lost | 0/2 | 1/1 |" in a
    assert "| lost | 0 [0, 0] | 3 |" in a  # one episode: the mean without an interval
    assert "| recovery_time | 2 (n = 1) | – |" in a  # one of two episodes switched back
    assert "| metric | ours |" in b and "| episodes with a UAV lost | 1/1 |" in b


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
