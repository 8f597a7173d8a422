"""Formation metrics (docs/model.md §6) on synthetic trajectories."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

from uav_env.config import Config, MetricsConfig, PlannerConfig, SafetyConfig
from uav_env.task.metrics import (
    Trajectory,
    formation_summary,
    lost_box_of,
    min_pairwise_distance,
    nearest_neighbour_distance,
    order_parameter,
    step_metrics,
    summary_kwargs,
)

DT = 0.1
GOAL = np.array([20.0, 0.0, 0.0])
D = np.array([[0.0, 0.0, 0.0], [-2.0, 2.0, 0.0], [-2.0, -2.0, 0.0]])
KW: dict[str, Any] = {
    "goal_tolerance": 0.5,
    "r_s": 0.3,
    "delta_safe": 0.8,
    "settle_threshold": 0.5,
    "settle_steps": 3,
    "trap_window": 2.0,
    "trap_progress": 0.5,
}


def _straight(steps: int = 201, speed: float = 1.0, **change: Any) -> Trajectory:
    """Leader flying +x from 0 at ``speed``; three UAVs in perfect V formation."""
    t = DT * np.arange(steps)
    x = np.minimum(speed * t, GOAL[0])
    leader = np.stack([x, np.zeros(steps), np.zeros(steps)], axis=1)
    p = leader[:, None, :] + D
    v = np.zeros_like(p)
    v[:, :, 0] = np.where(speed * t < GOAL[0], speed, 0.0)[:, None]
    fields: dict[str, Any] = {
        "t": t,
        "p": p,
        "v": v,
        "e_p": np.zeros_like(p),
        "leader_p": leader,
        "min_obs_dist": np.full((steps, 3), 4.0),
        "modes": None,
        "alive": np.ones((steps, 3), dtype=bool),
        "goal": GOAL,
    }
    fields.update(change)
    return Trajectory(**fields)


def test_order_parameter_and_distances_by_hand() -> None:
    assert order_parameter(np.array([[1.0, 0, 0], [2.0, 0, 0], [0.5, 0, 0]])) == 1.0
    assert order_parameter(np.array([[1.0, 0, 0], [-1.0, 0, 0]])) == 0.0
    np.testing.assert_allclose(
        order_parameter(np.array([[1.0, 0, 0], [0, 1.0, 0]])), math.sqrt(2) / 2
    )
    assert math.isnan(order_parameter(np.zeros((3, 3))))
    assert min_pairwise_distance(D) == pytest.approx(math.sqrt(8))
    assert min_pairwise_distance(D[:1]) == math.inf
    np.testing.assert_allclose(nearest_neighbour_distance(D), [math.sqrt(8)] * 2 + [math.sqrt(8)])
    # UAV 0 dead: UAVs 1 and 2 (4 m apart) only see each other
    np.testing.assert_allclose(
        nearest_neighbour_distance(D, np.array([False, True, True])), [math.sqrt(8), 4.0, 4.0]
    )


def test_step_metrics() -> None:
    p = np.array([[0.0, 0, 0], [0.2, 0, 0], [5.0, 0, 0]])
    m = step_metrics(
        p,
        np.array([[3.0, 4.0, 0]] * 3),
        np.array([1.0, 0.5, 2.0]),
        np.ones(3, bool),
        r_s=0.3,
        delta_safe=0.8,
    )
    np.testing.assert_allclose(m["formation_error"], 5.0)
    np.testing.assert_allclose(m["min_neighbour_distance"], [0.2, 0.2, 4.8])
    assert m["collided"].tolist() == [True, True, False]


def test_perfect_flight_summary() -> None:
    s = formation_summary(_straight(), **KW)
    assert s["target_reached"] and not s["trapped"]
    assert s["collisions"] == 0
    assert s["flight_time"] == pytest.approx(19.5)  # leader within 0.5 m of x = 20 at t = 19.5
    assert s["min_uav_distance"] == pytest.approx(math.sqrt(8))
    assert s["min_obstacle_distance"] == 4.0
    assert s["mean_formation_error"] == 0.0
    assert s["order_parameter"] == pytest.approx(1.0)  # parallel while moving; hover skipped
    assert s["max_oscillation"] == 0.0
    assert s["mode_switches"] is None and s["recovery_time"] is None


def test_formation_error_mean() -> None:
    steps = 50
    e = np.zeros((steps, 3, 3))
    e[:10, :, 1] = 3.0  # 3 m off for the first 10 steps, then 0.2 m off on UAV 2
    e[10:, 2, 0] = 0.2
    s = formation_summary(_straight(steps, e_p=e), **KW)
    expected = (10 * 3 * 3.0 + 40 * 0.2) / (steps * 3)
    assert s["mean_formation_error"] == pytest.approx(expected)


def test_oscillation_measures_jitter_not_a_slow_swerve() -> None:
    steps = 200  # 20 s at DT = 0.1; the window is 2 s = 21 samples (half = 10)
    t = DT * np.arange(steps)
    # jitter: UAV 2's error alternates 0 / 0.4 m every step. A centred 21-sample window holds
    # 11 samples of its own kind and 10 of the other: the mean is 0.4·11/21 about a 0.4 sample
    # and 0.4·10/21 about a 0 one, so every deviation is 0.4·10/21
    jitter = np.zeros((steps, 3, 3))
    jitter[1::2, 2, 0] = 0.4
    s = formation_summary(_straight(steps, e_p=jitter), **KW, oscillation_window=2.0)
    assert s["max_oscillation"] == pytest.approx(0.4 * 10 / 21)
    # a 2 m avoidance swerve over 8 s, e = 1 − cos(ωt) with ω = π/4, is an excursion: about
    # its peak the centred mean of cos is cos·D, D = (1 + 2 Σ_k cos(ω·0.1 k))/21 (k = 1..10),
    # so the largest deviation is 1 − D = 0.109 m: half of the 0.19 m that 0.4 m of jitter
    # reads, for five times the excursion
    swerve = np.zeros((steps, 3, 3))
    bump = (t >= 5.0) & (t < 13.0)
    swerve[bump, 1, 1] = 2.0 * np.sin(np.pi * (t[bump] - 5.0) / 8.0) ** 2
    s2 = formation_summary(_straight(steps, e_p=swerve), **KW, oscillation_window=2.0)
    omega = math.pi / 4
    d = (1 + 2 * sum(math.cos(omega * DT * k) for k in range(1, 11))) / 21
    assert s2["max_oscillation"] == pytest.approx(1 - d, rel=1e-9)
    # the default 1 s window (11 samples, half = 5 odd: a 0 sample has six 0.4 neighbours of
    # the other kind) reads the same swerve as 0.028 m and the jitter as 0.4·6/11
    s3 = formation_summary(_straight(steps, e_p=swerve), **KW)
    d1 = (1 + 2 * sum(math.cos(omega * DT * k) for k in range(1, 6))) / 11
    assert s3["max_oscillation"] == pytest.approx(1 - d1, rel=1e-9)
    assert formation_summary(_straight(steps, e_p=jitter), **KW)["max_oscillation"] == (
        pytest.approx(0.4 * 6 / 11)
    )
    # shorter than the window: undefined
    short = formation_summary(_straight(15, e_p=jitter[:15]), **KW, oscillation_window=2.0)
    assert math.isnan(short["max_oscillation"])
    with pytest.raises(ValueError, match="oscillation_window"):
        formation_summary(_straight(15), **KW, oscillation_window=0.0)


def test_a_crashed_uav_never_arrives_and_success_needs_no_collision() -> None:
    steps = 250  # the leader reaches the goal (20 m at 1 m/s) at step 200
    alive = np.ones((steps, 3), dtype=bool)
    alive[50:, 2] = False  # UAV 2 is gone from step 50
    obs = np.full((steps, 3), 4.0)
    obs[49, 2] = 0.1  # it crashed into a building
    s = formation_summary(_straight(steps, alive=alive, min_obs_dist=obs), **KW)
    assert s["target_reached"] is False and s["success"] is False
    ok = formation_summary(_straight(steps), **KW)
    assert ok["target_reached"] is True and ok["success"] is True
    touched = obs.copy()
    touched[:, 2] = 4.0
    touched[60, 1] = 0.5  # a graze below δ_safe = 0.8 m, everyone arrives
    s3 = formation_summary(_straight(steps, min_obs_dist=touched), **KW)
    assert s3["target_reached"] is True and s3["success"] is False and s3["collisions"] == 1


#: the map box of the synthetic flights enlarged by a 1 m lost margin: y within ±6 m
BOX = lost_box_of((-5.0, -5.0, -5.0), (25.0, 5.0, 5.0), 1.0)


def _leaves_after_arriving(steps: int = 250, start: int = 210) -> Trajectory:
    """Every UAV at its slot at the goal from step 200; then UAV 2 drifts off in −y at
    0.5 m per step from step ``start`` (y = −6.5, past the box's −6 m, at ``start`` + 8) and
    is dead from the next step, as the env ends a lost UAV's episode in the step it is lost."""
    base = _straight(steps)
    p, alive = base.p.copy(), base.alive.copy()
    k = np.arange(steps - start)
    p[start:, 2, 1] = -2.0 - 0.5 * (k + 1)
    gone = start + 9  # the first step after the one it is lost in
    p[gone:, 2] = p[gone - 1, 2]  # finished UAVs stay where they ended
    alive[gone:, 2] = False
    e_p = p - (base.leader_p[:, None, :] + D)
    return _straight(steps, p=p, e_p=e_p, alive=alive, lost_box=BOX)


def test_a_uav_that_leaves_the_map_is_lost_and_the_mission_no_success() -> None:
    traj = _leaves_after_arriving()
    flags = traj.lost_flags()
    assert flags is not None
    # lost exactly at the step it is more than 1 m past the map's y = −5 (y = −6.5 < −6)
    assert np.flatnonzero(flags[:, 2]).tolist() == [218]
    assert not flags[:, :2].any()
    s = formation_summary(traj, **KW)
    assert s["lost"] == 1 and s["collisions"] == 0
    assert s["target_reached"] is True and s["success"] is False
    # the same flight without the box: the loss is unknown (None), not 0
    unknown = formation_summary(dataclasses.replace(traj, lost_box=None), **KW)
    assert unknown["lost"] is None and unknown["success"] is True
    assert formation_summary(_straight(lost_box=BOX), **KW)["lost"] == 0


def test_lost_is_the_strict_box_test_on_flying_uavs_counted_once_per_uav() -> None:
    steps = 20
    p = _straight(steps).p.copy()
    alive = np.ones((steps, 3), dtype=bool)
    p[:, 0, 1] = 6.0  # UAV 0 on the box's face all along: not outside it
    p[5:9, 1, 2] = 6.0 + 1e-9  # UAV 1 just above the top for 4 steps (still flying): once
    p[12:, 2, 1] = -30.0  # UAV 2 far outside, but only after it stopped flying
    alive[12:, 2] = False
    s = formation_summary(_straight(steps, p=p, alive=alive, lost_box=BOX), **KW)
    assert s["lost"] == 1
    flags = _straight(steps, p=p, alive=alive, lost_box=BOX).lost_flags()
    assert flags is not None and flags.sum(axis=0).tolist() == [0, 4, 0]


def test_the_lost_box_is_the_map_box_grown_by_the_margin() -> None:
    np.testing.assert_array_equal(
        lost_box_of((0, 0, 0), (150, 60, 20), 20.0), [[-20, -20, -20], [170, 80, 40]]
    )
    with pytest.raises(ValueError, match=r"margin: must be a finite number ≥ 0, got -1"):
        lost_box_of((0, 0, 0), (1, 1, 1), -1.0)
    with pytest.raises(ValueError, match=r"lost_box_of: the bounds must be two finite \(3,\)"):
        lost_box_of((0, 0), (1, 1), 1.0)
    with pytest.raises(ValueError, match=r"lost_box_of: the bounds must be two finite"):
        lost_box_of((0, 0, float("nan")), (1, 1, 1), 1.0)


@pytest.mark.parametrize(
    ("box", "match"),
    [
        (np.zeros((3, 3)), r"trajectory\.lost_box: expected a finite \(2, 3\) array"),
        (np.array([[0, 0, 0], [1, np.inf, 1]]), r"trajectory\.lost_box: expected a finite"),
        (np.array([[0, 5, 0], [1, 1, 1]]), r"lower corner \[0\.0, 5\.0, 0\.0\] above the upper"),
    ],
)
def test_a_bad_lost_box_is_refused(box: np.ndarray, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        _straight(5, lost_box=box)


def test_recovery_time_after_mode_switch() -> None:
    steps = 60
    modes = np.ones((steps, 3), dtype=np.int64)
    modes[10:20, 1] = 2  # UAV 1 in emergency mode; back to formation mode at step 20
    e = np.zeros((steps, 3, 3))
    e[10:27, 1, 0] = 3.0  # its error stays large until step 27 (mean 1 m > 0.5 m) ...
    e[22:24, 1, 0] = 0.0  # ... but for a 2-step blip, shorter than settle_steps = 3
    s = formation_summary(_straight(steps, modes=modes, e_p=e), **KW)
    assert s["mode_switches"] == 2 and s["uav_mode_switches"] == 2
    assert s["recovery_times"] == [pytest.approx(0.7)] and s["unrecovered"] == 0
    assert s["recovery_time"] == pytest.approx(0.7)


def test_unrecovered_switch_is_reported_not_averaged() -> None:
    steps = 30
    modes = np.ones((steps, 3), dtype=np.int64)
    modes[5:10] = 2
    e = np.zeros((steps, 3, 3))
    e[5:, :, 0] = 2.0  # never settles again
    s = formation_summary(_straight(steps, modes=modes, e_p=e), **KW)
    assert s["unrecovered"] == 1 and s["recovery_times"] == []
    assert math.isnan(s["recovery_time"])


def test_trapped_detection() -> None:
    steps = 100
    stuck = _straight(steps)  # leader at 1 m/s for 10 s ...
    leader = stuck.leader_p.copy()
    leader[50:] = leader[50]  # ... but it stops at 4.9 m and stays there (5 s > window)
    p = leader[:, None, :] + D
    v = np.where(np.arange(steps)[:, None, None] < 50, stuck.v, 0.0)
    trapped = _straight(steps, leader_p=leader, p=p, v=v)
    s = formation_summary(trapped, **KW)
    assert s["trapped"] and not s["target_reached"]
    assert s["flight_time"] == pytest.approx(9.9)
    assert not formation_summary(_straight(steps), **KW)["trapped"]  # moving, not arrived
    # a stop shorter than the window is not a trap
    assert not formation_summary(trapped, **{**KW, "trap_window": 6.0})["trapped"]


def test_collision_onsets_and_dead_uavs() -> None:
    steps = 40
    obs = np.full((steps, 3), 4.0)
    obs[5:8, 0] = 0.5  # one contact of three steps
    obs[20, 0] = 0.1  # a second contact
    obs[30:, 2] = -1.0  # UAV 2 is dead from step 30: ignored
    alive = np.ones((steps, 3), bool)
    alive[30:, 2] = False
    p = _straight(steps).p.copy()
    p[12:14, 1] = p[12:14, 2] + [0.0, 0.1, 0.0]  # UAVs 1 and 2 touch for two steps
    s = formation_summary(_straight(steps, min_obs_dist=obs, alive=alive, p=p), **KW)
    assert s["obstacle_collisions"] == 2 and s["uav_collisions"] == 1 and s["collisions"] == 3
    assert s["min_obstacle_distance"] == pytest.approx(0.1)
    assert s["min_uav_distance"] == pytest.approx(0.1)


def test_summary_kwargs_from_the_config_tree() -> None:
    cfg = Config(planner=PlannerConfig(eps_goal=2.5), metrics=MetricsConfig(trap_window=7.0))
    kw = summary_kwargs(cfg)
    assert kw["r_s"] == SafetyConfig().r_s and kw["delta_safe"] == 0.8
    assert kw["goal_tolerance"] == 2.5 and kw["trap_window"] == 7.0
    s = formation_summary(_straight(), **kw)
    assert s["target_reached"]


def test_trajectory_validation() -> None:
    good = _straight(5)
    with pytest.raises(ValueError, match=r"trajectory\.t: must be finite and strictly increasing"):
        _straight(5, t=np.zeros(5))
    with pytest.raises(ValueError, match=r"trajectory.v: expected shape \(5, 3, 3\)"):
        _straight(5, v=np.zeros((5, 2, 3)))
    with pytest.raises(ValueError, match=r"trajectory\.alive"):
        _straight(5, alive=np.ones((5, 3)))
    with pytest.raises(ValueError, match=r"trajectory\.modes"):
        _straight(5, modes=np.ones((5, 3), dtype=float))
    with pytest.raises(ValueError, match=r"trajectory\.e_p: contains NaN"):
        _straight(5, e_p=np.full((5, 3, 3), np.nan))
    with pytest.raises(ValueError, match=r"trajectory\.min_obs_dist: contains NaN"):
        _straight(5, min_obs_dist=np.full((5, 3), np.nan))
    assert good.num_steps == 5 and good.num_uavs == 3


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"goal_tolerance": 0.0}, "goal_tolerance"),
        ({"r_s": -1.0}, "r_s"),
        ({"settle_steps": 0}, "settle_steps"),
        ({"trap_window": float("nan")}, "trap_window"),
    ],
)
def test_summary_rejects_bad_thresholds(change: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        formation_summary(_straight(5), **{**KW, **change})


def test_single_uav_and_single_step() -> None:
    one = _straight(
        30,
        p=_straight(30).p[:, :1],
        v=_straight(30).v[:, :1],
        e_p=np.zeros((30, 1, 3)),
        min_obs_dist=np.full((30, 1), 4.0),
        alive=np.ones((30, 1), bool),
    )
    s = formation_summary(one, **KW)
    assert s["min_uav_distance"] == math.inf and s["uav_collisions"] == 0
    assert s["order_parameter"] == pytest.approx(1.0)
    s = formation_summary(_straight(1, v=np.zeros((1, 3, 3))), **KW)
    assert s["flight_time"] == 0.0 and not s["target_reached"] and not s["trapped"]
    assert math.isnan(s["order_parameter"])  # nobody moves


def test_component_norms_equal_linalg_norm() -> None:
    from uav_env.task.outcome import norm3

    rng = np.random.default_rng(0)
    d = rng.normal(size=(50, 30, 3)) * rng.choice([1e-3, 1.0, 1e3], size=(50, 30, 1))
    d[0, 0] = 0.0
    np.testing.assert_array_equal(
        norm3(d[..., 0], d[..., 1], d[..., 2]), np.linalg.norm(d, axis=-1)
    )
