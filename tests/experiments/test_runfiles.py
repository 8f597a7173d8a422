"""Run files, planner options and output folders."""

from __future__ import annotations

from pathlib import Path

import pytest

from uav_env.config import PlannerConfig
from uav_env.experiments.runfiles import (
    check_planner_options,
    load_run_config,
    merge_planner_options,
    parse_planner_options,
)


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
        (
            "planner_options: {nope: {a: 1}}\n",
            r"run\.yaml: planner_options\.nope: planner 'nope': unknown",
        ),
        (
            "planner_options: {bit_star: {batch_sise: 7}}\n",
            r"run\.yaml: planner_options\.bit_star: .*batch_sise",
        ),
        ("planner: {n_maxx: 1}\n", r"run\.yaml: planner\.n_maxx: unknown key"),
    ):
        f.write_text(text)
        with pytest.raises(ValueError, match=message):
            load_run_config(f)


def test_an_option_that_clashes_with_make_planners_own_arguments_is_a_value_error() -> None:
    with pytest.raises(ValueError, match=r"rrt_star: .*multiple values for argument 'name'"):
        check_planner_options("rrt_star", PlannerConfig(), {"name": "x"})
