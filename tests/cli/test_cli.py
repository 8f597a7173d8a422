"""The command-line entry points: the demo on a small budget, the dispatcher."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uav_env.cli import demo, main


def test_demo_flies_and_writes_its_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # a short budget: the flight stops at 200 steps (10 s) short of the goal, exit status 1
    out = tmp_path / "demo"
    argv = ["--set", "env.max_cycles=200", "--gif-every", "50"]
    assert demo.main([*argv, "--out", str(out)]) == 1
    names = ("summary.json", "summary.md", "trajectory.csv", "trajectory.npz", "path.csv",
             "trajectories_top.png", "modes.png", "weights.png", "flight.gif",
             "config.yaml")  # fmt: skip
    for name in names:
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "paper_urban" and summary["num_uavs"] == 5
    assert summary["success"] is False and summary["sim_time_s"] == pytest.approx(10.0)
    assert summary["collisions"] == 0 and summary["lost"] == 0  # both counted, side by side
    table = (out / "summary.md").read_text()
    assert "| collisions | 0 |\n| UAVs lost (left the map) | 0 |" in table
    assert summary["path_length_m"] > 143.0  # the straight line is blocked
    assert "max_cycles: 200" in (out / "config.yaml").read_text()
    printed = capsys.readouterr().out
    assert "scene paper_urban" in printed and "| average formation error |" in printed


def test_cli_dispatches_and_rejects_unknown_commands(capsys: pytest.CaptureFixture[str]) -> None:
    assert main.main(["nope"]) == 2
    assert "unknown command 'nope'" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main.main(["plan", "--help"])
    assert exc.value.code == 0
    assert "--planner" in capsys.readouterr().out


def test_cli_runs_the_checkout_benchmarks(capsys: pytest.CaptureFixture[str]) -> None:
    # the benchmarks are scripts of the checkout, not an installed package
    with pytest.raises(SystemExit) as exc:
        main.main(["bench-world", "--help"])
    assert exc.value.code == 0
    assert "--repeats" in capsys.readouterr().out


def test_bench_planners_problem_takes_the_set_margin_and_goal_tolerance() -> None:
    from scripts import bench_planners
    from uav_env.cli.common import resolve_config
    from uav_env.planning import PlanningProblem

    cfg = resolve_config(None, ["planner.delta_safe=1.5", "planner.eps_goal=2.0"]).planner
    bench_planners._init("paper_urban", None, cfg)
    try:
        problem = bench_planners._WORKER["problem"]
        assert isinstance(problem, PlanningProblem)
        assert (problem.margin, problem.goal_tolerance) == (1.5, 2.0)
    finally:
        bench_planners._WORKER.pop("world").close()  # type: ignore[attr-defined]
        bench_planners._WORKER.clear()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--planners", "nope"], "planner 'nope': unknown"),
        (["--set", "planner.n_maxx=3"], "n_maxx"),
        (["--groups", "BX"], "letters must be from ABCDE"),
        (["--processes", "0"], "--processes: must be ≥ 1"),
        (["--iterations", "-5"], "--iterations: must be ≥ 1, got -5"),
        (["--seeds", "0"], "--seeds: must be ≥ 1, got 0"),
        (["--scene", "paper_urbn"], "did you mean 'paper_urban'"),
        (["--cities", "5-2"], "--cities: need 0 ≤ A ≤ B, got 5-2"),
        (["--city", "1", "--cities", "1-2"], "not allowed with argument --city"),
    ],
)
def test_bench_planners_bad_arguments_are_usage_errors(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    from scripts import bench_planners

    with pytest.raises(SystemExit) as exc:
        bench_planners.main(argv)
    assert exc.value.code == 2 and message in capsys.readouterr().err


def test_demo_rerun_without_a_path_removes_the_earlier_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "demo"
    argv = ["--set", "env.max_cycles=20", "--gif-every", "0", "--out", str(out)]
    assert demo.main(argv) == 1
    assert (out / "path.csv").is_file() and (out / "summary.json").is_file()
    assert demo.main([*argv, "--set", "planner.n_max=0"]) == 1  # no path: an error, exit 1
    assert "error: scene 'paper_urban'" in capsys.readouterr().err
    assert not (out / "path.csv").exists() and not (out / "summary.json").exists()
    assert (out / "config.yaml").is_file()


@pytest.mark.parametrize(
    ("text", "seeds"), [("1", [0]), ("3", [0, 1, 2]), ("5-7", [5, 6, 7]), ("4-4", [4])]
)
def test_seed_range_reads_a_count_or_a_range(text: str, seeds: list[int]) -> None:
    from uav_env.cli.common import seed_range

    assert list(seed_range(text)) == seeds
