"""Observation layout, encoding and decoding (docs/model.md §7)."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uav_env.config import Config, DynamicsConfig, SafetyConfig
from uav_env.sim.sensing import lidar_directions
from uav_env.task.observation import (
    NAMES,
    ObservationLayout,
    ObservationScale,
    encode_observations,
    nearest_neighbours,
)

SCALE = ObservationScale()


def _inputs(n: int, k: int = 2, seed: int = 0, spread: float = 3.0) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    p = rng.uniform(-spread, spread, size=(n, 3))
    pts = p[:, None, :] + rng.uniform(-4, 4, size=(n, k, 3))
    return {
        "p": p,
        "v": rng.uniform(-1, 1, size=(n, 3)),
        "e_p": rng.uniform(-1, 1, size=(n, 3)),
        "e_v": rng.uniform(-1, 1, size=(n, 3)),
        "leader_p": np.array([1.0, 2.0, 3.0]),
        "leader_v": np.array([0.5, 0.0, 0.0]),
        "local_target": np.array([4.0, 2.0, 3.0]),
        "path_point": np.array([1.0, 2.5, 3.0]),
        "goal": np.array([100.0, 2.0, 3.0]),
        "obs_points": pts,
        "obs_vel": np.zeros((n, k, 3)),
        "obs_mask": np.ones((n, k), dtype=bool),
        "alive": np.ones(n, dtype=bool),
        "lidar": None,
        "scale": SCALE,
    }


def test_layout_size_and_slices() -> None:
    layout = ObservationLayout(k_neighbours=4, k_obstacles=3, n_lidar=5, k_ranges=6)
    assert layout.size == 8 * 3 + 1 + 10 + 4 * 10 + 3 * 7 + 6 + 5
    assert list(layout.slices) == list(NAMES)
    assert layout.slices["velocity"] == slice(0, 3)
    assert layout.slices["goal_dir"] == slice(21, 24)
    assert layout.slices["goal_dist"] == slice(24, 25)
    assert layout.slices["anchor"] == slice(25, 35)
    assert layout.slices["neighbours"] == slice(35, 75)
    assert layout.slices["obstacle_ranges"] == slice(96, 102)
    assert layout.slices["lidar"] == slice(layout.size - 5, layout.size)
    assert layout.low.dtype == np.float32 and layout.high.dtype == np.float32
    assert np.all(np.isfinite(layout.low)) and np.all(layout.low < layout.high)


@pytest.mark.parametrize("n", [1, 3, 5, 9])
def test_observation_size_is_the_same_for_every_n(n: int) -> None:
    layout = ObservationLayout(4, 2, 0)
    obs = encode_observations(layout, **_inputs(n))
    assert obs.shape == (n, layout.size) and obs.dtype == np.float32
    space = gymnasium.spaces.Box(layout.low, layout.high, dtype=np.float32)
    assert all(space.contains(o) for o in obs)


def test_decode_round_trip() -> None:
    layout = ObservationLayout(3, 2, 4, k_ranges=3)
    flat = np.arange(2 * layout.size, dtype=np.float32).reshape(2, layout.size)
    parts = layout.decode(flat)
    rebuilt = np.concatenate([parts[n].reshape(2, -1) for n in NAMES], axis=1)
    np.testing.assert_array_equal(parts["anchor_mask"], parts["anchor"][..., 9])
    assert parts["goal_dist"].shape == (2,) and parts["obstacle_ranges"].shape == (2, 3)
    np.testing.assert_array_equal(rebuilt, flat)
    assert parts["neighbours"].shape == (2, 3, 10)
    assert parts["obstacles"].shape == (2, 2, 7)
    np.testing.assert_array_equal(parts["neighbour_mask"], parts["neighbours"][..., 9])
    np.testing.assert_array_equal(parts["obstacle_vel"], parts["obstacles"][..., 3:6])
    single = layout.decode(flat[0])
    np.testing.assert_array_equal(single["lidar"], flat[0, -4:])
    with pytest.raises(ValueError, match=r"obs: expected shape \(\.\.\., "):
        layout.decode(np.zeros(layout.size + 1))


def test_encoded_values_by_hand() -> None:
    layout = ObservationLayout(1, 1, 0)
    inp = _inputs(2, k=1)
    inp["p"] = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0]])
    inp["v"] = np.array([[0.7, 0.0, 0.0], [0.0, 0.7, 0.0]])
    inp["e_p"] = np.array([[1.0, 0.0, 0.0], [0.0, -2.0, 0.0]])
    inp["obs_points"] = np.array([[[0.0, 0.0, 2.0]], [[30.0, 0.0, 0.0]]])  # 2nd beyond r_u
    inp["obs_vel"] = np.array([[[0.35, 0.0, 0.0]], [[1.0, 0.0, 0.0]]])
    d = layout.decode(encode_observations(layout, **inp))
    np.testing.assert_allclose(d["velocity"][0], [0.2, 0, 0], rtol=1e-6)
    np.testing.assert_allclose(d["e_p"][1], [0, -0.2, 0], rtol=1e-6)
    np.testing.assert_allclose(d["leader_rel_pos"][0], [0.1, 0.2, 0.3], rtol=1e-6)
    np.testing.assert_allclose(d["leader_rel_vel"][0], [-0.2 / 7, 0, 0], rtol=1e-5)
    np.testing.assert_allclose(d["local_target_rel"][1], [0.1, -0.2, 0.3], rtol=1e-6)
    np.testing.assert_allclose(d["path_point_rel"][0], [0.1, 0.25, 0.3], rtol=1e-6)
    # UAV 0 sees UAV 1 at (3, 4, 0), 5 m < 10 m
    np.testing.assert_allclose(
        d["neighbours"][0, 0], [0.3, 0.4, 0, -0.1, 0.1, 0, 0, -0.2, 0, 1], rtol=1e-6, atol=1e-7
    )
    np.testing.assert_allclose(d["obstacles"][0, 0], [0, 0, 0.4, 0.1, 0, 0, 1], rtol=1e-6)
    np.testing.assert_array_equal(d["obstacles"][1, 0], 0.0)  # beyond r_u: not perceived
    # goal (100, 2, 3): from UAV 1 at (3, 4, 0) the vector (97, -2, 3)
    to_goal = np.array([97.0, -2.0, 3.0])
    np.testing.assert_allclose(d["goal_dir"][1], to_goal / np.linalg.norm(to_goal), rtol=1e-6)
    np.testing.assert_allclose(d["goal_dist"][1], np.linalg.norm(to_goal) / 250.0, rtol=1e-6)
    # the anchor is UAV 0: UAV 1 sees it 5 m away; UAV 0 does not see itself
    np.testing.assert_allclose(
        d["anchor"][1], [-0.3, -0.4, 0, 0.1, -0.1, 0, 0.1, 0, 0, 1], rtol=1e-6, atol=1e-7
    )
    np.testing.assert_array_equal(d["anchor"][0], 0.0)


def test_decode_in_si_units_inverts_the_scaling() -> None:
    layout = ObservationLayout(2, 2, 0, k_ranges=3)
    inp = _inputs(3, k=3, seed=4, spread=1.0)
    inp["obs_points"] = inp["p"][:, None, :] + np.array([[1.0, 0, 0], [0, 2.0, 0], [0, 0, 9.0]])
    si = layout.decode(encode_observations(layout, **inp), scale=SCALE)
    np.testing.assert_allclose(si["velocity"], inp["v"], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(si["e_p"], inp["e_p"], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(
        si["leader_rel_pos"], inp["leader_p"] - inp["p"], rtol=1e-5, atol=1e-6
    )
    np.testing.assert_allclose(
        si["goal_dist"], np.linalg.norm(inp["goal"] - inp["p"], axis=1), rtol=1e-5
    )
    # ranges: 1 m and 2 m sensed, the 9 m one is beyond r_u (reads r_u, i.e. none)
    np.testing.assert_allclose(si["obstacle_ranges"], [[1.0, 2.0, 5.0]] * 3, rtol=1e-5)
    np.testing.assert_allclose(si["obstacle_rel_pos"][:, 1], [[0, 2.0, 0]] * 3, atol=1e-6)
    np.testing.assert_array_equal(si["obstacle_mask"], [[1, 1]] * 3)
    nb = si["neighbour_rel_pos"][0, 0]
    assert np.linalg.norm(nb) == pytest.approx(
        np.sort(np.linalg.norm(inp["p"][1:] - inp["p"][0], axis=1))[0], rel=1e-5
    )


def test_anchor_is_masked_when_dead_or_out_of_range() -> None:
    layout = ObservationLayout(0, 0, 0)
    inp = _inputs(3, k=0)
    inp.update(
        p=np.array([[0.0, 0, 0], [4.0, 0, 0], [30.0, 0, 0]]),
        obs_points=np.zeros((3, 0, 3)),
        obs_vel=np.zeros((3, 0, 3)),
        obs_mask=np.zeros((3, 0), bool),
    )
    mask = layout.decode(encode_observations(layout, **inp))["anchor_mask"]
    np.testing.assert_array_equal(mask, [0, 1, 0])  # itself, 4 m, 30 m > r_comm
    inp["alive"] = np.array([False, True, True])
    mask = layout.decode(encode_observations(layout, **inp))["anchor_mask"]
    np.testing.assert_array_equal(mask, [0, 0, 0])


def test_neighbours_exclude_far_and_dead_uavs_and_pad() -> None:
    p = np.array([[0, 0, 0], [1, 0, 0], [3, 0, 0], [20, 0, 0], [2, 0, 0]], dtype=float)
    alive = np.array([True, True, True, True, False])
    idx, valid = nearest_neighbours(p, alive, 5, 10.0)
    assert idx[0, :2].tolist() == [1, 2] and valid[0].tolist() == [True, True, False, False, False]
    assert not valid[3].any()  # 17 m from everyone
    layout = ObservationLayout(5, 0, 0)
    inp = _inputs(5, k=0)
    inp.update(
        p=p,
        alive=alive,
        obs_points=np.zeros((5, 0, 3)),
        obs_vel=np.zeros((5, 0, 3)),
        obs_mask=np.zeros((5, 0), bool),
    )
    nb = layout.decode(encode_observations(layout, **inp))["neighbours"]
    np.testing.assert_array_equal(nb[0, :, 9], [1, 1, 0, 0, 0])
    np.testing.assert_array_equal(nb[0, 2:], 0.0)  # padded slots are all zero
    np.testing.assert_allclose(nb[0, 0, 0], 0.1)  # nearest first
    np.testing.assert_array_equal(nb[3], 0.0)


def test_obstacles_sorted_masked_and_truncated() -> None:
    layout = ObservationLayout(0, 2, 0)
    inp = _inputs(1, k=4)
    inp["p"] = np.zeros((1, 3))
    inp["obs_points"] = np.array([[[4.0, 0, 0], [np.nan] * 3, [1.0, 0, 0], [2.0, 0, 0]]])
    inp["obs_mask"] = np.array([[True, False, True, True]])
    inp["obs_vel"] = np.array([[[1.0, 0, 0], [np.nan] * 3, [2.0, 0, 0], [3.0, 0, 0]]])
    ob = layout.decode(encode_observations(layout, **inp))["obstacles"][0]
    np.testing.assert_allclose(ob[:, 0], [0.2, 0.4], rtol=1e-6)  # the two nearest
    np.testing.assert_allclose(ob[:, 3], [2.0 / 3.5, 3.0 / 3.5], rtol=1e-6)
    np.testing.assert_array_equal(ob[:, 6], [1, 1])
    inp["obs_mask"] = np.zeros((1, 4), bool)
    nothing = layout.decode(encode_observations(layout, **inp))["obstacles"]
    np.testing.assert_array_equal(nothing, 0.0)  # nothing perceived


finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 6),
    k=st.integers(0, 5),
    seed=st.integers(0, 2**31 - 1),
    big=finite,
    mask_p=st.floats(0.0, 1.0),
)
def test_observations_always_within_bounds(
    n: int, k: int, seed: int, big: float, mask_p: float
) -> None:
    rng = np.random.default_rng(seed)
    layout = ObservationLayout(3, 3, 4, k_ranges=4)

    def arr(*shape: int) -> np.ndarray:
        scale = rng.choice([1.0, 100.0, abs(big) + 1.0])
        return rng.normal(size=shape) * scale

    obs_points = arr(n, k, 3)
    obs_mask = rng.uniform(size=(n, k)) < mask_p
    obs_points[~obs_mask] = np.nan
    obs = encode_observations(
        layout,
        arr(n, 3),
        arr(n, 3),
        arr(n, 3),
        arr(n, 3),
        arr(3),
        arr(3),
        arr(n, 3),
        arr(3),
        arr(3),
        obs_points,
        arr(n, k, 3),
        obs_mask,
        rng.uniform(size=n) < 0.8,
        rng.uniform(-2.0, 3.0, size=(n, 4)),
        SCALE,
    )
    assert obs.dtype == np.float32 and obs.shape == (n, layout.size)
    assert np.all(np.isfinite(obs))
    assert np.all(obs >= layout.low) and np.all(obs <= layout.high)


def test_layout_pickles_and_compares() -> None:
    import pickle

    layout = ObservationLayout(2, 3, 1)
    clone = pickle.loads(pickle.dumps(layout))
    assert clone == layout and clone.size == layout.size and clone.slices == layout.slices
    assert hash(clone) == hash(layout)
    assert ObservationLayout(2, 3, 0) != layout


def test_scale_from_config() -> None:
    s = ObservationScale.from_config(
        Config(dynamics=DynamicsConfig(v_max=2.0), safety=SafetyConfig(r_u=6.0))
    )
    assert (s.velocity, s.sensing_radius, s.obstacle_speed) == (2.0, 6.0, 2.0)
    assert (s.comm_range, s.goal, s.position) == (10.0, 250.0, 10.0)
    with pytest.raises(ValueError, match=r"ObservationScale\.goal: must be a finite number > 0"):
        ObservationScale(goal=0.0)


def test_lidar_directions() -> None:
    d = lidar_directions(200)
    assert d.shape == (200, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    np.testing.assert_allclose(d.mean(axis=0), 0.0, atol=0.02)  # evenly spread
    assert lidar_directions(0).shape == (0, 3)
    with pytest.raises(ValueError, match="n: expected an integer"):
        lidar_directions(-1)


def test_lidar_values_copied_and_clipped() -> None:
    layout = ObservationLayout(0, 0, 3)
    inp = _inputs(2, k=0)
    inp.update(
        obs_points=np.zeros((2, 0, 3)),
        obs_vel=np.zeros((2, 0, 3)),
        obs_mask=np.zeros((2, 0), bool),
        lidar=np.array([[0.5, 1.5, -1.0], [0, 1, 0.25]]),
    )
    li = layout.decode(encode_observations(layout, **inp))["lidar"]
    np.testing.assert_allclose(li, [[0.5, 1.0, 0.0], [0.0, 1.0, 0.25]])


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"v": np.zeros((2, 3))}, "v: expected shape"),
        ({"leader_p": np.zeros(2)}, "leader_p"),
        ({"e_p": np.full((3, 3), np.nan)}, "e_p: contains NaN"),
        ({"alive": np.ones(3)}, "alive"),
        ({"obs_points": np.zeros((3, 2, 2))}, "obs_points"),
        ({"obs_vel": np.zeros((3, 1, 3))}, "obs_vel"),
        ({"obs_mask": np.ones((3, 2))}, "obs_mask"),
        ({"goal": np.zeros(2)}, "goal: expected a finite"),
        ({"lidar": np.zeros((3, 2))}, "lidar: given but"),
    ],
)
def test_encode_rejects_bad_input(change: dict[str, Any], match: str) -> None:
    inp = _inputs(3)
    inp.update(change)
    with pytest.raises(ValueError, match=match):
        encode_observations(ObservationLayout(2, 2, 0), **inp)


def test_encode_requires_lidar_when_layout_has_rays() -> None:
    with pytest.raises(ValueError, match="lidar: layout has n_lidar=2"):
        encode_observations(ObservationLayout(2, 2, 2), **_inputs(3))
    inp = _inputs(3)
    inp["lidar"] = np.zeros((3, 3))
    with pytest.raises(ValueError, match=r"lidar: expected shape \(3, 2\)"):
        encode_observations(ObservationLayout(2, 2, 2), **inp)


@pytest.mark.parametrize("bad", [-1, 1.5, True])
def test_layout_rejects_bad_counts(bad: Any) -> None:
    with pytest.raises(ValueError, match="k_neighbours"):
        ObservationLayout(bad, 2, 0)


# ------------------------------------------------ fast path (env hot loop) = validated path


@pytest.mark.parametrize("n", [1, 2, 5, 9, 20])
def test_unchecked_encoding_equals_the_validated_one(n: int) -> None:
    rng = np.random.default_rng(n)
    for trial in range(40):
        layout = ObservationLayout(
            int(rng.integers(0, 6)), int(rng.integers(0, 5)), trial % 3, int(rng.integers(0, 6))
        )
        k = int(rng.integers(0, 6))
        args = _inputs(n, k, seed=trial, spread=float(rng.choice([1.0, 5.0, 30.0])))
        args["alive"] = rng.uniform(size=n) < 0.8
        args["obs_mask"] = rng.uniform(size=(n, k)) < 0.6
        args["obs_vel"] = rng.normal(size=(n, k, 3))
        args["lidar"] = rng.uniform(-0.5, 1.5, size=(n, layout.n_lidar)) if layout.n_lidar else None
        if trial % 2:
            args["local_target"] = rng.normal(size=(n, 3))
        want = encode_observations(layout, **args)
        # unchecked input comes nearest first, valid within r_u before the rest (the world's
        # order): sort it so
        rel = args["obs_points"] - args["p"][:, None, :]
        dist = np.linalg.norm(rel, axis=2)
        key = np.where(args["obs_mask"] & (dist <= SCALE.sensing_radius), dist, np.inf)
        order = key.argsort(axis=1, kind="stable")
        rows = np.arange(n)[:, None]
        srt = {
            **args,
            "obs_points": args["obs_points"][rows, order],
            "obs_vel": args["obs_vel"][rows, order],
            "obs_mask": np.isfinite(key[rows, order]),
        }
        got = encode_observations(layout, **srt, off_diagonal=~np.eye(n, dtype=bool), check=False)
        assert got.dtype == np.float32
        np.testing.assert_array_equal(got, want)
        # the validated encoder drops non-finite obstacle entries; the same points masked
        # (and replaced by finite values) give the same observations
        if k:
            bad = rng.uniform(size=(n, k)) < 0.3
            nan_args = {**args, "obs_points": np.where(bad[..., None], np.nan, args["obs_points"])}
            clean_args = {**args, "obs_mask": args["obs_mask"] & ~bad}
            np.testing.assert_array_equal(
                encode_observations(layout, **nan_args), encode_observations(layout, **clean_args)
            )


@pytest.mark.parametrize("n", [1, 3, 9])
def test_teams_encoded_at_once_are_each_team_encoded_alone(n: int) -> None:
    """B teams in one call (a leading team axis, unchecked) give each team's own encoding,
    to the bit: the batched vector env's observations are the parallel env's."""
    rng = np.random.default_rng(40 + n)
    layout, k, b = ObservationLayout(4, 4, 2, 6), 5, 4
    teams = []
    for t in range(b):
        args = _inputs(n, k, seed=100 + t, spread=5.0)
        args["alive"] = rng.uniform(size=n) < 0.8
        args["obs_mask"] = np.sort(rng.uniform(size=(n, k)) < 0.6, axis=1)[:, ::-1]
        args["obs_vel"] = rng.normal(size=(n, k, 3))
        args["lidar"] = rng.uniform(0.0, 1.0, size=(n, layout.n_lidar))
        args["local_target"] = rng.normal(size=3)
        teams.append(args)
    alone = [
        encode_observations(layout, **a, off_diagonal=~np.eye(n, dtype=bool), check=False)
        for a in teams
    ]
    per_team = ("leader_p", "leader_v", "local_target", "path_point", "goal")
    stacked = {
        key: np.stack([np.broadcast_to(a[key], (1, 3) if key in per_team else np.shape(a[key]))
                       for a in teams])
        for key in teams[0] if key != "scale"
    }  # fmt: skip
    together = encode_observations(
        layout, **stacked, scale=teams[0]["scale"], off_diagonal=~np.eye(n, dtype=bool),
        check=False,
    )  # fmt: skip
    assert together.shape == (b, n, layout.size)
    for t in range(b):
        np.testing.assert_array_equal(together[t], alone[t])


def test_followers_see_u1_in_the_anchor_slot_not_among_neighbours() -> None:
    layout = ObservationLayout(3, 0, 0)
    inp = _inputs(3, k=0)
    inp.update(
        p=np.array([[0.0, 0, 0], [1.0, 0, 0], [3.0, 0, 0]]),
        obs_points=np.zeros((3, 0, 3)),
        obs_vel=np.zeros((3, 0, 3)),
        obs_mask=np.zeros((3, 0), bool),
    )
    d = layout.decode(encode_observations(layout, **inp), scale=SCALE)
    # U1 (row 0) has both others as neighbours, nearest first
    np.testing.assert_array_equal(d["neighbour_mask"][0], [1, 1, 0])
    np.testing.assert_allclose(d["neighbour_rel_pos"][0, :2, 0], [1.0, 3.0], rtol=1e-6)
    # U2 (row 1): U1 is its anchor, 1 m behind; its only neighbour is U3, 2 m ahead
    np.testing.assert_allclose(d["anchor_rel_pos"][1], [-1.0, 0, 0], rtol=1e-6)
    np.testing.assert_array_equal(d["neighbour_mask"][1], [1, 0, 0])
    np.testing.assert_allclose(d["neighbour_rel_pos"][1, 0], [2.0, 0, 0], rtol=1e-6)
