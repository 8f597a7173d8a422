"""Passages narrower than the formation (docs/model.md §4.6): the fit test, the column fold in
the core, ``hierarchical_passage`` through a gap the paper's law is trapped at, and a gap no
UAV fits (trapped at its mouth, never a collision)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

from baselines import POLICIES, HierarchicalController, PassageController
from uav_env.cli.common import policy_config
from uav_env.config import Config, PassageConfig, override
from uav_env.control.formation import formation_offsets
from uav_env.env import UAVFormationEnv
from uav_env.experiments.evaluation import EpisodeSpec, evaluate_policies
from uav_env.guidance.leader import GlobalPath
from uav_env.guidance.passage import (
    column_offsets,
    column_ranks,
    column_reach,
    fold_target,
    folded_offsets,
    misfit_arcs,
    step_fold,
    stop_arc,
)
from uav_env.scenario.scene import Box, Formation, Scene
from uav_env.sim.world import World

START, GOAL = (5.0, 15.0, 5.0), (55.0, 15.0, 5.0)
PATH = np.array([START, (30.0, 15.0, 5.0), GOAL])
V5 = formation_offsets(5, "v", 2.0)  # ±4 m wide


def gap_scene(width: float) -> Scene:
    """A wall across x = 25…30 with one gap of ``width`` m about y = 15, a 5-UAV V at the
    start; the straight path through the gap's middle."""
    lo, hi = 15.0 - width / 2, 15.0 + width / 2
    return Scene(
        name=f"gap_{width:g}",
        bounds_min=(0.0, 0.0, 0.0),
        bounds_max=(60.0, 30.0, 10.0),
        start=START,
        goal=GOAL,
        formation=Formation(
            positions=tuple(tuple(np.add(START, d).tolist()) for d in V5),  # type: ignore[misc]
            offsets=tuple(tuple(d.tolist()) for d in V5),  # type: ignore[misc]
        ),
        static=(
            Box(center=(27.5, lo / 2, 5.0), size=(5.0, lo, 10.0)),
            Box(center=(27.5, (hi + 30.0) / 2, 5.0), size=(5.0, 30.0 - hi, 10.0)),
        ),
    )


# ------------------------------------------------------------------------------ pure pieces


def test_column_ranks_put_u1_first_then_by_slot_distance() -> None:
    assert column_ranks(V5).tolist() == [0, 1, 2, 3, 4]
    shuffled = V5[[3, 0, 4, 1, 2]]
    assert column_ranks(shuffled).tolist() == [3, 0, 4, 1, 2]
    assert column_reach(V5, 3.5) == pytest.approx(14.0)  # 4 · 3.5 > max ‖d_i‖ = 5.66


def test_the_v_does_not_fit_the_gap_and_fits_the_open_scene() -> None:
    path, cfg = GlobalPath(PATH), PassageConfig()
    with World(gap_scene(2.4)) as world:
        misfits = misfit_arcs(path, V5, world, 0.8, cfg)
    assert misfits.size and np.all(np.diff(misfits) > 0)
    # arc s is x − 5. First misfit: the segment from the path point (x, 15) to U2's slot
    # (x − 2, 17) passes within δ_safe of the wall's corner (25, 16.2) from x ≈ 24.6; last:
    # U4's slot (x − 4, 19) is within δ_safe + margin = 1.3 m of the far face x = 30 until
    # x = 35.3
    assert 19.0 <= misfits.min() <= 20.0 and 29.5 <= misfits.max() <= 30.5
    with World(dataclasses.replace(gap_scene(2.4), static=())) as world:  # no wall
        assert misfit_arcs(path, V5, world, 0.8, cfg).size == 0


def test_fold_target_and_the_rate_limited_fold() -> None:
    misfits = np.array([20.0, 20.5, 21.0])
    assert fold_target(misfits, 10.0, 5.0, 8.0) == 0.0  # 8 m ahead reaches 18
    assert fold_target(misfits, 12.5, 5.0, 8.0) == 1.0
    assert fold_target(misfits, 25.0, 5.0, 8.0) == 1.0  # the tail still in it
    assert fold_target(misfits, 26.5, 5.0, 8.0) == 0.0
    assert fold_target(np.zeros(0), 0.0, 5.0, 8.0) == 0.0
    beta = [0.0]
    for _ in range(50):
        beta.append(step_fold(beta[-1], 1.0, 0.5, 0.05))
    assert beta[1] == pytest.approx(0.025) and beta[40] == pytest.approx(1.0)
    assert max(beta) == 1.0 and step_fold(0.01, 0.0, 0.5, 0.05) == 0.0


def test_the_column_lies_on_the_path_behind_the_leader() -> None:
    path = GlobalPath(PATH)
    p0 = path.point_at(20.0)
    col = column_offsets(path, 20.0, p0, column_ranks(V5), 3.5)
    np.testing.assert_allclose(p0 + col, [[20 - 3.5 * k + 5.0, 15.0, 5.0] for k in range(5)])
    np.testing.assert_array_equal(folded_offsets(V5, col, 0.0), V5)
    np.testing.assert_allclose(folded_offsets(V5, col, 0.5), 0.5 * (V5 + col))


# ------------------------------------------------------------------------------- in the env


def _passage_env(width: float, **config: Any) -> UAVFormationEnv:
    cfg = override(Config(), {"passage": {"enabled": True}, **config})
    return UAVFormationEnv(gap_scene(width), 5, path=PATH, config=cfg)


def test_without_the_switch_the_offsets_never_change() -> None:
    env = UAVFormationEnv(gap_scene(2.4), 5, path=PATH, max_cycles=400)
    try:
        env.reset(seed=0)
        nominal = env.core.offsets.copy()
        zero = np.zeros(3, dtype=np.float32)
        while env.agents:
            env.step({a: zero for a in env.agents})
        np.testing.assert_array_equal(env.core.offsets, nominal)
        assert not env.core.fold.any()
    finally:
        env.close()


def _fly(
    env: UAVFormationEnv, policy: HierarchicalController, folds: list[float] | None = None
) -> dict[str, Any]:
    """Fly an episode; ``folds`` gets β of every step. While β = 1 every slot is on the
    (straight) path."""
    obs, _ = env.reset(seed=0)
    policy.reset()
    core = env.core
    while env.agents:
        obs, *_ = env.step(policy(obs))
        if folds is not None:
            folds.append(float(core.fold[0]))
            if folds[-1] == 1.0:
                slots = core.lead.p[0] + core.offsets[0]
                np.testing.assert_allclose(slots[:, 1:], [[15.0, 5.0]] * 5, atol=1e-9)
    assert env.episode_summary is not None
    return env.episode_summary


def test_the_passage_controller_flies_the_gap_the_papers_law_is_trapped_at() -> None:
    paper = UAVFormationEnv(gap_scene(2.4), 5, path=PATH)
    try:
        s = _fly(paper, HierarchicalController.for_env(paper))
        assert s["trapped"] is True and s["success"] is False
        assert s["flight_time"] < 80.0  # found early, not at the 300 s limit
    finally:
        paper.close()
    env = _passage_env(2.4)
    folds: list[float] = []
    try:
        s = _fly(env, PassageController.for_env(env), folds)
        assert s["success"] is True and s["collisions"] == 0 and s["trapped"] is False
        assert s["min_obstacle_distance"] > env.config.safety.delta_safe
        np.testing.assert_array_equal(env.core.offsets[0], V5)  # opened again at the goal
    finally:
        env.close()
    # the fold: 0 at the start, 1 through the gap, 0 again after it
    assert folds[0] == 0.0 and max(folds) == 1.0 and folds[-1] == 0.0


def test_a_gap_no_uav_fits_ends_trapped_at_its_mouth_without_a_collision() -> None:
    env = _passage_env(1.2)  # narrower than 2 δ_safe = 1.6 m
    try:
        s = _fly(env, PassageController.for_env(env))
        assert s["trapped"] is True and s["collisions"] == 0 and s["success"] is False
        assert s["flight_time"] < 120.0
        x = np.asarray(env.trajectory().p)[-1, :, 0]
        assert np.all(x < 25.0)  # every UAV stopped before the wall
        assert s["trapped_at"] is not None and len(s["trapped_at"]) == 3
    finally:
        env.close()


def test_the_passage_controller_refuses_an_env_without_the_fold() -> None:
    env = UAVFormationEnv(gap_scene(2.4), 5, path=PATH, max_cycles=5)
    try:
        with pytest.raises(ValueError, match=r"passage\.enabled"):
            PassageController.for_env(env)
    finally:
        env.close()


def test_policy_config_turns_the_fold_on_for_the_passage_policy_only() -> None:
    cfg = Config()
    assert policy_config("hierarchical_passage", cfg).passage.enabled is True
    assert policy_config("hierarchical", cfg) is cfg
    assert set(POLICIES) >= {"hierarchical", "hierarchical_passage"}


def test_the_harness_flies_each_policy_with_its_own_config(tmp_path: Any) -> None:
    cfg = override(Config(), {"env": {"max_cycles": 200}})
    names = ("hierarchical", "hierarchical_passage")
    rows = evaluate_policies(
        {n: POLICIES[n].for_env for n in names},
        [EpisodeSpec("random_city:9", 9, 5, label="c")],
        config=cfg,
        policy_configs={n: policy_config(n, cfg) for n in names},
        processes=0,
        out_dir=tmp_path,
    )
    assert [r["policy"] for r in rows] == list(names)  # the passage one did not refuse
    assert (tmp_path / "run.yaml").read_text().count("passage") >= 1


def test_a_squeeze_stops_the_path_points_and_a_grazed_corner_does_not() -> None:
    cfg = PassageConfig()
    path = GlobalPath(PATH)
    with World(gap_scene(1.6)) as world:  # 2 δ_safe: the path's clearance is δ_safe exactly
        stop = stop_arc(path, world, 0.8, cfg)
    assert stop == pytest.approx(20.0 - 0.8 - cfg.margin, abs=cfg.sample)  # the wall: x = 25
    with World(gap_scene(2.4)) as world:
        assert stop_arc(path, world, 0.8, cfg) == math.inf
    # one box whose face the path passes at δ_safe: beside one obstacle, no squeeze
    corner = dataclasses.replace(
        gap_scene(2.4), static=(Box(center=(27.5, 12.2, 5.0), size=(5.0, 4.0, 10.0)),)
    )
    with World(corner) as world:
        assert world.clearance(path.points_at(np.array([22.5])))[0] == pytest.approx(0.8)
        assert stop_arc(path, world, 0.8, cfg) == math.inf


def test_the_fold_is_the_last_observation_entry_only_with_the_switch() -> None:
    env = _passage_env(2.4)
    plain = UAVFormationEnv(gap_scene(2.4), 5, path=PATH, max_cycles=5)
    try:
        assert env.layout.size == plain.layout.size + 1 and env.layout.fold
        obs, _ = env.reset(seed=0)
        env.core.fold[0] = 0.25  # what the next step's observation carries
        obs, *_ = env.step({a: np.zeros(3, dtype=np.float32) for a in env.agents})
        fold = float(env.core.fold[0])
        assert fold > 0.0
        for o in obs.values():
            assert env.layout.decode(o)["fold"].tolist() == [np.float32(fold)]
    finally:
        env.close()
        plain.close()
