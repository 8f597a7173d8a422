"""One CLI (issue #12 §3): every defect the issue lists, as a test — usage errors that name
their flag (exit 2), a missing extra with its install command, quiet by default, help that
shows each default once, and no planner run on a goal the obstacles close off."""

from __future__ import annotations

import dataclasses
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from uav_env.cli import demo, main, plan
from uav_env.cli.checks import INSTALL
from uav_env.scenario.io import get_scene, save_scene
from uav_env.scenario.scene import Box
from uav_env.sim.native import QUIET_ENV


def usage_error(run: object, argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    with pytest.raises(SystemExit) as exc:
        run(argv)  # type: ignore[operator]
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--scene", "nope"], "--scene 'nope': not a shipped scene"),
        (["--seed", "-1"], "--seed: must be ≥ 0, got -1"),
        (["--iterations", "0"], "--iterations: must be ≥ 1, got 0"),
        (["--seconds", "-2"], "--seconds: must be > 0"),
    ],
)
def test_demo_usage_errors_name_the_flag(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert message in usage_error(demo.main, argv, capsys)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--steps", "-1"], "--steps: must be ≥ 1, got -1"),
        (["--repeats", "0"], "--repeats: must be ≥ 1, got 0"),
        (["--sizes", "3", "0"], "--sizes: must be ≥ 1, got 0"),
        (["--scene", "nope"], "unknown scene 'nope'"),
        (["--iterations", "0"], "--iterations: must be ≥ 1, got 0"),
        (["--set", "env.nope=1"], "nope"),
    ],
)
def test_bench_env_usage_errors_name_the_flag(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    from scripts import bench_env

    assert message in usage_error(bench_env.main, argv, capsys)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--cities", "0"], "--cities: must be ≥ 1, got 0"),
        (["--num-envs", "-2"], "--num-envs: must be ≥ 1, got -2"),
        (["--n-max", "0"], "--n-max: must be ≥ 1, got 0"),
        (["--set", "env.nope=1"], "nope"),
    ],
)
def test_bench_memory_usage_errors_name_the_flag(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    from scripts import bench_memory

    assert message in usage_error(bench_memory.main, argv, capsys)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--steps", "-1"], "--steps and --batched must be ≥ 0"),
        (["--batched", "-3"], "--steps and --batched must be ≥ 0"),
        (["--repeats", "0"], "--repeats and --num-uavs must be ≥ 1"),
        (["--sensing", "exact"], "invalid choice: 'exact'"),
    ],
)
def test_bench_flight_usage_errors_name_the_flag(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    from scripts import bench_flight

    assert message in usage_error(bench_flight.main, argv, capsys)


def test_bench_world_usage_errors(capsys: pytest.CaptureFixture[str]) -> None:
    from scripts import bench_world

    assert "--repeats: must be ≥ 1" in usage_error(bench_world.main, ["--repeats", "0"], capsys)


def test_plan_usage_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = ["--out", str(tmp_path / "p")]
    assert "--iterations: must be ≥ 1" in usage_error(
        plan.main, ["--iterations", "0", *out], capsys
    )
    assert "--seconds: " in usage_error(plan.main, ["--seconds", "-1", *out], capsys)


def test_a_missing_extra_names_its_install_command(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for name in ("ompl", "ompl.base", "ompl.geometric", "ompl.util"):
        monkeypatch.setitem(sys.modules, name, None)  # import ompl -> ImportError
    install = INSTALL.format(extra="ompl")
    assert install == ".venv/bin/pip install -c constraints.txt -e '.[ompl]'"
    argv = ["--planner", "ompl_rrt_star", "--out", str(tmp_path / "p")]
    err = usage_error(plan.main, argv, capsys)
    assert "ompl_rrt_star: needs the optional 'ompl' extra" in err and install in err
    from scripts import bench_planners

    err = usage_error(bench_planners.main, ["--planners", "ompl_bit_star"], capsys)
    assert install in err
    err = usage_error(demo.main, ["--set", "mission.planner=ompl_rrt_star"], capsys)
    assert install in err
    from uav_env.cli import evaluate, experiment, fly, formation

    never = tmp_path / "never"
    mission = ["--set", "mission.planner=ompl_bit_star", "--out", str(never)]
    for command, argv in (
        (experiment.main, ["planners", "--planners", "ompl_rrt_star", "--runs-dir", str(never)]),
        (fly.main, mission),
        (evaluate.main, mission),
        (formation.main, ["table8", *mission]),
    ):
        err = usage_error(command, argv, capsys)
        assert "needs the optional 'ompl' extra" in err and install in err, command
    assert not never.exists()


def test_plan_refuses_a_goal_the_obstacles_close_off_and_draws_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scene = get_scene("paper_urban")
    plugs = (
        Box(center=(69.0, 30.0, 10.0), size=(2.0, 5.0, 20.0)),
        Box(center=(69.0, 57.0, 10.0), size=(2.0, 6.0, 20.0)),
    )
    path = save_scene(
        dataclasses.replace(scene, name="closed", static=(*scene.static, *plugs)),
        tmp_path / "closed.yaml",
    )
    out = tmp_path / "p"
    err = usage_error(plan.main, ["--scene", str(path), "--out", str(out)], capsys)
    assert "the goal cannot be reached from the start at margin 0.8 m" in err
    assert (out / "unreachable.png").stat().st_size > 0
    assert not (out / "metrics.json").exists()


def test_help_shows_each_default_once(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        plan.main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: None)" not in text and "(default: [])" not in text
    assert "default dasrrt_star" in text and text.count("dasrrt_star) (default") == 0
    assert "(default: paper_urban)" in text


#: a default shown as repr() shows a Python list or tuple: [3, 5, 9, 20], ['rrt_star', ...]
PYTHON_SEQUENCE = re.compile(
    r"default:? [\[(](?:-?[\d.]+|'[^']*')(?:, (?:-?[\d.]+|'[^']*'))*,?[\])]"
)


def test_the_dispatcher_lists_every_subcommand() -> None:
    found = main.subcommands()
    assert ["experiment", "formation"] in found
    assert {"demo", "plan", "import-city", "bench-env", "bench-planners", "bench-world"} <= {
        argv[0] for argv in found
    }
    assert len(found) == len(main.COMMANDS) + len(main.BENCHMARKS) + len(main.NESTED)


@pytest.mark.parametrize("argv", main.subcommands(), ids=" ".join)
def test_every_command_shows_each_default_once(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    # every subcommand the dispatcher runs (discovered, not listed here): each default
    # shown once, lists as they are typed (3 5 9 20), and --processes, never --jobs
    with pytest.raises(SystemExit) as exc:
        main.main([*argv, "--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert text.startswith("usage: ")
    assert "(default: None)" not in text and "(default: [])" not in text
    assert not re.search(r"default[^()]*\) \(default", text), text
    assert not PYTHON_SEQUENCE.search(text), PYTHON_SEQUENCE.search(text)
    assert "--jobs" not in text
    if argv == ["fly"]:
        assert "the episode's seed (default: 0)" in text  # a zero default is a default
    if argv == ["bench-env"]:
        assert "(default: 3 5 9 20)" in text
    if argv == ["bench-planners"]:
        assert "(default: rrt_star informed_rrt_star rrt_star_apf rrt_star_prime" in text


def test_the_python_sequence_pattern_finds_reprs_not_usage() -> None:
    for shown in ("(default: [3, 5, 9, 20])", "(default: ['rrt_star', 'dasrrt_star'])",
                  "(default: ('a',))", "default [0.5, -1.0]"):  # fmt: skip
        assert PYTHON_SEQUENCE.search(shown), shown
    for fine in ("[--sizes SIZES [SIZES ...]]", "(default: 3 5 9 20)", "[-h]", "local (0, 0)",
                 "(default: runs/KIND)"):  # fmt: skip
        assert not PYTHON_SEQUENCE.search(fine), fine


@pytest.mark.slow
def test_a_script_run_as_a_file_is_quiet_unless_verbose(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != QUIET_ENV}  # as a fresh shell has it
    for script in sorted(Path("scripts").glob("bench_*.py")):
        run = subprocess.run([sys.executable, str(script), "--help"], capture_output=True,
                             text=True, check=False, env=env)  # fmt: skip
        assert run.returncode == 0, (script, run.stderr)
        assert "pybullet build time" not in run.stdout + run.stderr, script
        assert not PYTHON_SEQUENCE.search(" ".join(run.stdout.split())), script
    # a run that builds a World, quiet, then with --verbose (anywhere on the line)
    argv = [sys.executable, "scripts/bench_world.py", "--repeats", "1"]
    quiet = subprocess.run(argv, capture_output=True, text=True, check=False, env=env)
    assert quiet.returncode == 0 and "pybullet build time" not in quiet.stdout + quiet.stderr
    assert "closest_obstacles" in quiet.stdout
    loud = subprocess.run([*argv[:2], "--verbose", *argv[2:]], capture_output=True, text=True,
                          check=False, env=env)  # fmt: skip
    assert loud.returncode == 0 and "pybullet build time" in loud.stdout + loud.stderr


def test_no_pybullet_banner_unless_verbose() -> None:
    cmd = [sys.executable, "-m", "uav_env.cli.main", "plan", "--help"]
    env = {k: v for k, v in os.environ.items() if k != QUIET_ENV}
    quiet = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
    assert quiet.returncode == 0 and "pybullet build time" not in quiet.stdout + quiet.stderr
    loud = subprocess.run([*cmd, "--verbose"], capture_output=True, text=True, check=False, env=env)
    assert "pybullet build time" in loud.stdout + loud.stderr


@pytest.mark.slow
@pytest.mark.ompl
def test_spawned_workers_print_no_banner_nor_leak_report(tmp_path: Path) -> None:
    # each worker process imports PyBullet anew and OMPL's bindings report "leaked" objects
    # when it exits; the quiet command line tells its workers to be quiet too (one OMPL
    # planner on two seeds: two worker processes)
    pytest.importorskip("ompl")
    cmd = [sys.executable, "-m", "uav_env.cli.main", "experiment", "planners", "--planners",
           "ompl_bit_star", "--seeds", "2", "--processes", "2",
           "--set", "planner.n_max=200", "--runs-dir", str(tmp_path)]  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k != QUIET_ENV}  # as a fresh shell has it
    run = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "planners" / "runs.csv").is_file()
    assert "pybullet build time" not in run.stdout + run.stderr
    assert "leaked" not in run.stderr
    loud = subprocess.run([*cmd, "--verbose"], capture_output=True, text=True, check=False,
                          env={**env, QUIET_ENV: "1"})  # fmt: skip
    assert (loud.stdout + loud.stderr).count("pybullet build time") >= 2  # and its workers
    assert "leaked" in loud.stderr


def test_the_dispatcher_knows_import_city(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main.main(["import-city", "--help"])
    assert exc.value.code == 0 and "--auto-endpoints" in capsys.readouterr().out


def test_bench_planners_runs_its_workers_through_the_dispatcher(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # the benchmark's functions must pickle into worker processes when it runs as a
    # subcommand (it was run as a file, and every worker crashed)
    argv = ["bench-planners", "--planners", "rrt_star", "--seeds", "2", "--iterations", "50",
            "--processes", "2"]  # fmt: skip
    assert main.main(argv) == 0
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("rrt_star"))
    assert "nan" not in row


@pytest.mark.slow
def test_bench_planners_pools_the_runs_of_a_range_of_cities(
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = ["bench-planners", "--planners", "rrt_star", "--seeds", "2", "--iterations", "30",
            "--cities", "3-5", "--processes", "1"]  # fmt: skip
    assert main.main(argv) == 0
    out = capsys.readouterr().out
    assert "scene random_city 3–5 (3), 30 iterations, seeds 0..1" in out
    rows = [line.split() for line in out.splitlines() if line.startswith("rrt_star")]
    assert len(rows) == 1 and rows[0][1].endswith("/6")  # 3 cities × 2 seeds in one row


@pytest.mark.parametrize(
    "argv", [["demo"], ["fly"], ["evaluate"], ["experiment", "planners"], ["plan"],
             ["experiment", "formation", "table8"], ["bench-planners"], ["bench-env"]],
)  # fmt: skip
def test_every_command_that_plans_takes_iterations_and_seconds(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit):
        main.main([*argv, "--help"])
    text = capsys.readouterr().out
    assert "--iterations" in text and "--seconds" in text
    err = usage_error(main.main, [*argv, "--iterations", "0"], capsys)
    assert "--iterations: must be ≥ 1, got 0" in err


def test_iterations_and_seconds_are_the_plan_budget_after_the_set_items() -> None:
    import argparse

    from uav_env.cli.common import add_budget_arguments, add_config_arguments, budget_sets

    ap = argparse.ArgumentParser()
    add_budget_arguments(ap)
    add_config_arguments(ap)
    args = ap.parse_args(["--set", "planner.n_max=9", "--iterations", "50", "--seconds", "2"])
    assert budget_sets(args) == ["planner.n_max=9", "planner.n_max=50", "mission.plan_seconds=2.0"]
    assert budget_sets(ap.parse_args([])) == []


@pytest.mark.parametrize(
    ("script", "argv", "message"),
    [
        ("bench_cities", ["--obstacles", "0"], "--obstacles: must be ≥ 1, got 0"),
        ("bench_cities", ["--repeats", "0"], "--repeats: must be ≥ 1, got 0"),
        ("bench_cities", ["--seed", "-1"], "--seed: must be ≥ 0, got -1"),
        ("bench_reachability", ["--boxes", "-1"], "--boxes: must be ≥ 0, got -1"),
        ("bench_reachability", ["--repeats", "0"], "--repeats: must be ≥ 1, got 0"),
        ("bench_reachability", ["--margin", "nan"], "--margin: must be ≥ 0, got nan"),
    ],
)
def test_the_city_benchmarks_refuse_bad_arguments_by_flag(
    script: str, argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    import importlib

    main = importlib.import_module(f"scripts.{script}").main
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2 and message in capsys.readouterr().err
