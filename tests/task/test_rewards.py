"""Per-agent reward terms."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from uav_env.config import RewardConfig, SafetyConfig
from uav_env.task.rewards import TERMS, reward_terms, total_reward

CFG = RewardConfig()
SAFETY = SafetyConfig()  # r_u 5, δ_safe 0.8


def _args(**change: Any) -> dict[str, Any]:
    args: dict[str, Any] = {
        "e_p_norm": np.array([0.0, 2.0, 1.0]),
        "progress": 0.1,
        "min_obs_dist": np.array([np.inf, 2.9, 0.5]),
        "collided": np.array([False, False, True]),
        "u": np.array([[0.0, 0.0, 0.0], [6.0, 0.0, 0.0], [3.0, 0.0, 0.0]]),
        "reached_goal": False,
        "cfg": CFG,
        "safety": SAFETY,
        "u_max": 6.0,
    }
    args.update(change)
    return args


def test_terms_by_hand() -> None:
    t = reward_terms(**_args())
    assert tuple(t) == TERMS
    np.testing.assert_allclose(t["formation"], [0.0, -0.2, -0.1])
    np.testing.assert_allclose(t["progress"], [0.1, 0.1, 0.1])
    # ramp (5 − d)/(5 − 0.8): 0 outside r_u, 0.5 at 2.9 m, 1 below δ_safe
    np.testing.assert_allclose(t["proximity"], [0.0, -0.25, -0.5])
    np.testing.assert_allclose(t["collision"], [0.0, 0.0, -10.0])
    np.testing.assert_allclose(t["control"], [0.0, -0.01, -0.0025])
    np.testing.assert_allclose(t["goal"], 0.0)
    np.testing.assert_allclose(total_reward(t), sum(t.values()))


def test_term_signs_on_random_input() -> None:
    rng = np.random.default_rng(0)
    n = 50
    t = reward_terms(
        **_args(
            e_p_norm=rng.uniform(0, 10, n),
            progress=float(rng.uniform(0, 1)),
            min_obs_dist=rng.uniform(-1, 8, n),
            collided=rng.uniform(size=n) < 0.3,
            u=rng.normal(size=(n, 3)) * 5,
            reached_goal=True,
        )
    )
    for name in ("formation", "proximity", "collision", "control"):
        assert np.all(t[name] <= 0.0), name
    assert np.all(t["progress"] >= 0.0) and np.all(t["goal"] == CFG.w_goal)
    assert np.all(t["proximity"] >= -CFG.w_proximity)


def test_leader_moving_back_is_penalised() -> None:
    assert np.all(reward_terms(**_args(progress=-0.2))["progress"] < 0.0)


def test_total_reward_rejects_bad_terms() -> None:
    with pytest.raises(ValueError, match="empty"):
        total_reward({})
    with pytest.raises(ValueError, match=r"terms\['b'\]"):
        total_reward({"a": np.zeros(3), "b": np.zeros(2)})


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"e_p_norm": np.array([-1.0, 0, 0])}, "e_p_norm"),
        ({"e_p_norm": np.zeros((3, 1))}, "e_p_norm"),
        ({"min_obs_dist": np.array([np.nan, 1, 1])}, "min_obs_dist: contains NaN"),
        ({"min_obs_dist": np.ones(2)}, "min_obs_dist: expected shape"),
        ({"collided": np.zeros(3)}, "collided"),
        ({"u": np.zeros((3, 2))}, "u: expected"),
        ({"progress": float("inf")}, "progress"),
        ({"u_max": 0.0}, "u_max"),
        ({"safety": SafetyConfig(r_u=0.5, delta_safe=0.8)}, "safety.r_u"),
    ],
)
def test_reward_terms_reject_bad_input(change: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        reward_terms(**_args(**change))


def test_unchecked_calls_equal_the_validated_ones() -> None:
    rng = np.random.default_rng(0)
    for n in (1, 3, 20):
        args = _args(
            e_p_norm=rng.uniform(0.0, 5.0, n),
            progress=float(rng.normal()),
            min_obs_dist=np.where(rng.uniform(size=n) < 0.3, np.inf, rng.uniform(-1, 6, n)),
            collided=rng.uniform(size=n) < 0.3,
            u=rng.normal(scale=4.0, size=(n, 3)),
            reached_goal=bool(rng.uniform() < 0.5),
        )
        want = reward_terms(**args)
        got = reward_terms(**args, check=False)
        assert list(got) == list(want) == list(TERMS)
        for name in TERMS:
            np.testing.assert_array_equal(got[name], want[name])
        np.testing.assert_array_equal(total_reward(got, check=False), total_reward(want))
        np.testing.assert_array_equal(total_reward(want), np.sum(list(want.values()), axis=0))


def test_teams_at_once_are_each_team_alone_and_a_checked_batch_is_refused() -> None:
    rng = np.random.default_rng(2)
    e, d = rng.uniform(0, 3, (4, 5)), rng.uniform(-0.5, 6, (4, 5))
    c, u = rng.random((4, 5)) > 0.7, rng.normal(0, 3, (4, 5, 3))
    prog, goal = rng.normal(0, 0.2, 4), np.array([True, False, False, True])
    cfg, safety = RewardConfig(), SafetyConfig()
    together = reward_terms(e, prog, d, c, u, goal, cfg, safety, 6.0, check=False)
    for b in range(4):
        alone = reward_terms(
            e[b], float(prog[b]), d[b], c[b], u[b], bool(goal[b]), cfg, safety, 6.0
        )
        for name, value in alone.items():
            np.testing.assert_array_equal(together[name][b], value, err_msg=name)
    with pytest.raises(ValueError, match="a checked call takes one team"):
        reward_terms(e, prog, d, c, u, goal, cfg, safety, 6.0)
