"""Experiment runner, tables, statistics and pictures."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pytest
from scipy import stats

from uav_env.config import PlannerConfig, load_config, read_mapping
from uav_env.experiments.planning import (
    ABLATION_GROUPS,
    CSV_COLUMNS,
    EXPERIMENT_OUTPUTS,
    METRICS,
    RunRecord,
    ablation_config,
    check_planner_options,
    check_run,
    load_run_config,
    merge_planner_options,
    parse_planner_options,
    prepare_output_dir,
    read_runs_csv,
    run_ablation_experiment,
    run_planner_experiment,
    summarize,
    table2_markdown,
    table3_markdown,
    welch_p_value,
)
from uav_env.experiments.plots import (
    plot_ablation_bars,
    plot_paths_3d,
    plot_paths_top,
    plot_tree_growth,
)
from uav_env.planning import PLANNERS, make_planner
from uav_env.planning.base import Budget, Planner, PlanningProblem, PlanResult
from uav_env.scenario.scene import Box, Formation, Scene
from uav_env.sim.world import World

matplotlib.use("Agg")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
SMALL = PlannerConfig(n_max=150, eps_goal=1.0, delta_safe=0.5)

SCENE = Scene(
    name="tiny",
    bounds_min=(0.0, 0.0, 0.0),
    bounds_max=(30.0, 12.0, 6.0),
    start=(2.0, 6.0, 3.0),
    goal=(28.0, 6.0, 3.0),
    formation=Formation(positions=((2.0, 6.0, 3.0),), offsets=((0.0, 0.0, 0.0),)),
    static=(Box(center=(15.0, 4.5, 3.0), size=(1.0, 9.0, 6.0)),),
)
OPEN = dataclasses.replace(SCENE, name="open", static=())


class StraightLine(Planner):
    """Reports the straight segment start → goal as solved, whatever is in the way."""

    name = "straight"

    def __init__(self, config: PlannerConfig, **options: Any) -> None:
        self.config = config

    def _solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator
    ) -> PlanResult:
        mid = 0.5 * (problem.start + problem.goal) + rng.normal(0.0, 0.01, 3)
        path = np.stack([problem.start, mid, problem.goal])
        return PlanResult(self.name, True, path, 26.0, 1, 3, 0.001, 0.002)


class Exploding(Planner):
    name = "exploding"

    def __init__(self, config: PlannerConfig, **options: Any) -> None:
        pass

    def _solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator
    ) -> PlanResult:
        raise ArithmeticError("boom")


@pytest.fixture
def registry(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    monkeypatch.setitem(PLANNERS, "straight", (__name__, "StraightLine"))
    monkeypatch.setitem(PLANNERS, "exploding", (__name__, "Exploding"))
    yield


def _record(label: str, seed: int, length: float, solved: bool = True) -> RunRecord:
    nan = math.nan
    return RunRecord(
        label,
        label,
        seed,
        solved,
        solved,
        length if solved else nan,
        10,
        3,
        5,
        1.0,
        0.5,
        0.1,
        30.0,
        0.05,
        20.0,
    )


# --------------------------------------------------------------------------- statistics


def test_summary_matches_hand_computed_ci() -> None:
    s = summarize([1.0, 2.0, 3.0, 4.0, 5.0])
    t975_4 = 2.7764451051977987  # Student t quantile, 4 degrees of freedom
    half = t975_4 * math.sqrt(2.5) / math.sqrt(5)  # = 1.96324...
    assert (s.n, s.mean, s.std) == (5, 3.0, pytest.approx(math.sqrt(2.5)))
    assert s.ci_low == pytest.approx(3.0 - half) and s.ci_high == pytest.approx(3.0 + half)
    assert half == pytest.approx(1.963243, abs=1e-6)
    lo, hi = stats.t.interval(0.95, 4, loc=3.0, scale=stats.sem([1, 2, 3, 4, 5]))
    assert (s.ci_low, s.ci_high) == (pytest.approx(lo), pytest.approx(hi))


def test_summary_ignores_unsolved_and_small_samples() -> None:
    s = summarize([2.0, math.nan, 4.0, math.inf])
    assert s.n == 2 and s.mean == 3.0
    one = summarize([7.0])
    assert one.n == 1 and one.mean == 7.0 and math.isnan(one.std) and math.isnan(one.ci_low)
    assert summarize([]).n == 0 and math.isnan(summarize([]).mean)
    with pytest.raises(ValueError, match="confidence"):
        summarize([1.0, 2.0], confidence=1.0)


def test_welch_against_scipy_and_hand() -> None:
    a, b = [1.0, 2.0, 3.0, 4.0, 5.0], [2.0, 4.0, 6.0, 8.0, 10.0]
    p = welch_p_value(a, b)
    assert p == pytest.approx(stats.ttest_ind(a, b, equal_var=False).pvalue)
    # by hand: se² = 2.5/5 + 10/5 = 2.5, t = −3/√2.5, ν = 2.5² / (0.5²/4 + 2²/4)
    t = -3.0 / math.sqrt(2.5)
    nu = 2.5**2 / (0.5**2 / 4 + 2.0**2 / 4)
    assert p == pytest.approx(2 * stats.t.sf(abs(t), nu))
    assert math.isnan(welch_p_value([1.0], b))
    assert welch_p_value([1.0, 1.0], [1.0, 1.0]) == 1.0
    assert welch_p_value([1.0, 1.0], [2.0, 2.0]) == 0.0


def test_tables_layout() -> None:
    recs = [_record("dasrrt_star", s, 160.0 + s) for s in range(3)]
    recs += [_record("rrt_star", s, 170.0 + 2 * s) for s in range(3)] + [
        _record("rrt_star", 3, 0.0, solved=False)
    ]
    t2 = table2_markdown(recs)
    lines = t2.strip().splitlines()
    assert lines[2] == "| metric | dasrrt_star | rrt_star |"
    assert "| solved runs | 3/3 | 3/4 |" in t2
    assert "| path length (m) | 161.00 ± 1.000 [" in t2
    assert len(lines) == 4 + 1 + len(METRICS)
    t3 = table3_markdown(recs)
    p = stats.ttest_ind([160, 161, 162], [170, 172, 174], equal_var=False).pvalue
    row = next(ln for ln in t3.splitlines() if ln.startswith("| rrt_star |"))
    assert row.split("|")[2].strip() == (f"{p:.3g}" if p >= 1e-3 else f"{p:.2e}")
    with pytest.raises(ValueError, match="reference planner 'dasrrt_star': no runs"):
        table3_markdown([_record("rrt_star", 0, 170.0)])


def test_csv_round_trip_and_bad_header(tmp_path: Path) -> None:
    from uav_env.experiments.planning import write_runs_csv

    recs = [_record("a", 0, 10.0), _record("a", 1, 0.0, solved=False)]
    f = write_runs_csv(recs, tmp_path / "runs.csv")
    back = read_runs_csv(f)
    assert back[0] == recs[0]
    assert back[1].solved is False and math.isnan(back[1].length)
    (tmp_path / "bad.csv").write_text("planner,seed\nx,1\n")
    with pytest.raises(ValueError, match=r"bad\.csv: unexpected columns"):
        read_runs_csv(tmp_path / "bad.csv")


def test_ablation_groups_match_paper_table4() -> None:
    assert list(ABLATION_GROUPS) == [
        "A", "A+B", "A+C", "A+D", "A+E", "A+B+C", "A+B+D", "A+B+E", "A+C+D", "A+C+E",
        "A+D+E", "A+B+C+D+E",
    ]  # fmt: skip
    for group in ABLATION_GROUPS:
        cfg = ablation_config(group, SMALL)
        for letter in "BCDE":
            assert getattr(cfg, f"module_{letter.lower()}") == (letter in group.split("+"))
        assert cfg.n_max == SMALL.n_max
    with pytest.raises(ValueError, match=r"ablation group 'A\+F': unknown"):
        ablation_config("A+F")


# ------------------------------------------------------------------------------ runner


def test_runner_writes_csv_tables_config_and_pictures(tmp_path: Path, registry: None) -> None:
    calls: list[tuple[int, int]] = []
    out = tmp_path / "exp"
    recs = run_planner_experiment(
        SCENE,
        ["bit_star", "straight"],
        seeds=2,
        config=SMALL,
        processes=1,
        progress=lambda d, t: calls.append((d, t)),
        out_dir=out,
        reference="bit_star",
    )
    assert calls == [(1, 4), (2, 4), (3, 4), (4, 4)]
    assert [(r.label, r.seed) for r in recs] == [
        ("bit_star", 0), ("bit_star", 1), ("straight", 0), ("straight", 1)
    ]  # fmt: skip
    bit = [r for r in recs if r.label == "bit_star"]
    assert all(r.solved and r.collision_free for r in bit)
    assert all(r.length > 26.0 and r.iterations == SMALL.n_max for r in bit)
    # the straight line crosses the wall: reported solved, counted as a failed run
    straight = [r for r in recs if r.label == "straight"]
    assert all(not r.solved and not r.collision_free and math.isnan(r.length) for r in straight)
    with (out / "runs.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert {"planner", "seed", "solved", "collision_free", "length", "nodes", "time",
            "time_first", "mean_curvature", "max_turn_deg", "mean_curvature_resampled",
            "max_turn_deg_resampled"} <= set(CSV_COLUMNS)  # fmt: skip
    assert len(rows) == 4 and rows[2]["solved"] == "False"
    t2 = (out / "table2.md").read_text()
    assert "| metric | bit_star | straight |" in t2 and "| solved runs | 2/2 | 0/2 |" in t2
    t3 = (out / "table3.md").read_text()
    assert "| straight | – |" in t3  # no solved runs to compare against
    assert load_config(out / "config.yaml").planner == SMALL
    for name in ("paths_top.png", "paths_3d.png"):
        assert (out / name).read_bytes()[:8] == PNG_MAGIC


def test_runner_same_seeds_same_results(registry: None) -> None:
    a = run_planner_experiment(OPEN, ["bit_star"], seeds=2, config=SMALL, processes=0)
    b = run_planner_experiment(OPEN, ["bit_star"], seeds=2, config=SMALL, processes=0)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.path, y.path)
    assert not np.array_equal(a[0].path, a[1].path)


def test_ablation_writes_table4(tmp_path: Path, registry: None) -> None:
    out = tmp_path / "abl"
    recs = run_ablation_experiment(
        OPEN, seeds=2, config=SMALL, processes=1, groups=["A", "A+B+C+D+E"],
        planner="straight", out_dir=out,
    )  # fmt: skip
    assert [r.label for r in recs] == ["A", "A", "A+B+C+D+E", "A+B+C+D+E"]
    assert all(r.solved for r in recs)  # open space: the straight line is free
    t4 = (out / "table4.md").read_text().splitlines()
    assert t4[2].startswith("| group | modules | solved | path length (m) |")
    assert t4[4].startswith("| 1 | A | 2/2 | 26.00 ± ")
    assert t4[5].startswith("| 2 | A+B+C+D+E | 2/2 |")
    assert (out / "ablation.png").read_bytes()[:8] == PNG_MAGIC
    assert (out / "runs.csv").is_file() and (out / "config.yaml").is_file()


def test_runner_errors(registry: None) -> None:
    with pytest.raises(ValueError, match="planner 'nope': unknown"):
        run_planner_experiment(SCENE, ["nope"], seeds=1, config=SMALL)
    with pytest.raises(ValueError, match="repeated"):
        run_planner_experiment(SCENE, ["bit_star", "bit_star"], seeds=1, config=SMALL)
    with pytest.raises(ValueError, match="at least one"):
        run_planner_experiment(SCENE, [], seeds=1, config=SMALL)
    with pytest.raises(ValueError, match="seeds"):
        run_planner_experiment(SCENE, ["bit_star"], seeds=0, config=SMALL)
    with pytest.raises(ValueError, match="processes"):
        run_planner_experiment(SCENE, ["bit_star"], seeds=1, config=SMALL, processes=-1)
    with pytest.raises(ValueError, match="unknown scene 'no_such_scene'"):
        run_planner_experiment("no_such_scene", ["bit_star"], seeds=1, config=SMALL)
    with pytest.raises(ValueError, match="ablation group 'Z': unknown"):
        run_ablation_experiment(SCENE, seeds=1, config=SMALL, groups=["Z"])
    with pytest.raises(ValueError, match="groups: give at least one ablation group"):
        run_ablation_experiment(SCENE, seeds=1, config=SMALL, groups=[])
    with pytest.raises(ValueError, match="groups: repeated names"):
        run_ablation_experiment(SCENE, seeds=1, config=SMALL, groups=["A", "A"])
    with pytest.raises(ValueError, match="planner 'nope': unknown"):
        run_ablation_experiment(SCENE, seeds=1, config=SMALL, groups=["A"], planner="nope")
    with pytest.raises(RuntimeError, match="run 'exploding' seed 0: ArithmeticError: boom"):
        run_planner_experiment(SCENE, ["exploding"], seeds=1, config=SMALL, processes=1)


def test_check_run_rejects_what_would_fail_every_run_before_any_starts() -> None:
    crowded = dataclasses.replace(SMALL, delta_safe=13.0)  # the wall is 12.5 m from the start
    for kwargs, message in (
        ({"seconds": -1.0}, r"budget\.seconds"),
        ({"seconds": math.nan}, r"budget\.seconds"),
        ({"processes": 1.5}, "processes: must be an integer"),
        ({"seeds": True}, "seeds"),
    ):
        with pytest.raises(ValueError, match=message):
            check_run(SCENE, SMALL, **kwargs)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"problem\.start: .* is in collision"):
        check_run(SCENE, crowded)
    with pytest.raises(ValueError, match=r"problem\.start: .* is in collision"):
        run_ablation_experiment(SCENE, seeds=1, config=crowded, groups=["A"], processes=2)
    assert check_run(SCENE, SMALL) is SCENE


def test_experiments_use_the_world_settings_and_record_them(tmp_path: Path) -> None:
    from uav_env.config import WorldConfig

    coarse = WorldConfig(segment_length_quantum=0.1)
    out = tmp_path / "w"
    records = run_planner_experiment(
        SCENE, ["bit_star"], seeds=1, config=SMALL, processes=0, out_dir=out, world=coarse,
        plots=False,
    )  # fmt: skip
    assert records[0].solved
    assert load_config(out / "config.yaml").world == coarse


def test_a_rerun_into_the_same_folder_leaves_no_stale_table(tmp_path: Path) -> None:
    out = tmp_path / "again"
    run_planner_experiment(
        SCENE, ["bit_star", "dasrrt_star"], seeds=1, config=SMALL, processes=0, out_dir=out,
        plots=False,
    )  # fmt: skip
    (out / "notes.txt").write_text("mine")
    assert (out / "table3.md").is_file()
    run_planner_experiment(
        SCENE, ["bit_star"], seeds=1, config=SMALL, processes=0, out_dir=out, plots=False
    )
    assert not (out / "table3.md").exists()  # one planner: no p-values
    assert {r.planner for r in read_runs_csv(out / "runs.csv")} == {"bit_star"}
    assert (out / "notes.txt").read_text() == "mine"  # not ours: left alone
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="exists and is not a folder"):
        prepare_output_dir(tmp_path / "file", EXPERIMENT_OUTPUTS)


@pytest.mark.slow
def test_worker_processes_and_ompl_seeding() -> None:
    pytest.importorskip("ompl")
    planners = ["bit_star", "ompl_rrt_star"]
    cfg = dataclasses.replace(SMALL, n_max=2000)
    a = run_planner_experiment(SCENE, planners, seeds=2, config=cfg, processes=2)
    b = run_planner_experiment(SCENE, planners, seeds=2, config=cfg, processes=2)
    assert [(r.label, r.seed) for r in a] == [(p, s) for p in planners for s in range(2)]
    for x, y in zip(a, b, strict=True):
        assert x.solved == y.solved
        np.testing.assert_array_equal(x.path, y.path)  # fresh process per OMPL run
    ompl = [r for r in a if r.planner == "ompl_rrt_star"]
    assert ompl[0].solved and not np.array_equal(ompl[0].path, ompl[1].path)


# ------------------------------------------------------------------------------ pictures


@pytest.fixture(scope="module")
def bit_result() -> Iterator[PlanResult]:
    with World(SCENE) as w:
        prob = PlanningProblem.from_world(w, goal_tolerance=1.0, margin=0.5)
        from uav_env.planning import make_planner

        yield make_planner("bit_star").solve(prob, Budget(300), np.random.default_rng(0))


def test_plots_write_png(tmp_path: Path, bit_result: PlanResult) -> None:
    paths = {"bit_star": bit_result.path, "line": np.array([[2, 6, 3], [28, 6, 3.0]])}
    for fn, name in ((plot_paths_top, "top.png"), (plot_paths_3d, "sub/3d.png")):
        f = fn(SCENE, paths, tmp_path / name)
        assert f.read_bytes()[:8] == PNG_MAGIC
    f = plot_tree_growth(SCENE, bit_result, tmp_path / "tree.png")
    assert f.read_bytes()[:8] == PNG_MAGIC
    final_only = dataclasses.replace(bit_result, tree_snapshots={})
    f = plot_tree_growth(SCENE, {"a": bit_result, "b": final_only}, tmp_path / "grid.png")
    assert f.read_bytes()[:8] == PNG_MAGIC
    recs = [_record(g, s, 20.0 + s + i) for i, g in enumerate(["A", "A+B"]) for s in range(3)]
    f = plot_ablation_bars(recs, tmp_path / "bars.png")
    assert f.read_bytes()[:8] == PNG_MAGIC


def test_plot_errors(tmp_path: Path, bit_result: PlanResult) -> None:
    with pytest.raises(ValueError, match=r"paths\['bad'\]: expected shape"):
        plot_paths_top(SCENE, {"bad": np.zeros((3, 2))}, tmp_path / "x.png")
    with pytest.raises(ValueError, match="metric 'speed': unknown"):
        plot_ablation_bars([], tmp_path / "x.png", metrics=["speed"])
    broken = dataclasses.replace(
        bit_result, tree_snapshots={5: (np.zeros((3, 3)), np.zeros(2, dtype=np.int64))}
    )
    with pytest.raises(ValueError, match=r"bit_star\.tree_snapshots\[5\]: 3 nodes but 2 parents"):
        plot_tree_growth(SCENE, broken, tmp_path / "x.png")
    with pytest.raises(ValueError, match="nothing to draw"):
        plot_tree_growth(SCENE, {}, tmp_path / "x.png")


# ------------------------------------------------------------------------------ scripts

#: the run-file line of SMALL
SMALL_RUN = "planner: {n_max: 150, eps_goal: 1.0, delta_safe: 0.5}\n"


def _cli_inputs(tmp_path: Path, **runs: str) -> tuple[Path, dict[str, Path]]:
    """The tiny scene as a file, and one run file ``<name>.yaml`` per keyword (its text)."""
    from uav_env.scenario.io import save_scene

    files = {}
    for name, text in runs.items():
        files[name] = tmp_path / f"{name}.yaml"
        files[name].write_text(text)
    return save_scene(SCENE, tmp_path / "tiny.yaml"), files


def test_cli_scripts_write_results(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from uav_env.cli import experiment, plan

    scene_file, runs = _cli_inputs(tmp_path, small=SMALL_RUN)
    overrides = runs["small"]
    argv = ["planners", "--scene", str(scene_file), "--config", str(overrides), "--seeds", "2",
            "--processes", "1", "--planners", "bit_star", "--runs-dir", str(tmp_path),
            "--name", "cli"]  # fmt: skip
    assert experiment.main(argv) == 0
    assert "| solved runs | 2/2 |" in capsys.readouterr().out
    assert len(read_runs_csv(tmp_path / "cli" / "runs.csv")) == 2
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


@pytest.mark.slow
def test_worker_pool_matches_in_process_runs() -> None:
    pooled = run_planner_experiment(SCENE, ["bit_star"], seeds=3, config=SMALL, processes=2)
    local = run_planner_experiment(SCENE, ["bit_star"], seeds=3, config=SMALL, processes=0)
    assert [r.seed for r in pooled] == [0, 1, 2]
    for x, y in zip(pooled, local, strict=True):
        np.testing.assert_array_equal(x.path, y.path)
        assert (x.length, x.nodes) == (y.length, y.nodes)


def test_planner_options_are_parsed_with_yaml_scalars() -> None:
    got = parse_planner_options(["rrt_star_apf.k_apf=2", "bit_star.batch_size=20", "x.y=true"])
    assert got == {"rrt_star_apf": {"k_apf": 2}, "bit_star": {"batch_size": 20}, "x": {"y": True}}
    assert parse_planner_options([]) == {}
    assert parse_planner_options(["bit_star.eta=1e3", "x.m=resample"]) == {
        "bit_star": {"eta": 1000.0},
        "x": {"m": "resample"},
    }
    for bad in ("k_apf=2", "rrt_star_apf.k_apf", ".k=1", "a.=1"):
        with pytest.raises(ValueError, match=r"expected PLANNER\.OPTION=VALUE"):
            parse_planner_options([bad])
    with pytest.raises(ValueError, match="given twice"):
        parse_planner_options(["a.b=1", "a.b=2"])
    with pytest.raises(ValueError, match="cannot read the value"):
        parse_planner_options(["a.b=[1"])


def test_planner_options_reach_the_runs_and_are_recorded(tmp_path: Path) -> None:
    base = run_planner_experiment(SCENE, ["bit_star"], seeds=2, config=SMALL, processes=0)
    recs = run_planner_experiment(
        SCENE,
        ["bit_star"],
        seeds=2,
        config=SMALL,
        processes=0,
        options={"bit_star": {"batch_size": 7}},
        out_dir=tmp_path,
        plots=False,
    )
    assert any(not np.array_equal(a.path, b.path) for a, b in zip(base, recs, strict=True))
    direct = make_planner("bit_star", SMALL, batch_size=7)
    with World(SCENE) as world:
        problem = PlanningProblem.from_world(world, goal_tolerance=1.0, margin=0.5)
        res = direct.solve(problem, Budget(iterations=SMALL.n_max), np.random.default_rng(0))
    np.testing.assert_array_equal(res.path, recs[0].path)
    meta = read_mapping(tmp_path / "experiment.yaml")
    assert meta["planner_options"] == {"bit_star": {"batch_size": 7}}


def test_bad_planner_options_fail_before_any_run() -> None:
    calls: list[tuple[int, int]] = []
    for planner, opts, message in (
        ("bit_star", {"config": 1}, "config: not an option"),
        ("rrt_star_apf", {"params": {"k_apf": 2.0}}, "params: expected APFParams, got dict"),
        ("rrt_star", {"snapshots": "maybe"}, "snapshots: expected a boolean"),
        ("dasrrt_star", {"step_mode": "paper"}, "PlannerConfig fields: the planner: group"),
    ):
        with pytest.raises(ValueError, match=message):
            run_planner_experiment(
                SCENE,
                [planner],
                seeds=1,
                config=SMALL,
                progress=lambda d, t: calls.append((d, t)),
                options={planner: opts},
            )
    assert calls == []  # nothing ran
    with pytest.raises(ValueError, match="planner 'rrt_star_apf' is not in this run"):
        run_planner_experiment(
            SCENE, ["bit_star"], seeds=1, config=SMALL, options={"rrt_star_apf": {"k_apf": 2.0}}
        )
    with pytest.raises(ValueError, match="batch_sise"):
        run_planner_experiment(
            SCENE, ["bit_star"], seeds=1, config=SMALL, options={"bit_star": {"batch_sise": 7}}
        )
    with pytest.raises(ValueError, match="k_apf"):
        run_planner_experiment(
            SCENE,
            ["rrt_star_apf"],
            seeds=1,
            config=SMALL,
            options={"rrt_star_apf": {"k_apf": -1.0}},
        )


def test_run_files_carry_planner_options(tmp_path: Path) -> None:
    f = tmp_path / "run.yaml"
    f.write_text("planner: {n_max: 150}\nplanner_options:\n  bit_star: {batch_size: 7}\n")
    cfg, opts = load_run_config(f)
    assert cfg.planner.n_max == 150 and opts == {"bit_star": {"batch_size": 7}}
    assert load_run_config(None)[1] == {}
    assert merge_planner_options(opts, {"bit_star": {"eta": 2.0}, "x": {"y": 1}}) == {
        "bit_star": {"batch_size": 7, "eta": 2.0},
        "x": {"y": 1},
    }
    assert merge_planner_options(opts, {"bit_star": {"batch_size": 9}})["bit_star"] == {
        "batch_size": 9
    }
    for text, message in (
        ("planner_options: 3\n", r"run\.yaml: planner_options: expected planner name"),
        ("planner_options: []\n", r"run\.yaml: planner_options: expected planner name"),
        ("planner_options: false\n", r"run\.yaml: planner_options: expected planner name"),
        (
            "planner_options: {bit_star: {config: 1}}\n",
            r"run\.yaml: planner_options\.bit_star: config: not an option",
        ),
        ("planner_options: {bit_star: 3}\n", r"run\.yaml: planner_options: expected planner"),
        ("planner_options: {nope: {a: 1}}\n", r"run\.yaml: planner_options\.nope: unknown planner"),
        (
            "planner_options: {bit_star: {batch_sise: 7}}\n",
            r"run\.yaml: planner_options\.bit_star: .*batch_sise",
        ),
        ("planner: {n_maxx: 1}\n", r"run\.yaml: planner\.n_maxx: unknown key"),
    ):
        f.write_text(text)
        with pytest.raises(ValueError, match=message):
            load_run_config(f)


def test_cli_reads_planner_options_from_the_run_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from uav_env.cli import experiment

    options = "planner_options:\n  bit_star: {batch_size: 7}\n  rrt_star_apf: {k_apf: 2.0}\n"
    scene_file, runs = _cli_inputs(tmp_path, run=SMALL_RUN + options)
    run = runs["run"]
    argv = ["planners", "--scene", str(scene_file), "--config", str(run), "--seeds", "1",
            "--processes", "1", "--planners", "bit_star", "--runs-dir", str(tmp_path)]  # fmt: skip
    assert experiment.main([*argv, "--name", "file"]) == 0
    meta = read_mapping(tmp_path / "file" / "experiment.yaml")
    assert meta["planner_options"] == {"bit_star": {"batch_size": 7}}  # APF's is not used here
    assert experiment.main([*argv, "--name", "both", "--option", "bit_star.batch_size=9"]) == 0
    meta = read_mapping(tmp_path / "both" / "experiment.yaml")
    assert meta["planner_options"] == {"bit_star": {"batch_size": 9}}  # the command line wins
    capsys.readouterr()
    run.write_text("planner_options: {bit_star: {batch_sise: 7}}\n")
    with pytest.raises(SystemExit) as exc:
        experiment.main([*argv, "--name", "bad"])
    assert exc.value.code == 2 and "planner_options.bit_star" in capsys.readouterr().err


def test_cli_usage_errors_exit_2_before_anything_is_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from uav_env.cli import experiment, plan

    scene_file, runs = _cli_inputs(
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

    scene_file, runs = _cli_inputs(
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


@pytest.mark.slow
def test_an_unguarded_script_fails_with_a_hint_instead_of_hanging(tmp_path: Path) -> None:
    # spawned workers re-import the main script; without the __main__ guard each one starts
    # an experiment of its own while bootstrapping and dies. A multiprocessing.Pool replaced
    # them forever (a hang); the executor reports the broken pool.
    import subprocess
    import sys

    script = tmp_path / "unguarded.py"
    script.write_text(
        "from uav_env.config import PlannerConfig\n"
        "from uav_env.experiments.planning import run_planner_experiment\n"
        "run_planner_experiment('paper_urban', ['rrt_star'], seeds=2, processes=2,\n"
        "                       config=PlannerConfig(n_max=10))\n"
    )
    done = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode != 0
    assert "if __name__ == '__main__':" in done.stderr


def test_an_option_that_clashes_with_make_planners_own_arguments_is_a_value_error() -> None:
    with pytest.raises(ValueError, match=r"rrt_star: .*multiple values for argument 'name'"):
        check_planner_options("rrt_star", PlannerConfig(), {"name": "x"})
