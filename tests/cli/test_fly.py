"""``uav-formation fly``, ``evaluate`` and ``experiment formation``: usage errors, and small
runs that write what the docs say."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import imageio.v3 as iio
import pytest

from tests.env.envkit import SMALL_SCENE
from uav_env.cli import evaluate, fly, formation
from uav_env.scenario.io import save_scene


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory: pytest.TempPathFactory) -> str:
    return str(save_scene(SMALL_SCENE, tmp_path_factory.mktemp("scene") / "small.yaml"))


FAST = ["--set", "env.max_cycles=30", "--set", "mission.planner=rrt_star",
        "--set", "planner.n_max=400"]  # fmt: skip


def test_fly_writes_summary_trajectory_pictures_and_gif(scene_file: str, tmp_path: Path) -> None:
    out = tmp_path / "fly"
    argv = ["--scenario", scene_file, "--num-uavs", "3", "--gif-every", "10", *FAST]
    assert fly.main([*argv, "--out", str(out)]) == 1  # 30 steps do not reach the goal
    summary = json.loads((out / "summary.json").read_text())
    assert summary["policy"] == "hierarchical" and summary["num_uavs"] == 3
    assert summary["success"] is False and summary["collisions"] == 0 and summary["lost"] == 0
    assert summary["sim_time_s"] == pytest.approx(1.5)
    table = (out / "summary.md").read_text()
    assert "| collisions | 0 |\n| UAVs lost (left the map) | 0 |" in table
    for key in ("mode_switches", "recovery_time", "wall_time_s", "plan_time_s"):
        assert key in summary
    for name in ("trajectory.csv", "trajectory.npz", "diagnostics.npz", "path.csv",
                 "trajectories_top.png", "modes.png", "weights.png", "flight.gif"):  # fmt: skip
        assert (out / name).stat().st_size > 0, name
    # a frame after the reset and after steps 10, 20 and 30
    assert iio.imread(out / "flight.gif", index=None).shape[0] == 4


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--policy", "ppo"], "--policy: 'ppo': unknown"),
        (["--scenario", "random_city:9-3"], "random_city:SEED or random_city:A-B"),
        (["--scenario", "nowhere"], "not a shipped scene"),
        (["--num-uavs", "0"], "--num-uavs: must be ≥ 1"),
        (["--seed", "-1"], "--seed: must be ≥ 0"),
        (["--seed", "two"], "--seed: not a number: 'two'"),
        (["--gif-every", "-1"], "--gif-every: must be ≥ 0, got -1"),
        (["--set", "env.nope=1"], "env.nope: unknown key"),
        (["--formation", "circle"], "circle"),
    ],
)
def test_fly_usage_errors_write_nothing(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "never"
    with pytest.raises(SystemExit) as exc:
        fly.main([*argv, "--out", str(out)])
    assert exc.value.code == 2 and message in capsys.readouterr().err
    assert not out.exists()


def test_evaluate_streams_and_summarises(scene_file: str, tmp_path: Path) -> None:
    out = tmp_path / "eval"
    argv = ["--scenario", scene_file, "--episodes", "2", "--num-uavs", "3", "--processes", "1",
            *FAST, "--out", str(out)]  # fmt: skip
    assert evaluate.main(argv) == 0
    lines = (out / "episodes.csv").read_text().splitlines()
    assert len(lines) == 3
    assert "| success | **0/2** = 0 % (Wilson 95 %" in (out / "summary.md").read_text()
    assert evaluate.main([*argv, "--resume"]) == 0  # nothing to fly again


def test_evaluate_puts_policies_side_by_side_and_refuses_a_resume_with_others(
    scene_file: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "eval"
    argv = ["--scenario", scene_file, "--episodes", "2", "--num-uavs", "3", "--processes", "1",
            *FAST, "--out", str(out)]  # fmt: skip
    both = ["--policy", "hierarchical", "--policy", "traditional_apf"]
    assert evaluate.main([*argv, *both]) == 0
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert [(r["seed"], r["policy"]) for r in rows] == [
        ("0", "hierarchical"), ("0", "traditional_apf"), ("1", "hierarchical"),
        ("1", "traditional_apf"),
    ]  # fmt: skip
    assert {r["lost"] for r in rows} == {"0"}
    summary = (out / "summary.md").read_text()
    assert "| metric | hierarchical | traditional_apf |" in summary
    assert "| episodes with a UAV lost | 0/2 | 0/2 |" in summary
    assert "| metric | hierarchical | traditional_apf |" in capsys.readouterr().out
    assert evaluate.main([*argv, *both, "--resume"]) == 0
    with pytest.raises(SystemExit) as exc:
        evaluate.main([*argv, "--policy", "traditional_apf", "--resume"])
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert "policies (stored ['hierarchical', 'traditional_apf'], given ['traditional_apf'])" in err
    assert len(list(csv.DictReader((out / "episodes.csv").open()))) == 4  # kept


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--policy", "x"], "--policy: 'x': unknown"),
        (["--episodes", "0"], "--episodes: must be ≥ 1"),
        (["--scenario", "random_city:a"], "random_city:SEED"),
        (["--run-timeout", "0"], "--run-timeout: must be > 0"),
        (["--run-timeout", "nan"], "--run-timeout: must be > 0, got nan"),
        (["--processes", "-1"], "--processes: must be ≥ 0, got -1"),
        (
            ["--policy", "hierarchical", "--policy", "hierarchical"],
            "--policy: hierarchical given more than once",
        ),
        (["--policy", "hierarchical", "--policy", "ppo:nowhere"], "nowhere holds no model.zip"),
    ],
)
def test_evaluate_usage_errors(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exc:
        evaluate.main([*argv, "--out", str(tmp_path / "never")])
    assert exc.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "never").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["table9"], "invalid choice"),
        (["generalisation", "--cities", "5-2"], "--cities '5-2"),
        (["table8", "--seeds", "0"], "--seeds: must be ≥ 1"),
        (["table8", "--seeds", "5-2"], "--seeds: need 0 ≤ A ≤ B, got 5-2"),
        (["table7", "--seeds", "five"], "--seeds: not N or A-B: 'five'"),
        (["table7", "--policy", "nope"], "--policy: 'nope'"),
        (
            ["table8", "--policy", "no_dual_mode", "--policy", "no_dual_mode"],
            "--policy: no_dual_mode given more than once",
        ),
    ],
)
def test_formation_experiment_usage_errors(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exc:
        formation.main([*argv, "--out", str(tmp_path / "never")])
    assert exc.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "never").exists()


@pytest.mark.parametrize(
    ("argv", "flown"),
    [
        (["table7"], ["traditional_apf", "hierarchical"]),
        (["table7", "--policy", "hierarchical"], ["traditional_apf", "hierarchical"]),
        (["table7", "--policy", "no_dual_mode"],
         ["traditional_apf", "hierarchical", "no_dual_mode"]),
        (["table8"], ["hierarchical"]),
        (["table8", "--policy", "no_dual_mode", "--policy", "hierarchical"],
         ["no_dual_mode", "hierarchical"]),
        (["generalisation", "--cities", "3-4", "--policy", "traditional_apf"], ["traditional_apf"]),
    ],
)  # fmt: skip
def test_formation_experiments_fly_every_policy_given(
    argv: list[str], flown: list[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from uav_env.experiments import formation as suites

    seen: dict[str, list[str]] = {}

    def fake(policies: dict[str, object], _what: object, out: Path, **_kw: object) -> None:
        seen["policies"] = list(policies)
        (out / f"{argv[0]}.md").parent.mkdir(parents=True, exist_ok=True)
        (out / f"{argv[0]}.md").write_text("table\n")

    monkeypatch.setattr(suites, argv[0], fake)
    assert formation.main([*argv, "--out", str(tmp_path / "out")]) == 0
    assert seen["policies"] == flown


def test_the_metric_table_says_when_and_where_a_mission_was_trapped() -> None:
    trapped = {"trapped": True, "trapped_time": 57.25, "trapped_at": [23.19, 15.0, 5.0]}
    assert "| trapped | yes: at 57.2 s, the leader at (23.2, 15.0, 5.0) m |" in fly.metric_table(
        trapped
    )
    assert "| trapped | no |" in fly.metric_table({"trapped": False, "trapped_at": None})
