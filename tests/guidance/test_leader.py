"""Global path, curvature-driven look-ahead and the virtual leader (docs/model.md §4.1–§4.2)."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from uav_env.config import DynamicsConfig, LeaderConfig
from uav_env.control.formation import formation_offsets
from uav_env.guidance.leader import GlobalPath, LeaderBatch, VirtualLeader, lookahead_step

L_PATH = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 10.0, 0.0]])
NO_OBS = (np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=bool))
DT = 0.05


# ---------------------------------------------------------------------------- GlobalPath


def test_l_path_length_and_curvature() -> None:
    path = GlobalPath(L_PATH)
    assert path.length == 20.0
    np.testing.assert_allclose(path.arc_lengths, [0.0, 10.0, 20.0])
    # Menger at the corner: 4·50 / (10 · 10 · 10√2) = √2 / 10
    np.testing.assert_allclose(path.curvature, [0.0, math.sqrt(2) / 10, 0.0])


def test_menger_curvature_of_a_sampled_circle() -> None:
    theta = np.linspace(0.0, np.pi, 40)
    r = 7.0
    path = GlobalPath(np.stack([r * np.cos(theta), r * np.sin(theta), np.zeros(40)], axis=1))
    np.testing.assert_allclose(path.curvature[1:-1], 1.0 / r)


def test_l_path_nearest() -> None:
    path = GlobalPath(L_PATH)
    i, q, s = path.nearest(np.array([3.0, 1.0, 0.0]))
    assert (i, s) == (0, 3.0)
    np.testing.assert_allclose(q, [3.0, 0.0, 0.0])
    i, q, s = path.nearest(np.array([12.0, 5.0, 1.0]))
    assert s == 15.0 and i in (1, 2)
    np.testing.assert_allclose(q, [10.0, 5.0, 0.0])
    i, q, s = path.nearest(np.array([11.0, -1.0, 0.0]))  # outside the corner
    assert (i, s) == (1, 10.0)
    np.testing.assert_allclose(q, [10.0, 0.0, 0.0])
    _, q, s = path.nearest(np.array([-5.0, 0.0, 0.0]))  # before the start
    assert s == 0.0


def test_nearest_within_an_arc_window() -> None:
    # a U: the point (5, 1) is nearest to the first leg, but the window forces the last one
    path = GlobalPath([[0, 0, 0], [10, 0, 0], [10, 2, 0], [0, 2, 0]])
    _, q, s = path.nearest(np.array([5.0, 0.9, 0.0]))
    np.testing.assert_allclose(q, [5, 0, 0])
    _, q, s = path.nearest(np.array([5.0, 0.9, 0.0]), (15.0, 22.0))
    np.testing.assert_allclose(q, [5, 2, 0])
    assert s == 17.0


def test_point_at_interpolates_and_clips() -> None:
    path = GlobalPath(L_PATH)
    np.testing.assert_allclose(path.point_at(15.0), [10, 5, 0])
    np.testing.assert_allclose(path.point_at(2.5), [2.5, 0, 0])
    np.testing.assert_allclose(path.point_at(-1.0), L_PATH[0])
    np.testing.assert_allclose(path.point_at(99.0), L_PATH[-1])
    with pytest.raises(ValueError, match="s: must be finite"):
        path.point_at(float("nan"))


@pytest.mark.parametrize(
    ("points", "match"),
    [
        ([[0, 0, 0]], "K ≥ 2"),
        ([[0, 0], [1, 1]], "K ≥ 2"),
        ([[0, 0, 0], [np.nan, 0, 0]], "NaN"),
        ([[0, 0, 0], [1, 0, 0], [1, 0, 0]], "zero-length segment between vertices 1 and 2"),
    ],
)
def test_global_path_rejects_bad_points(points: list[list[float]], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        GlobalPath(points)


def test_nearest_rejects_bad_query() -> None:
    with pytest.raises(ValueError, match="p: expected a finite"):
        GlobalPath(L_PATH).nearest(np.zeros(2))


# ---------------------------------------------------------------------------- look-ahead


def test_lookahead_step_sigmoid() -> None:
    cfg = LeaderConfig()
    lo, hi = cfg.ds_min, cfg.ds_max
    mid = lookahead_step(cfg.kappa_th, cfg)
    np.testing.assert_allclose(mid, lo + 0.5 * (hi - lo))
    straight = lookahead_step(0.0, cfg)
    np.testing.assert_allclose(straight, lo + (hi - lo) * (1 - 1 / (1 + math.exp(cfg.alpha * 0.2))))
    np.testing.assert_allclose(lookahead_step(1e6, cfg), lo)
    ks = np.linspace(0.0, 2.0, 50)
    steps = [lookahead_step(float(k), cfg) for k in ks]
    assert all(a >= b for a, b in itertools.pairwise(steps))  # sharper → shorter
    assert all(lo <= s <= hi for s in steps)


def test_lookahead_step_rejects_bad_curvature() -> None:
    with pytest.raises(ValueError, match="kappa"):
        lookahead_step(-0.1, LeaderConfig())


# ---------------------------------------------------------------------------- VirtualLeader


def _leader(
    points: np.ndarray,
    goal: np.ndarray,
    cfg: LeaderConfig | None = None,
    dyn: DynamicsConfig | None = None,
) -> VirtualLeader:
    leader = VirtualLeader(GlobalPath(points), goal, cfg or LeaderConfig(), dyn or DynamicsConfig())
    leader.reset(points[0])
    return leader


def test_leader_flies_straight_to_the_goal_and_stops() -> None:
    goal = np.array([50.0, 0.0, 5.0])
    dyn = DynamicsConfig()
    leader = _leader(np.array([[0.0, 0.0, 5.0], goal]), goal, dyn=dyn)
    d = formation_offsets(5)
    xs, speeds, accels = [], [], []
    for _ in range(1600):  # 80 s
        v_before = leader.v
        leader.step(leader.p + d, d, *NO_OBS, DT)  # followers in perfect formation
        xs.append(leader.p[0])
        speeds.append(np.linalg.norm(leader.v))
        accels.append(np.linalg.norm(leader.v - (1 - LeaderConfig().gamma1 * DT) * v_before) / DT)
        np.testing.assert_allclose(leader.p[1:], [0.0, 5.0], atol=1e-12)
    assert max(speeds) <= dyn.v_max + 1e-12
    assert max(accels) <= dyn.u_max + 1e-9
    assert leader.reached_goal(0.1) and speeds[-1] < 0.05
    assert max(xs) < goal[0] + 1.0  # no big overshoot
    assert np.all(np.diff(xs[:400]) > 0.0)  # heads for the goal from the start


def test_leader_local_target_and_nearest_point() -> None:
    cfg = LeaderConfig()
    goal = np.array([50.0, 0.0, 0.0])
    leader = _leader(np.array([[0.0, 0.0, 0.0], goal]), goal, cfg)
    np.testing.assert_allclose(leader.local_target, [lookahead_step(0.0, cfg), 0, 0])
    np.testing.assert_allclose(leader.nearest_point, 0.0)
    leader.reset(np.array([49.5, 1.0, 0.0]))  # less than Δs left: the target is the goal
    np.testing.assert_allclose(leader.local_target, goal)
    np.testing.assert_allclose(leader.nearest_point, [49.5, 0, 0])
    assert leader.arc_position == 49.5


def test_local_target_is_closer_on_a_sharp_turn() -> None:
    # 10 m straight, then a quarter circle of radius 1 m (κ = 1 ≫ κ_th), then straight again
    cfg = LeaderConfig()
    theta = np.linspace(-np.pi / 2, 0.0, 16)[1:]
    arc = np.stack([10.0 + np.cos(theta), 1.0 + np.sin(theta), np.zeros(15)], axis=1)
    tail = np.stack([np.full(10, 11.0), np.linspace(2.0, 11.0, 10), np.zeros(10)], axis=1)
    pts = np.vstack([[[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]], arc[:-1], tail])
    leader = VirtualLeader(GlobalPath(pts), pts[-1], cfg, DynamicsConfig())
    leader.reset(np.array([2.0, 0.0, 0.0]))  # straight part: long step
    np.testing.assert_allclose(leader.local_target, [2.0 + lookahead_step(0.0, cfg), 0, 0])
    leader.reset(arc[7])  # on the turn: about Δs_min ahead
    s_target = leader.path.nearest(leader.local_target)[2]
    kappa = leader.path.curvature[leader.path.nearest(arc[7])[0]]
    assert kappa == pytest.approx(1.0, rel=0.01)
    assert s_target - leader.arc_position == pytest.approx(lookahead_step(float(kappa), cfg))
    assert s_target - leader.arc_position < cfg.ds_min + 0.01


def test_leader_waits_for_lagging_followers() -> None:
    goal = np.array([100.0, 0.0, 0.0])
    path = np.array([[0.0, 0.0, 0.0], goal])
    d = formation_offsets(3)
    free = _leader(path, goal)
    waiting = _leader(path, goal)
    stuck = d + np.zeros(3)  # followers stay at their start slots
    for _ in range(1200):  # 60 s
        free.step(free.p + d, d, *NO_OBS, DT)
        waiting.step(stuck, d, *NO_OBS, DT)
    assert free.p[0] > 90.0
    # k_att·Δs ≈ k_form·x balances a few metres ahead of the stuck formation
    assert 0.5 < waiting.p[0] < 10.0
    assert np.linalg.norm(waiting.v) < 0.01
    f = waiting.last_forces
    np.testing.assert_allclose(f["att"] + f["form"], 0.0, atol=0.02)


def test_k_form_decays_near_the_goal() -> None:
    cfg = LeaderConfig()
    goal = np.array([20.0, 0.0, 0.0])
    leader = _leader(np.array([[0.0, 0.0, 0.0], goal]), goal, cfg)
    leader.reset(np.array([10.0, 0.0, 0.0]))
    np.testing.assert_allclose(leader.k_form(), cfg.k_form0 * math.exp(-cfg.gamma2 / 10.0))
    leader.reset(goal - [cfg.delta_goal * 0.9, 0, 0])
    assert leader.k_form() == 0.0


def test_leader_is_pushed_away_from_an_obstacle() -> None:
    goal = np.array([30.0, 0.0, 0.0])
    leader = _leader(np.array([[0.0, 0.0, 0.0], goal]), goal)
    pts = np.array([[5.0, -1.0, 0.0]])  # just right of the path, ahead
    ys = []
    while leader.p[0] < pts[0, 0]:  # until abreast of the obstacle
        leader.step(
            np.zeros((0, 3)), np.zeros((0, 3)), pts, np.zeros((1, 3)), np.ones(1, dtype=bool), DT
        )
        ys.append(leader.p[1])
    assert max(ys) > 0.1 and min(ys) >= 0.0  # deflected to the left, never toward it


def test_leader_follows_an_l_path_around_the_corner() -> None:
    goal = L_PATH[-1]
    leader = _leader(L_PATH, goal)
    d = formation_offsets(1)
    for _ in range(1200):
        leader.step(leader.p + d, d, *NO_OBS, DT)
        _, q, _ = leader.path.nearest(leader.p)
        assert np.linalg.norm(leader.p - q) < 2.0  # cuts the corner a little, no more
    assert leader.reached_goal(0.2)


@pytest.mark.parametrize(("window", "jumps"), [(3.0, False), (100.0, True)])
def test_search_window_stops_the_target_jumping_across_a_u(window: float, jumps: bool) -> None:
    # The legs of the U are 1 m apart. An obstacle pushes the leader toward the return leg;
    # searched globally the nearest path point jumps to that leg (≈ 25 m of arc further on)
    # and the leader short-cuts back; the arc window keeps it on the outbound leg. The gains
    # are the test's own: a repulsion that deflects the leader without stopping it.
    u_path = np.array([[0, 0, 0], [20, 0, 0], [20, 1, 0], [0, 1, 0]], dtype=float)
    leader = VirtualLeader(
        GlobalPath(u_path),
        u_path[-1],
        LeaderConfig(search_window=window, k_rep=4.0, gamma1=1.2),
        DynamicsConfig(),
    )
    leader.reset(u_path[0])
    pts = np.array([[8.0, -0.3, 0.0]])
    arcs = []
    for _ in range(200):
        leader.step(
            np.zeros((0, 3)), np.zeros((0, 3)), pts, np.zeros((1, 3)), np.ones(1, dtype=bool), DT
        )
        arcs.append(leader.arc_position)
    assert (np.diff(arcs).max() > 10.0) == jumps
    assert (leader.p[0] > 15.0) == (not jumps)


def test_leader_errors() -> None:
    goal = np.array([10.0, 0.0, 0.0])
    leader = VirtualLeader(
        GlobalPath(np.stack([np.zeros(3), goal])), goal, LeaderConfig(), DynamicsConfig()
    )
    with pytest.raises(RuntimeError, match="reset"):
        leader.step(np.zeros((1, 3)), np.zeros((1, 3)), *NO_OBS, DT)
    leader.reset(np.zeros(3))
    with pytest.raises(ValueError, match="offsets"):
        leader.step(np.zeros((2, 3)), np.zeros((1, 3)), *NO_OBS, DT)
    with pytest.raises(ValueError, match="follower_p"):
        leader.step(np.zeros((2, 2)), np.zeros((2, 2)), *NO_OBS, DT)
    with pytest.raises(ValueError, match="obs_points"):
        leader.step(
            np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(3), np.zeros(3), np.zeros(1, bool), DT
        )
    with pytest.raises(ValueError, match="dt"):
        leader.step(np.zeros((1, 3)), np.zeros((1, 3)), *NO_OBS, 0.0)
    with pytest.raises(ValueError, match="p0"):
        leader.reset(np.zeros(2))
    with pytest.raises(ValueError, match="goal"):
        VirtualLeader(leader.path, np.zeros(4), LeaderConfig(), DynamicsConfig())
    cfg = dataclasses.replace(LeaderConfig(), k_att=0.0)
    assert cfg.k_att == 0.0


# ------------------------------------------------ fast paths (env hot loop) = validated paths


def _nearest_reference(
    points: np.ndarray, q: np.ndarray, s_range: tuple[float, float] | None
) -> tuple[int, np.ndarray, float]:
    """GlobalPath.nearest as first written: project on every segment, mask the window."""
    seg = np.diff(points, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg_len)])
    rel = q - points[:-1]
    t = np.clip(np.einsum("ij,ij->i", rel, seg) / seg_len**2, 0.0, 1.0)
    proj = points[:-1] + t[:, None] * seg
    dist = np.linalg.norm(proj - q, axis=1)
    if s_range is not None:
        lo, hi = s_range
        inside = (s[1:] >= lo) & (s[:-1] <= hi)
        if np.any(inside):
            dist = np.where(inside, dist, np.inf)
    i = int(np.argmin(dist))
    return (i if t[i] < 0.5 else i + 1), proj[i], float(s[i] + t[i] * seg_len[i])


def test_windowed_nearest_equals_masking_every_segment() -> None:
    rng = np.random.default_rng(5)
    for trial in range(300):
        k = int(rng.integers(2, 60))
        points = np.cumsum(rng.normal(scale=float(rng.choice([0.3, 3.0])), size=(k, 3)), axis=0)
        path = GlobalPath(points)
        q = points[int(rng.integers(k))] + rng.normal(scale=2.0, size=3)
        c, w = float(rng.uniform(-5.0, path.length + 5.0)), float(rng.uniform(0.0, 8.0))
        windows: list[tuple[float, float] | None] = [
            None, (c - w, c + w), (c + w, c - w), (path.length + 1.0, path.length + 9.0),
            (-9.0, -1.0), (float("nan"), c), (c, float("nan")), (-math.inf, math.inf),
        ]  # fmt: skip
        if trial % 10 == 0:  # window edges exactly on vertices
            j = int(rng.integers(k))
            windows.append((float(path.arc_lengths[j]), float(path.arc_lengths[j])))
        for window in windows:
            i, point, s = path.nearest(q, window)
            ri, rpoint, rs = _nearest_reference(points, q, window)
            assert (i, s) == (ri, rs), window
            np.testing.assert_array_equal(point, rpoint)


def test_lookahead_per_vertex_equals_lookahead_step() -> None:
    from uav_env.guidance.leader import _lookahead_steps

    theta = np.linspace(0.0, 3.0, 30) ** 2
    path = GlobalPath(np.stack([np.cos(theta), np.sin(theta), theta], axis=1))
    cfg = LeaderConfig()
    want = [lookahead_step(float(kappa), cfg) for kappa in path.curvature]
    np.testing.assert_array_equal(_lookahead_steps(path.curvature, cfg), want)


def test_non_finite_obstacle_entries_act_as_masked_ones() -> None:
    goal = np.array([30.0, 0.0, 0.0])
    pts = np.array([[5.0, -1.0, 0.0], [np.nan, 0.0, 0.0], [3.0, 1.0, 0.0]])
    vel = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [np.inf, 0.0, 0.0]])
    with_nan = _leader(np.array([[0.0, 0.0, 0.0], goal]), goal)
    masked = _leader(np.array([[0.0, 0.0, 0.0], goal]), goal)
    d = formation_offsets(2)
    for _ in range(40):
        with_nan.step(with_nan.p + d, d, pts, vel, np.ones(3, dtype=bool), DT)
        masked.step(
            masked.p + d, d, np.nan_to_num(pts), np.nan_to_num(vel),
            np.array([True, False, False]), DT,
        )  # fmt: skip
        np.testing.assert_array_equal(with_nan.p, masked.p)
        np.testing.assert_array_equal(with_nan.v, masked.v)
    assert with_nan.p[1] > 0.0  # the one valid point pushed it (to the left)


def test_windows_projected_at_once_are_each_projected_alone() -> None:
    rng = np.random.default_rng(3)
    path = GlobalPath(np.cumsum(rng.uniform(0.5, 4.0, (40, 3)), axis=0))
    q = rng.uniform(0.0, 60.0, (64, 3))
    lo = rng.uniform(-10.0, path.length, 64)
    hi = lo + rng.uniform(-5.0, 30.0, 64)  # some windows empty or inverted: all segments
    index, point, s = path.project_windows(q, lo, hi)
    for m in range(64):
        i1, p1, s1 = path._project(q[m : m + 1], (lo[m], hi[m]))
        assert index[m] == i1[0]
        np.testing.assert_array_equal(point[m], p1[0])
        assert s[m] == s1[0]
    np.testing.assert_array_equal(path.points_at(s), np.stack([path.point_at(x) for x in s]))


def test_leaders_stepped_at_once_move_as_each_stepped_alone() -> None:
    """B leaders of one LeaderBatch on two paths, with finished followers and sensed
    obstacles: stepped at once (or some of them), each gets the state its own step gives,
    to the bit, over 40 steps."""
    rng = np.random.default_rng(8)
    paths = [GlobalPath(np.cumsum(rng.uniform(0.5, 3.0, (30, 3)), axis=0)) for _ in range(2)]
    cfg, dyn = LeaderConfig(), DynamicsConfig()
    b, n, k = 6, 4, 3
    together = LeaderBatch(b, cfg, dyn)
    alone = []
    for j in range(b):
        path = paths[j % 2]
        together.reset(j, path, path.points[-1], path.points[0] + j * 0.1)
        leader = VirtualLeader(path, path.points[-1], cfg, dyn)
        leader.reset(path.points[0] + j * 0.1)
        alone.append(leader)
    d = np.broadcast_to(formation_offsets(n, "v", 2.0), (b, n, 3))
    for step in range(40):
        lead = together.p.copy()
        fp = lead[:, None, :] + d + rng.normal(0.0, 1.0, (b, n, 3))
        flying = rng.random((b, n)) > 0.3
        flying[0] = False  # a leader with no follower: F_form = 0
        pts = lead[:, None, :] + rng.uniform(-3.0, 3.0, (b, k, 3))
        vel = rng.normal(0.0, 1.0, (b, k, 3))
        mask = rng.random((b, k)) > 0.4
        rows = np.arange(b) if step % 3 else np.array([1, 2, 5])  # every leader, or some
        together.step(rows, fp[rows], d[rows], flying[rows], pts[rows], vel[rows], mask[rows], 0.05)
        for j in rows.tolist():
            f = flying[j]
            alone[j].step(fp[j][f], d[j][f], pts[j], vel[j], mask[j], 0.05, check=False)
        for j, y in enumerate(alone):
            np.testing.assert_array_equal(together.p[j], y.p)
            np.testing.assert_array_equal(together.v[j], y.v)
            np.testing.assert_array_equal(together.target[j], y.local_target)
            assert together.s[j] == y.arc_position
