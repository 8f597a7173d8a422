"""The planner experiment suites: Tables 2-4, their checks, outputs and worker processes."""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import matplotlib
import numpy as np
import pytest

from tests.experiments.tiny import OPEN, PNG_MAGIC, SCENE, SMALL
from uav_env.config import (
    APFParams,
    BITStarConfig,
    OMPLConfig,
    PlannerOptions,
    WorldConfig,
    load_config,
    read_mapping,
    to_dict,
)
from uav_env.experiments.planning import (
    ABLATION_GROUPS,
    EXPERIMENT_OUTPUTS,
    ablation_config,
    check_run,
    option_groups,
    run_ablation_experiment,
    run_planner_experiment,
)
from uav_env.experiments.records import CSV_COLUMNS, read_runs_csv
from uav_env.experiments.store import prepare_output_dir, read_manifest
from uav_env.planning import make_planner
from uav_env.planning.base import Budget, PlanningProblem
from uav_env.scenario.scene import Box
from uav_env.sim.world import World

matplotlib.use("Agg")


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
    assert load_config(out / "config.yaml").planner == SMALL  # the base, not a group's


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


def test_an_experiment_refuses_a_closed_off_goal_before_any_run(tmp_path: Path) -> None:
    # the tiny scene's wall leaves a 3 m gap at y > 9; a second wall closes it: every run
    # would spend its budget, so the experiment stops before the first (nothing written)
    plug = Box(center=(15.0, 10.5, 3.0), size=(1.0, 3.0, 6.0))
    closed = dataclasses.replace(SCENE, name="closed", static=(*SCENE.static, plug))
    with pytest.raises(ValueError, match=r"cannot be reached from the start at margin 0\.5 m"):
        check_run(closed, SMALL)
    out = tmp_path / "never"
    with pytest.raises(ValueError, match="cannot be reached"):
        run_planner_experiment(closed, ["rrt_star"], seeds=2, config=SMALL, processes=0,
                               out_dir=out)  # fmt: skip
    assert not out.exists()


def test_experiments_use_the_world_settings_and_record_them(tmp_path: Path) -> None:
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


@pytest.mark.slow
def test_worker_pool_matches_in_process_runs() -> None:
    pooled = run_planner_experiment(SCENE, ["bit_star"], seeds=3, config=SMALL, processes=2)
    local = run_planner_experiment(SCENE, ["bit_star"], seeds=3, config=SMALL, processes=0)
    assert [r.seed for r in pooled] == [0, 1, 2]
    for x, y in zip(pooled, local, strict=True):
        np.testing.assert_array_equal(x.path, y.path)
        assert (x.length, x.nodes) == (y.length, y.nodes)


def test_planner_options_reach_the_runs_and_are_recorded(tmp_path: Path) -> None:
    base = run_planner_experiment(SCENE, ["bit_star"], seeds=2, config=SMALL, processes=0)
    bit = BITStarConfig(batch_size=7)
    recs = run_planner_experiment(
        SCENE,
        ["bit_star"],
        seeds=2,
        config=SMALL,
        processes=0,
        options=PlannerOptions(bit_star=bit),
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
    assert meta["planner_options"] == {"bit_star": to_dict(bit)}
    assert read_manifest(tmp_path)["definition"]["planner_options"] == {"bit_star": to_dict(bit)}
    assert load_config(tmp_path / "config.yaml").planner_options.bit_star == bit


def test_the_groups_of_the_planners_that_ran_are_recorded(tmp_path: Path, registry: None) -> None:
    options = PlannerOptions(rrt_star_apf=APFParams(k_apf=2.0), ompl=OMPLConfig(simplify=True))
    run_planner_experiment(
        SCENE, ["straight", "bit_star"], seeds=1, config=SMALL, processes=0, options=options,
        out_dir=tmp_path, plots=False, reference="bit_star",
    )  # fmt: skip
    # straight has no group; APF's and OMPL's are not used by this run
    assert read_mapping(tmp_path / "experiment.yaml")["planner_options"] == {
        "bit_star": to_dict(BITStarConfig())
    }
    assert load_config(tmp_path / "config.yaml").planner_options == options  # the whole tree
    assert option_groups(
        ["rrt_star", "ompl_bit_star", "bit_star", "ompl_rrt_star", "dasrrt_star"]
    ) == ("ompl", "bit_star")  # the ompl_* planners share one group
    assert option_groups(["rrt_star", "dasrrt_star"]) == ()


def test_options_that_are_not_a_planner_options_tree_fail_before_any_run() -> None:
    calls: list[tuple[int, int]] = []
    with pytest.raises(ValueError, match="options: expected a PlannerOptions, got dict"):
        run_planner_experiment(
            SCENE,
            ["bit_star"],
            seeds=1,
            config=SMALL,
            progress=lambda d, t: calls.append((d, t)),
            options={"bit_star": {"batch_size": 7}},  # type: ignore[arg-type]
        )
    assert calls == []  # nothing ran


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
