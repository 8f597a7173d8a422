"""The plan and experiment commands: results, planner options, usage errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import matplotlib
import pytest

from tests.experiments.tiny import PNG_MAGIC, SMALL_RUN, cli_inputs
from uav_env.config import BITStarConfig, OMPLConfig, load_config, read_mapping, to_dict
from uav_env.experiments.records import read_runs_csv

matplotlib.use("Agg")


def test_cli_scripts_write_results(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from uav_env.cli import experiment, plan

    scene_file, runs = cli_inputs(tmp_path, small=SMALL_RUN)
    overrides = runs["small"]
    argv = ["planners", "--scene", str(scene_file), "--config", str(overrides), "--seeds", "2",
            "--processes", "1", "--planners", "bit_star",
            "--out", str(tmp_path / "cli")]  # fmt: skip
    assert experiment.main(argv) == 0
    assert "| solved runs | 2/2 |" in capsys.readouterr().out
    assert len(read_runs_csv(tmp_path / "cli" / "runs.csv")) == 2
    # --out is the run folder, given once: not with the older --runs-dir / --name
    for extra in (["--name", "x"], ["--runs-dir", str(tmp_path / "parent")]):
        with pytest.raises(SystemExit) as exc:
            experiment.main([*argv[:-2], "--out", str(tmp_path / "twice"), *extra])
        assert exc.value.code == 2
        assert "--out: the run folder, given once" in capsys.readouterr().err
        assert not (tmp_path / "twice").exists() and not (tmp_path / "parent").exists()
    out = tmp_path / "plan"
    argv = ["--scene", str(scene_file), "--config", str(overrides), "--planner", "bit_star",
            "--out", str(out)]  # fmt: skip
    assert plan.main(argv) == 0
    assert (out / "bit_star_path.csv").is_file() and (out / "metrics.json").is_file()
    assert (out / "tree_growth.png").read_bytes()[:8] == PNG_MAGIC
    assert plan.main([*argv, "--option", "bit_star.batch_size=7"]) == 0
    settings = json.loads((out / "metrics.json").read_text())["plans"]["bit_star"]["settings"]
    assert settings["batch_size"] == 7
    capsys.readouterr()
    for bad, message in (
        (["--option", "bit_star.batch_sise=7"], "batch_sise"),
        (["--option", "rrt_star.goal_bias=0.1"], "'rrt_star' is not in this run"),
    ):
        with pytest.raises(SystemExit) as exc:
            plan.main([*argv, *bad])
        assert exc.value.code == 2 and message in capsys.readouterr().err
    with pytest.raises(SystemExit):
        experiment.main(["planners", "--planners", "nope"])
    capsys.readouterr()
    argv = ["planners", "--scene", str(scene_file), "--config", str(overrides), "--seeds", "1",
            "--processes", "1", "--planners", "bit_star", "--runs-dir", str(tmp_path),
            "--name", "opt", "--option", "bit_star.batch_size=7"]  # fmt: skip
    assert experiment.main(argv) == 0
    assert "batch_size: 7" in (tmp_path / "opt" / "experiment.yaml").read_text()
    for bad, message in (
        (["--option", "bit_star.batch_size"], "expected PLANNER.OPTION=VALUE"),
        (["--option", "bit_star.batch_sise=7"], "batch_sise"),
        (["--option", "rrt_star.goal_bias=0.1"], "'rrt_star' is not in this run"),
    ):
        with pytest.raises(SystemExit) as exc:
            experiment.main(argv[:-2] + bad)
        assert exc.value.code == 2 and message in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        experiment.main(["ablation", "--seeds", "1", "--option", "bit_star.batch_size=7"])
    assert exc.value.code == 2 and "only the planners experiment" in capsys.readouterr().err


def test_cli_reads_planner_options_from_the_run_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from uav_env.cli import experiment

    options = "planner_options:\n  bit_star: {batch_size: 7}\n  rrt_star_apf: {k_apf: 2.0}\n"
    scene_file, runs = cli_inputs(tmp_path, run=SMALL_RUN + options)
    run = runs["run"]
    argv = ["planners", "--scene", str(scene_file), "--config", str(run), "--seeds", "1",
            "--processes", "1", "--planners", "bit_star", "--runs-dir", str(tmp_path)]  # fmt: skip
    assert experiment.main([*argv, "--name", "file"]) == 0
    meta = read_mapping(tmp_path / "file" / "experiment.yaml")
    # the groups of the planners that ran: APF's is not used here, and a note says so
    assert meta["planner_options"] == {"bit_star": to_dict(BITStarConfig(batch_size=7))}
    assert (
        f"note: {run} sets planner_options.rrt_star_apf, which planning does not use"
        in capsys.readouterr().err
    )
    assert experiment.main([*argv, "--name", "both", "--option", "bit_star.batch_size=9"]) == 0
    meta = read_mapping(tmp_path / "both" / "experiment.yaml")
    assert meta["planner_options"] == {"bit_star": to_dict(BITStarConfig(batch_size=9))}
    capsys.readouterr()
    run.write_text("planner_options: {bit_star: {batch_sise: 7}}\n")
    with pytest.raises(SystemExit) as exc:
        experiment.main([*argv, "--name", "bad"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "planner_options.bit_star.batch_sise: unknown key" in err
    run.write_text("planner_options: {rrt_star: {snapshots: false}}\n")  # not a parameter
    with pytest.raises(SystemExit) as exc:
        experiment.main([*argv, "--name", "bad"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "planner_options.rrt_star: unknown key" in err
    assert not (tmp_path / "bad").exists()


def test_cli_usage_errors_exit_2_before_anything_is_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from uav_env.cli import experiment, plan

    scene_file, runs = cli_inputs(
        tmp_path, small=SMALL_RUN, crowded=SMALL_RUN.replace("delta_safe: 0.5", "delta_safe: 13.0")
    )
    small, crowded = runs["small"], runs["crowded"]
    (tmp_path / "a_file").write_text("x")
    out = tmp_path / "plan_out"
    base = ["--scene", str(scene_file), "--config", str(small), "--planner", "bit_star"]
    for bad, message in (
        (["--scene", str(tmp_path / "nope.yaml")], "nope.yaml: cannot read file"),
        (["--scene", "paper_urbn"], "did you mean 'paper_urban'"),
        (["--seconds", "-1"], "budget.seconds"),
        (["--seconds", "nan"], "budget.seconds"),
        (["--seed", "-1"], "--seed: must be ≥ 0"),
        (["--config", str(crowded)], "problem.start"),
        (["--planner", "bit_star"], "--planner: repeated names"),
    ):
        with pytest.raises(SystemExit) as exc:
            plan.main([*base, *bad, "--out", str(out)])
        assert exc.value.code == 2 and message in capsys.readouterr().err, bad
        assert not out.exists(), bad
    with pytest.raises(SystemExit) as exc:
        plan.main([*base, "--out", str(tmp_path / "a_file")])
    assert exc.value.code == 2 and "exists and is not a folder" in capsys.readouterr().err

    argv = ["planners", "--scene", str(scene_file), "--config", str(small), "--seeds", "1",
            "--processes", "1", "--planners", "bit_star", "--runs-dir", str(tmp_path),
            "--name", "exp_out"]  # fmt: skip
    for bad, message in (
        (["--seeds", "0"], "seeds: must be an integer ≥ 1"),
        (["--processes", "-1"], "processes: must be an integer ≥ 0"),
        (["--seconds", "-1"], "budget.seconds"),
        (["--scene", "paper_urbn"], "did you mean 'paper_urban'"),
        (["--config", str(crowded)], "problem.start"),
        (["--planners", "bit_star", "bit_star"], "--planners: repeated names"),
        (["--groups", "A"], "--groups: only the ablation experiment"),
    ):
        with pytest.raises(SystemExit) as exc:
            experiment.main([*argv, *bad])
        assert exc.value.code == 2 and message in capsys.readouterr().err, bad
        assert not (tmp_path / "exp_out").exists(), bad
    with pytest.raises(SystemExit) as exc:
        experiment.main(["ablation", "--planners", "rrt_star", "--seeds", "1"])
    assert exc.value.code == 2 and "--planners: only the planners" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        experiment.main(["ablation", "--groups", "A", "A", "--seeds", "1"])
    assert exc.value.code == 2 and "--groups: repeated names" in capsys.readouterr().err


def test_plan_rerun_removes_the_path_file_of_a_planner_that_no_longer_solves(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from uav_env.cli import plan

    scene_file, runs = cli_inputs(
        tmp_path, ok=SMALL_RUN, none=SMALL_RUN.replace("n_max: 150", "n_max: 0")
    )
    ok, none = runs["ok"], runs["none"]
    out = tmp_path / "p"
    argv = ["--scene", str(scene_file), "--planner", "bit_star", "--out", str(out)]
    assert plan.main([*argv, "--config", str(ok)]) == 0
    assert (out / "bit_star_path.csv").is_file()
    assert plan.main([*argv, "--config", str(none)]) == 1  # nothing solved
    assert not (out / "bit_star_path.csv").exists()
    assert json.loads((out / "metrics.json").read_text())["plans"]["bit_star"]["solved"] is False
    capsys.readouterr()


def test_an_unknown_planner_is_one_usage_error_from_the_registry(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from uav_env.cli import experiment, plan

    for run, argv in (
        (plan.main, ["--planner", "nope"]),
        (experiment.main, ["planners", "--planners", "rrt_star", "nope", "--seeds", "1"]),
    ):
        with pytest.raises(SystemExit) as exc:
            run(argv)
        err = capsys.readouterr().err
        assert exc.value.code == 2 and "planner 'nope': unknown (known: " in err, argv


def test_set_overrides_any_field_on_plan_and_experiment(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from uav_env.cli import experiment, plan

    scene_file, runs = cli_inputs(tmp_path, small=SMALL_RUN)
    out = tmp_path / "plan"
    argv = ["--scene", str(scene_file), "--config", str(runs["small"]), "--planner", "bit_star",
            "--out", str(out)]  # fmt: skip
    sets = ["--set", "planner.n_max=120", "--set", "planner_options.bit_star.batch_size=7"]
    assert plan.main([*argv, *sets]) == 0
    plans = json.loads((out / "metrics.json").read_text())["plans"]
    assert (
        plans["bit_star"]["iterations"] == 120 and plans["bit_star"]["settings"]["batch_size"] == 7
    )
    assert load_config(out / "config.yaml").planner.n_max == 120
    argv = ["planners", "--scene", str(scene_file), "--config", str(runs["small"]),
            "--seeds", "1", "--processes", "0", "--planners", "bit_star",
            "--runs-dir", str(tmp_path)]  # fmt: skip
    assert experiment.main([*argv, "--name", "set", *sets]) == 0
    assert read_runs_csv(tmp_path / "set" / "runs.csv")[0].iterations == 120
    meta = read_mapping(tmp_path / "set" / "experiment.yaml")
    assert meta["planner_options"] == {"bit_star": to_dict(BITStarConfig(batch_size=7))}
    ablation = ["ablation", "--scene", str(scene_file), "--config", str(runs["small"]),
                "--seeds", "1", "--processes", "0", "--groups", "A", "--runs-dir", str(tmp_path),
                "--name", "abl", "--set", "planner.n_max=40"]  # fmt: skip
    assert experiment.main(ablation) == 0
    assert load_config(tmp_path / "abl" / "config.yaml").planner.n_max == 40
    capsys.readouterr()
    bad = tmp_path / "bad"
    for run, args in (
        (plan.main, ["--scene", str(scene_file), "--out", str(bad)]),
        (experiment.main, [*argv, "--name", "bad"]),
    ):
        for item, message in (
            ("planner.n_maxx=3", "--set: planner.n_maxx: unknown key"),
            ("n_max=3", "expected GROUP.FIELD=VALUE"),
            ("planner.n_max=[1", "--set 'planner.n_max=[1': cannot read the value"),
        ):
            with pytest.raises(SystemExit) as exc:
                run([*args, "--set", item])
            assert exc.value.code == 2 and message in capsys.readouterr().err, (args, item)
            assert not bad.exists()
    # a group planning does not use is named in a note
    assert experiment.main([*argv, "--name", "note", "--set", "env.init_noise=0.2"]) == 0
    note = f"note: {runs['small']} and --set sets env, which planning does not use\n"
    assert note in capsys.readouterr().err


def test_option_for_a_planner_without_a_group_says_to_use_set(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from uav_env.cli import experiment, plan

    scene_file, runs = cli_inputs(tmp_path, small=SMALL_RUN)
    common = ["--scene", str(scene_file), "--config", str(runs["small"])]
    for run, argv in (
        (plan.main, [*common, "--planner", "rrt_star", "--out", str(tmp_path / "p")]),
        (experiment.main, ["planners", *common, "--planners", "rrt_star", "--seeds", "1",
                           "--runs-dir", str(tmp_path), "--name", "e"]),
    ):  # fmt: skip
        with pytest.raises(SystemExit) as exc:
            run([*argv, "--option", "rrt_star.goal_bias=0.1"])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and "rrt_star has no planner_options group" in err
        assert "use --set planner.goal_bias=0.1" in err
    assert not (tmp_path / "p").exists() and not (tmp_path / "e").exists()


@pytest.mark.slow
@pytest.mark.ompl
def test_an_ompl_planners_option_sets_the_shared_ompl_group(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("ompl")
    from uav_env.cli import experiment

    scene_file, runs = cli_inputs(tmp_path, small=SMALL_RUN)
    common = ["--scene", str(scene_file), "--config", str(runs["small"])]
    option = ["--option", "ompl_bit_star.simplify=true"]
    out = tmp_path / "plan"
    # in a process of its own: OMPL's seed is process-global, set by a process's first plan
    done = subprocess.run(
        [sys.executable, "-m", "uav_env.cli.plan", *common, "--planner", "ompl_bit_star",
         *option, "--out", str(out)],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert done.returncode in (0, 1), done.stderr  # 1: not solved in 150 iterations
    settings = json.loads((out / "metrics.json").read_text())["plans"]["ompl_bit_star"]["settings"]
    assert settings["simplify"] is True
    assert load_config(out / "config.yaml").planner_options.ompl.simplify is True
    argv = ["planners", *common, "--planners", "ompl_bit_star", "--seeds", "1", "--processes",
            "1", "--runs-dir", str(tmp_path), "--name", "e", *option]  # fmt: skip
    experiment.main(argv)
    meta = read_mapping(tmp_path / "e" / "experiment.yaml")
    assert meta["planner_options"] == {"ompl": to_dict(OMPLConfig(simplify=True))}
    capsys.readouterr()


def _experiment_argv(tmp_path: Path, *extra: str, name: str = "r") -> list[str]:
    scene_file, runs = cli_inputs(tmp_path, small=SMALL_RUN)
    return ["planners", "--scene", str(scene_file), "--config", str(runs["small"]),
            "--seeds", "2", "--processes", "0", "--planners", "bit_star", "--runs-dir",
            str(tmp_path), "--name", name, *extra]  # fmt: skip


def test_resume_and_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from uav_env.cli import experiment

    argv = _experiment_argv(tmp_path)
    assert experiment.main(argv) == 0
    out = tmp_path / "r"
    rows = (out / "runs.csv").read_text()
    table = (out / "table2.md").read_text()
    assert experiment.main([*argv, "--resume"]) == 0  # nothing missing: nothing re-run
    assert (out / "runs.csv").read_text() == rows and (out / "table2.md").read_text() == table
    (out / "table2.md").unlink()
    capsys.readouterr()
    assert experiment.main(["report", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "2/2 runs solved, 0 failed" in printed and "| solved runs | 2/2 |" in printed
    assert (out / "table2.md").read_text() == table
    changed = [*argv[:-2], "--name", "r", "--seeds", "3", "--resume"]
    with pytest.raises(SystemExit) as exc:
        experiment.main(changed)
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "seeds (stored 2, given 3)" in err
    assert "planners:" not in err  # refused before a progress bar
    assert (out / "runs.csv").read_text() == rows


def test_report_and_new_option_usage_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from uav_env.cli import experiment

    for argv, message in (
        (["report"], "report: give the run folder"),
        (["report", str(tmp_path)], "not a run folder (no run.yaml)"),
        (["planners", str(tmp_path)], "only report takes a folder"),
        (_experiment_argv(tmp_path, "--run-timeout", "0"), "run_timeout: must be a number"),
    ):
        with pytest.raises(SystemExit) as exc:
            experiment.main(argv)
        assert exc.value.code == 2 and message in capsys.readouterr().err, argv
    assert not (tmp_path / "r").exists()


def test_a_run_that_raises_exits_1_keeping_the_finished_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from tests.experiments.tiny import TEST_PLANNERS
    from uav_env.cli import experiment
    from uav_env.planning import PLANNERS

    monkeypatch.setitem(PLANNERS, "exploding", TEST_PLANNERS["exploding"])
    argv = _experiment_argv(tmp_path)
    argv[argv.index("bit_star")] = "exploding"
    assert experiment.main(argv) == 1
    captured = capsys.readouterr()
    assert "error: run 'exploding' seed 0: ArithmeticError: boom" in captured.err
    assert "0/2 runs kept in" in captured.out and "resume with --resume" in captured.out


@pytest.mark.parametrize("kept", [None, 1])
def test_a_stop_prints_one_line_and_exits_130(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    kept: int | None,
) -> None:
    from uav_env.cli import experiment
    from uav_env.experiments.runner import Interrupted

    def stopped(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt if kept is None else Interrupted(kept, 2)

    monkeypatch.setattr(experiment, "run_planner_experiment", stopped)
    assert experiment.main(_experiment_argv(tmp_path)) == experiment.STOPPED == 130
    n = 0 if kept is None else kept  # before the first run: the folder's rows, none here
    assert capsys.readouterr().out == (
        f"stopped: {n}/2 runs kept in {tmp_path / 'r'}; resume with --resume\n"
    )
