"""Typed configuration: paper defaults, overrides from YAML/JSON, errors naming key and file."""

from __future__ import annotations

import dataclasses
import json
import typing
from pathlib import Path

import pytest

from uav_env.config import (
    Config,
    DynamicsConfig,
    PlannerConfig,
    describe,
    load_config,
    override,
    param,
    save_config,
)


def test_defaults_are_the_papers_printed_values() -> None:
    c = Config()
    assert (c.planner.n_max, c.planner.delta_max, c.planner.r_rewire) == (7000, 2.0, 10.0)
    assert (c.planner.eps_goal, c.planner.delta_safe) == (3.0, 0.8)
    assert (c.planner.p_f, c.planner.p_g, c.planner.rho, c.planner.beta) == (0.3, 0.3, 1.0, 0.8)
    assert c.planner.lam == pytest.approx(1 / 3) and c.planner.delta_min == 0.4
    assert c.planner.ds_smooth == 0.2
    assert (c.dynamics.u_max, c.dynamics.v_max, c.safety.r_u) == (6.0, 3.5, 5.0)


def test_configs_are_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        Config().planner.n_max = 5  # type: ignore[misc]


def test_every_field_is_documented() -> None:
    for name, cls in typing.get_type_hints(Config).items():
        for row in describe(cls):
            assert row["doc"], f"{name}.{row['name']} has no doc"


def test_yaml_override_applies_and_keeps_the_rest(tmp_path: Path) -> None:
    f = tmp_path / "run.yaml"
    f.write_text("planner:\n  n_max: 3000\n  module_d: false\ndynamics:\n  dt: 0.02\n")
    c = load_config(f)
    assert c.planner.n_max == 3000 and c.planner.module_d is False
    assert c.dynamics.dt == 0.02 and c.planner.delta_max == 2.0


def test_json_override_and_int_to_float(tmp_path: Path) -> None:
    f = tmp_path / "run.json"
    f.write_text(json.dumps({"safety": {"r_u": 6}}))
    c = load_config(f)
    assert c.safety.r_u == 6.0 and isinstance(c.safety.r_u, float)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("planner:\n  n_maxx: 3\n", r"run\.yaml: planner\.n_maxx: unknown key"),
        ("plannerr:\n  n_max: 3\n", r"run\.yaml: plannerr: unknown key"),
        ("planner:\n  n_max: many\n", r"run\.yaml: planner\.n_max: expected an integer"),
        ("planner:\n  n_max: 2.5\n", r"run\.yaml: planner\.n_max: expected an integer"),
        ("planner:\n  module_b: 1\n", r"run\.yaml: planner\.module_b: expected a boolean"),
        ("planner:\n  delta_max: true\n", r"run\.yaml: planner\.delta_max: expected a number"),
        ("planner:\n  delta_max: .nan\n", r"run\.yaml: planner\.delta_max: expected a finite"),
        (
            "planner:\n  delta_max: 0\n",
            r"run\.yaml: planner\.delta_max: 0.0 out of range, must be > 0",
        ),
        ("planner:\n  p_f: 1.5\n", r"run\.yaml: planner\.p_f: 1.5 out of range, must be ≤ 1"),
        ("planner:\n  n_max: -1\n", r"run\.yaml: planner\.n_max: -1 out of range, must be ≥ 0"),
        ("planner:\n  delta_min: 3.0\n", r"run\.yaml: planner\.delta_min: 3.0 exceeds delta_max"),
        (
            "planner:\n  step_mode: always\n",
            r"run\.yaml: planner\.step_mode: 'always' is not one of paper, fallback",
        ),
        ("planner:\n  step_mode: 1\n", r"run\.yaml: planner\.step_mode: expected a string"),
        ("planner: 3\n", r"run\.yaml: planner: expected a mapping of its fields, got int"),
        ("planner: [1]\n", r"run\.yaml: planner: expected a mapping of its fields, got list"),
        ("- 1\n- 2\n", r"run\.yaml: top level must be a mapping"),
        ("planner: [unclosed\n", r"run\.yaml: cannot parse"),
    ],
)
def test_bad_override_names_key_and_file(tmp_path: Path, text: str, match: str) -> None:
    f = tmp_path / "run.yaml"
    f.write_text(text)
    with pytest.raises(ValueError, match=match):
        load_config(f)


def test_missing_file_and_unknown_extension(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"nope\.yaml: cannot read file"):
        load_config(tmp_path / "nope.yaml")
    f = tmp_path / "run.toml"
    f.write_text("x = 1\n")
    with pytest.raises(ValueError, match=r"run\.toml: unknown extension"):
        load_config(f)


def test_saved_config_round_trips(tmp_path: Path) -> None:
    c = override(Config(), {"planner": {"n_max": 123}, "leader": {"k_att": 0.5}})
    for name in ("config.yaml", "config.json"):
        path = save_config(c, tmp_path / "sub" / name)
        assert load_config(path) == c


def test_override_of_a_single_group() -> None:
    p = override(PlannerConfig(), {"module_b": False})
    assert p == dataclasses.replace(PlannerConfig(), module_b=False)


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: PlannerConfig(n_max=-5), r"PlannerConfig\.n_max: -5 out of range, must be ≥ 0"),
        (lambda: PlannerConfig(delta_max=float("nan")), r"PlannerConfig\.delta_max: expected a"),
        (
            lambda: PlannerConfig(module_b=1),  # type: ignore[arg-type]
            r"PlannerConfig\.module_b: expected a boolean",
        ),
        (lambda: PlannerConfig(delta_min=5.0), r"PlannerConfig\.delta_min: 5.0 exceeds delta_max"),
        (lambda: DynamicsConfig(dt=0.0), r"DynamicsConfig\.dt: 0.0 out of range, must be > 0"),
    ],
)
def test_direct_construction_is_validated(build: typing.Callable[[], object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        build()


def test_ints_in_float_fields_become_floats() -> None:
    c = PlannerConfig(delta_max=3)
    assert c.delta_max == 3.0 and isinstance(c.delta_max, float)


def test_param_rejects_choices_on_a_non_string_field() -> None:
    with pytest.raises(TypeError, match="string fields only"):
        param(1.0, doc="x", choices=("a", "b"))
    with pytest.raises(TypeError, match="mutable defaults"):
        param([1.0], doc="x")


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        (
            "run.yaml",
            "planner: {n_max: 500}\nplanner: {module_d: false}\n",
            ":2: duplicate key 'planner'",
        ),
        ("run.json", '{"planner": {"n_max": 500, "n_max": 600}}', ": duplicate key 'n_max'"),
    ],
)
def test_a_duplicate_key_in_a_run_file_is_an_error_naming_file_and_line(
    tmp_path: Path, name: str, text: str, message: str
) -> None:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ValueError) as info:
        load_config(path)
    assert str(info.value) == f"{path}{message}"


def test_an_empty_group_changes_nothing(tmp_path: Path) -> None:
    f = tmp_path / "run.yaml"
    f.write_text("planner:\nworld:\n")
    assert load_config(f) == Config()


def test_override_needs_a_dataclass_instance_and_a_mapping() -> None:
    with pytest.raises(TypeError, match="override\\(\\) needs a dataclass instance"):
        override(PlannerConfig, {"n_max": 1})
    with pytest.raises(ValueError, match="config: expected a mapping, got list"):
        override(PlannerConfig(), [1])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"run\.yaml: expected a mapping, got int"):
        override(PlannerConfig(), 3, where="run.yaml")  # type: ignore[arg-type]
