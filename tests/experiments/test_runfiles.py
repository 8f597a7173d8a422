"""Run files and the command line's overrides: one configuration tree, --set and --option."""

from __future__ import annotations

from pathlib import Path

import pytest

from uav_env.config import APFParams, BITStarConfig, Config, OMPLConfig
from uav_env.experiments.runfiles import parse_option_items, resolve_run

ALL = ("rrt_star", "dasrrt_star", "rrt_star_apf", "rrt_star_prime", "bit_star")
OMPL = ("ompl_rrt_star", "ompl_bit_star")


def test_option_items_are_overrides_of_the_planners_groups_read_as_yaml_scalars() -> None:
    got = parse_option_items(["rrt_star_apf.k_apf=2", "bit_star.batch_size=20"], ALL)
    assert got == {"rrt_star_apf": {"k_apf": 2}, "bit_star": {"batch_size": 20}}
    assert parse_option_items([], ALL) == {}
    assert parse_option_items(["bit_star.eta=1e3", "rrt_star_prime.m=resample"], ALL) == {
        "bit_star": {"eta": 1000.0},
        "rrt_star_prime": {"m": "resample"},  # a field the tree checks, not this parser
    }
    # the ompl_* planners share one group
    assert parse_option_items(["ompl_bit_star.simplify=true", "ompl_rrt_star.eta=2"], OMPL) == {
        "ompl": {"simplify": True, "eta": 2}
    }


def test_bad_option_items_are_value_errors_naming_the_item() -> None:
    for bad in ("k_apf=2", "rrt_star_apf.k_apf", ".k=1", "rrt_star_apf.=1", "rrt_star_apf.k.a=1"):
        with pytest.raises(ValueError, match=rf"--option '{bad}': expected PLANNER\.OPTION=VALUE"):
            parse_option_items([bad], ALL)
    with pytest.raises(ValueError, match=r"bit_star\.eta=2': planner_options\.bit_star\.eta is "):
        parse_option_items(["bit_star.eta=1", "bit_star.eta=2"], ALL)
    with pytest.raises(
        ValueError,
        match=r"'ompl_bit_star\.simplify=false': planner_options\.ompl\.simplify is given twice "
        r"\(also by 'ompl_rrt_star\.simplify=true'\)",
    ):
        parse_option_items(["ompl_rrt_star.simplify=true", "ompl_bit_star.simplify=false"], OMPL)
    with pytest.raises(ValueError, match=r"--option 'bit_star\.eta=\[1': cannot read the value"):
        parse_option_items(["bit_star.eta=[1"], ALL)
    with pytest.raises(ValueError, match=r"planner 'rrt_star_apf' is not in this run \(\['bit_"):
        parse_option_items(["rrt_star_apf.k_apf=2.0"], ["bit_star"])
    # the RRT* family's parameters are the planner group: the error says how to set them
    for item, use in (
        ("rrt_star.goal_bias=0.1", "--set planner.goal_bias=0.1"),
        ("dasrrt_star.step_mode=paper", "--set planner.step_mode=paper"),
        ("rrt_star.snapshots=false", "--set planner.snapshots=false"),
    ):
        name = item.split(".")[0]
        with pytest.raises(ValueError, match=rf"{name} has no planner_options group .*: use {use}"):
            parse_option_items([item], ALL)


def test_a_run_file_is_a_configuration_file(tmp_path: Path) -> None:
    f = tmp_path / "run.yaml"
    f.write_text(
        "planner: {n_max: 150}\n"
        "planner_options:\n  bit_star: {batch_size: 7}\n  rrt_star_apf: {k_apf: 2.0}\n"
    )
    cfg = resolve_run(f, ["bit_star"])
    assert cfg.planner.n_max == 150 and cfg.planner_options.bit_star == BITStarConfig(batch_size=7)
    assert cfg.planner_options.rrt_star_apf == APFParams(k_apf=2.0)  # kept: a shared file
    assert resolve_run(None, []) == Config()


def test_the_command_line_overrides_the_file_field_by_field(tmp_path: Path) -> None:
    f = tmp_path / "run.yaml"
    f.write_text("planner_options:\n  bit_star: {batch_size: 7}\n")
    cfg = resolve_run(f, ["bit_star"], options=["bit_star.eta=2.0"])
    assert cfg.planner_options.bit_star == BITStarConfig(batch_size=7, eta=2.0)
    cfg = resolve_run(f, ["bit_star"], options=["bit_star.batch_size=9"])
    assert cfg.planner_options.bit_star.batch_size == 9
    cfg = resolve_run(
        f, ["bit_star"], sets=["planner.n_max=30", "planner_options.bit_star.eta=1.5"],
        options=["bit_star.batch_size=9"],
    )  # fmt: skip
    assert cfg.planner.n_max == 30
    assert cfg.planner_options.bit_star == BITStarConfig(batch_size=9, eta=1.5)
    # an ompl_* planner's option is the shared group's field
    cfg = resolve_run(None, list(OMPL), options=["ompl_bit_star.simplify=true"])
    assert cfg.planner_options.ompl == OMPLConfig(simplify=True)
    # two fields of an ordered pair at once: checked together
    cfg = resolve_run(None, ["bit_star"], options=["bit_star.r_min=25", "bit_star.r_max=30"])
    assert (cfg.planner_options.bit_star.r_min, cfg.planner_options.bit_star.r_max) == (25, 30)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("planner_options: 3\n", r"planner_options: expected a mapping of its fields, got int"),
        ("planner_options: []\n", r"planner_options: expected a mapping of its fields, got list"),
        ("planner_options: false\n", r"planner_options: expected a mapping of its fields, got b"),
        ("planner_options: {bit_star: {config: 1}}\n", r"planner_options\.bit_star\.config: unk"),
        ("planner_options: {bit_star: 3}\n", r"planner_options\.bit_star: expected a mapping"),
        (
            "planner_options: {nope: {a: 1}}\n",
            r"planner_options\.nope: unknown key \(known: bit_star, informed_rrt_star, ompl, ",
        ),
        ("planner_options: {bit_star: {batch_sise: 7}}\n", r"planner_options\.bit_star\.batch_s"),
        (
            "planner_options: {rrt_star_apf: {k_apf: -1.0}}\n",
            r"planner_options\.rrt_star_apf\.k_apf: -1\.0 out of range",
        ),
        (
            "planner_options: {rrt_star_apf: {params: {k_apf: 2}}}\n",
            r"planner_options\.rrt_star_apf\.params: unknown key",
        ),
        # snapshots= is the RRT* classes' keyword in code, not a parameter of a file
        (
            "planner_options: {rrt_star: {snapshots: false}}\n",
            r"planner_options\.rrt_star: unknown key \(known: bit_star, ",
        ),
        ("planner: {n_maxx: 1}\n", r"planner\.n_maxx: unknown key"),
    ],
)
def test_a_bad_run_file_is_an_error_naming_the_file_and_the_key(
    tmp_path: Path, text: str, message: str
) -> None:
    f = tmp_path / "run.yaml"
    f.write_text(text)
    with pytest.raises(ValueError, match=rf"run\.yaml: {message}"):
        resolve_run(f, ["bit_star"])


@pytest.mark.parametrize(
    ("sets", "options", "message"),
    [
        ((), ("bit_star.batch_sise=7",), r"--option: planner_options\.bit_star\.batch_sise: unk"),
        ((), ("bit_star.config=1",), r"--option: planner_options\.bit_star\.config: unknown key"),
        ((), ("bit_star.name=x",), r"--option: planner_options\.bit_star\.name: unknown key"),
        ((), ("rrt_star_apf.params=1",), r"planner_options\.rrt_star_apf\.params: unknown key"),
        ((), ("rrt_star_apf.k_apf=-1",), r"--option: planner_options\.rrt_star_apf\.k_apf: -1"),
        ((), ("ompl_bit_star.simplify=maybe",), r"options\.ompl\.simplify: expected a boolean"),
        ((), ("bit_star.r_min=25",), r"--option: planner_options\.bit_star\.r_min: 25\.0 exceeds"),
        (("planner.n_maxx=3",), (), r"--set: planner\.n_maxx: unknown key"),
        (("n_max=3",), (), r"--set 'n_max=3': expected GROUP\.FIELD=VALUE"),
        (("planner.n_max=[1",), (), r"--set 'planner\.n_max=\[1': cannot read the value"),
        (
            ("planner_options.bit_star.eta=1.5",),
            ("bit_star.eta=2",),
            r"--option: planner_options\.bit_star\.eta is also given by --set",
        ),
    ],
)
def test_a_bad_command_line_item_is_an_error_naming_the_flag_and_the_key(
    sets: tuple[str, ...], options: tuple[str, ...], message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        resolve_run(None, [*ALL, *OMPL], sets=sets, options=options)


def test_an_unknown_planner_is_the_registrys_error() -> None:
    with pytest.raises(ValueError, match=r"planner 'nope': unknown \(known: "):
        resolve_run(None, ["bit_star", "nope"])
