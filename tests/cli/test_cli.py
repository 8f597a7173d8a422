"""The command-line entry points: the demo on a small budget, the dispatcher."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uav_env.cli import demo, main


def test_demo_writes_pictures_summary_and_config(tmp_path: Path) -> None:
    overrides = tmp_path / "small.yaml"
    overrides.write_text("planner:\n  n_max: 1500\n")
    out = tmp_path / "demo"
    assert demo.main(["--config", str(overrides), "--out", str(out)]) == 0
    for name in ("scene_top.png", "scene_3d.png", "summary.json", "config.yaml"):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scene"] == "paper_urban"
    assert summary["straight_line_blocked"] is True
    assert summary["obstacles"]["dynamic_cylinder"] == 2
    assert 0.0 < summary["free_space_fraction"] < 1.0
    assert "n_max: 1500" in (out / "config.yaml").read_text()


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
    from uav_env.planning import PlanningProblem

    cfg = bench_planners.parse_sets(["delta_safe=1.5", "eps_goal=2.0"])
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
        (["--set", "n_maxx=3"], "n_maxx"),
        (["--groups", "BX"], "letters must be from ABCDE"),
        (["--jobs", "0"], "--jobs: must be ≥ 1"),
        (["--scene", "paper_urbn"], "did you mean 'paper_urban'"),
    ],
)
def test_bench_planners_bad_arguments_are_usage_errors(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    from scripts import bench_planners

    with pytest.raises(SystemExit) as exc:
        bench_planners.main(argv)
    assert exc.value.code == 2 and message in capsys.readouterr().err


def test_demo_rerun_without_a_path_removes_the_earlier_path(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    assert demo.main(["--out", str(out)]) == 0  # the paper's 7000 iterations: solved
    assert (out / "path.csv").is_file()
    none = tmp_path / "none.yaml"
    none.write_text("planner:\n  n_max: 0\n")
    demo.main(["--config", str(none), "--out", str(out)])
    assert not (out / "path.csv").exists()
    assert json.loads((out / "summary.json").read_text())["plan"]["solved"] is False
