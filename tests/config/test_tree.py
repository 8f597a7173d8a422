"""The one configuration tree: every group reachable from Config, one definition per
quantity, one validation rule, a dump that reloads exactly."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import typing
from pathlib import Path

import numpy as np
import pytest

from tests.env.envkit import SMALL_PATH, SMALL_SCENE
from uav_env.config import (
    APFParams,
    BITStarConfig,
    Config,
    InformedParams,
    PlannerOptions,
    describe,
    dump_config,
    load_config,
    override,
    parse_set_items,
    save_config,
)
from uav_env.env import UAVFormationEnv
from uav_env.guidance.mission import mission_budget
from uav_env.planning import make_planner


def test_every_group_is_reachable_from_one_file(tmp_path: Path) -> None:
    f = tmp_path / "all.yaml"
    f.write_text(
        "mission: {pool_size: 3, plan_seed: 4}\n"
        "metrics: {trap_window: 12.0}\n"
        "render: {width: 300}\n"
        "env: {init_noise: 0.1, obs_scale: 8.0}\n"
        "leader: {search_window: 7.0}\n"
        "controller: {rho_min: 0.1}\n"
        "planner_options: {rrt_star_apf: {k_apf: 2.0}, bit_star: {batch_size: 100},"
        " ompl: {simplify: true}}\n"
    )
    c = load_config(f)
    assert (c.mission.pool_size, c.mission.plan_seed, c.metrics.trap_window) == (3, 4, 12.0)
    assert (c.render.width, c.env.init_noise, c.env.obs_scale) == (300, 0.1, 8.0)
    assert (c.leader.search_window, c.controller.rho_min) == (7.0, 0.1)
    opts = c.planner_options
    assert (opts.rrt_star_apf.k_apf, opts.bit_star.batch_size, opts.ompl.simplify) == (
        2.0,
        100,
        True,
    )


def test_the_planner_budget_of_the_env_is_planner_n_max() -> None:
    # before: the env's plan read MissionConfig.plan_iterations, the CLIs planner.n_max
    cfg = override(Config(), {"planner": {"n_max": 3000}, "mission": {"plan_seconds": 2.5}})
    budget = mission_budget(cfg)
    assert budget.iterations == 3000 and budget.seconds == 2.5
    assert mission_budget(Config()).seconds is None
    assert not hasattr(cfg.mission, "plan_iterations")


def test_one_definition_per_quantity() -> None:
    fields: dict[str, list[str]] = {}
    for group, cls in typing.get_type_hints(Config).items():
        for row in describe(cls):
            fields.setdefault(row["name"].rsplit(".", 1)[-1], []).append(f"{group}.{row['name']}")
    # the goal tolerance, the APF distance clamp, the trap window, the settle threshold and
    # the observation position scale are defined once
    for name in ("eps_goal", "rho_min", "trap_window", "trap_progress", "settle_error"):
        assert len(fields[name]) == 1, fields[name]
    assert "goal_tolerance" not in fields and "settle_threshold" not in fields
    assert fields["obs_scale"] == ["env.obs_scale"]


def test_the_env_uses_the_metrics_group_and_the_planner_goal_tolerance() -> None:
    env = UAVFormationEnv(
        SMALL_SCENE,
        3,
        path=SMALL_PATH,
        max_cycles=5,
        config={"metrics": {"trap_window": 3.0, "trap_progress": 0.25}},
    )
    try:
        env.reset(seed=0)
        assert env.config.metrics.trap_window == 3.0
        assert env.config.planner.eps_goal == 3.0
    finally:
        env.close()


@pytest.mark.parametrize(
    ("cls", "kwargs", "message"),
    [
        (InformedParams, {"p_g": 5.0}, r"InformedParams\.p_g: 5\.0 out of range"),
        (APFParams, {"r_u": -1.0}, r"APFParams\.r_u: -1\.0 out of range"),
        (BITStarConfig, {"r_min": 30.0}, r"r_min: 30\.0 exceeds r_max 20\.0"),
    ],
)
def test_every_group_validates_itself_the_same_way(
    cls: type, kwargs: dict[str, float], message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        cls(**kwargs)


def test_the_planner_takes_its_group_of_the_tree() -> None:
    opts = override(PlannerOptions(), {"rrt_star_apf": {"k_apf": 2.5}, "bit_star": {"eta": 2.0}})
    apf = make_planner("rrt_star_apf", options=opts)
    assert apf.params.k_apf == 2.5  # type: ignore[attr-defined]
    assert make_planner("rrt_star_apf", options=opts, k_apf=3.0).params.k_apf == 3.0  # type: ignore[attr-defined]
    assert make_planner("bit_star", options=opts).bit.eta == 2.0  # type: ignore[attr-defined]


def test_dump_reloads_exactly_and_documents_every_field(tmp_path: Path) -> None:
    cfg = override(
        Config(),
        {"planner": {"n_max": 1234, "step_mode": "paper"}, "env": {"init_noise": 0.125}},
    )
    text = dump_config(cfg)
    f = tmp_path / "dump.yaml"
    f.write_text(text)
    assert load_config(f) == cfg
    assert "n_max: 1234  # iterations [N_max; §5.1.1; 0 ≤ x]" in text
    assert "delta_max: 2.0  # base extension step [δ_max; m; §5.1.1; 0.0 < x]" in text
    n_fields = sum(len(describe(c)) for c in typing.get_type_hints(Config).values())
    assert (
        sum(1 for line in text.splitlines() if line.lstrip() and ": " in line and "#" in line)
        >= n_fields
    )
    # a run's saved config.yaml is that dump
    saved = save_config(cfg, tmp_path / "run" / "config.yaml")
    assert saved.read_text() == text and load_config(saved) == cfg


def test_set_items_become_nested_overrides() -> None:
    got = parse_set_items(
        ["planner.n_max=3000", "env.init_noise=1e-1", "planner_options.ompl.simplify=true"]
    )
    assert got == {
        "planner": {"n_max": 3000},
        "env": {"init_noise": 0.1},
        "planner_options": {"ompl": {"simplify": True}},
    }
    for bad in ("n_max=3", "planner.n_max", ".x=1"):
        with pytest.raises(ValueError, match=r"expected GROUP\.FIELD=VALUE"):
            parse_set_items([bad])
    with pytest.raises(ValueError, match=r"--set 'planner.n_max=\[1': cannot read the value"):
        parse_set_items(["planner.n_max=[1"])


def test_env_config_mapping_errors_name_the_key() -> None:
    with pytest.raises(ValueError, match=r"config: env\.nope: unknown key"):
        UAVFormationEnv(SMALL_SCENE, 3, path=SMALL_PATH, config={"env": {"nope": 1}})


def test_config_dump_command(tmp_path: Path) -> None:
    out = tmp_path / "resolved.yaml"
    run = subprocess.run(
        [sys.executable, "-m", "uav_env.cli.config", "--dump", "--set", "planner.n_max=42",
         "--out", str(out)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert load_config(out).planner.n_max == 42
    bad = subprocess.run(
        [sys.executable, "-m", "uav_env.cli.config", "--dump", "--set", "planner.nope=1"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert bad.returncode == 2 and "planner.nope: unknown key" in bad.stderr


def test_groups_are_frozen_dataclasses() -> None:
    for cls in typing.get_type_hints(Config).values():
        assert dataclasses.is_dataclass(cls)
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(cls(), dataclasses.fields(cls)[0].name, np.nan)
