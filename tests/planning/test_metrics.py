"""Path metrics against hand-computed values."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from uav_env.planning.base import PlanResult
from uav_env.planning.metrics import (
    PathMetrics,
    check_path,
    dedupe,
    ellipse_share,
    max_turning_angle_deg,
    mean_curvature,
    menger_curvatures,
    path_length,
    path_metrics,
    resample_path,
    turning_angles_deg,
)
from uav_env.scenario.scene import Box, Formation, Scene
from uav_env.sim.world import World

L_PATH = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [3.0, 4.0, 0.0]])


def test_length_of_l_path() -> None:
    assert path_length(L_PATH) == pytest.approx(7.0)
    assert path_length(np.zeros((1, 3))) == 0.0
    assert path_length(np.zeros((0, 3))) == 0.0


def test_menger_curvature_right_angle() -> None:
    # triangle 3-4-5: area 6, curvature 4·6/(3·4·5) = 0.4 (circumradius 2.5)
    k = menger_curvatures(L_PATH)
    assert k == pytest.approx([0.4])
    assert mean_curvature(L_PATH) == pytest.approx(0.4)


def test_menger_curvature_points_on_a_circle() -> None:
    r = 5.0
    ang = np.radians([0.0, 30.0, 75.0, 140.0])
    pts = np.stack([r * np.cos(ang), r * np.sin(ang), np.full(4, 2.0)], axis=1)
    assert menger_curvatures(pts) == pytest.approx([1 / r, 1 / r])


def test_collinear_is_zero_and_duplicates_dropped() -> None:
    p = np.array([[0, 0, 0], [1, 1, 1], [1, 1, 1], [2, 2, 2], [5, 5, 5.0]])
    assert len(dedupe(p)) == 4
    assert menger_curvatures(p) == pytest.approx([0.0, 0.0])
    assert max_turning_angle_deg(p) == pytest.approx(0.0, abs=1e-6)


def test_reversal_is_180_degrees_and_diameter_curvature() -> None:
    p = np.array([[0, 0, 0], [2, 0, 0], [0, 0, 0.0]])
    assert turning_angles_deg(p) == pytest.approx([180.0])
    assert menger_curvatures(p) == pytest.approx([1.0])  # 2 / |ab| = 2 / 2


def test_turning_angles() -> None:
    p = np.array([[0, 0, 0], [1, 0, 0], [2, 1, 0], [2, 2, 0.0]])
    assert turning_angles_deg(p) == pytest.approx([45.0, 45.0])
    assert max_turning_angle_deg(L_PATH) == pytest.approx(90.0)
    assert max_turning_angle_deg(L_PATH[:2]) == 0.0


def test_resample_keeps_endpoints_and_spacing() -> None:
    r = resample_path(L_PATH, 1.0)
    assert len(r) == 8  # s = 0..7
    np.testing.assert_allclose(r[0], L_PATH[0])
    np.testing.assert_allclose(r[-1], L_PATH[-1])
    np.testing.assert_allclose(r[3], [3.0, 0.0, 0.0])
    np.testing.assert_allclose(np.linalg.norm(np.diff(r, axis=0), axis=1), 1.0)
    r2 = resample_path(L_PATH, 2.0)  # s = 0, 2, 4, 6, 7: short last gap
    np.testing.assert_allclose(r2[:, :2], [[0, 0], [2, 0], [3, 1], [3, 3], [3, 4]])
    assert resample_path(L_PATH, 1.0 - 1e-12).shape == (8, 3)


def test_resample_degenerate_and_errors() -> None:
    assert resample_path(np.ones((3, 3)), 1.0).shape == (1, 3)
    with pytest.raises(ValueError, match="spacing"):
        resample_path(L_PATH, 0.0)
    with pytest.raises(ValueError, match="empty"):
        resample_path(np.zeros((0, 3)), 1.0)
    with pytest.raises(ValueError, match=r"shape \(K, 3\)"):
        resample_path(np.zeros((3, 2)), 1.0)
    bad = L_PATH.copy()
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match="waypoint 1"):
        path_length(bad)


def test_path_metrics_bare_path_and_result() -> None:
    m = path_metrics(L_PATH, spacing=1.0)
    assert isinstance(m, PathMetrics)
    assert (m.length, m.waypoints, m.nodes) == (pytest.approx(7.0), 3, 3)
    assert m.mean_curvature == pytest.approx(0.4)
    assert m.max_turn_deg == pytest.approx(90.0)
    # resampled: corner vertex at (3,0,0) with 1 m legs → 90°; interior collinear → 0
    # the corner triangle has legs 1, 1, chord √2 → κ = 2·1/(1·1·√2) = √2; mean over 6
    assert m.max_turn_deg_resampled == pytest.approx(90.0)
    assert m.mean_curvature_resampled == pytest.approx(math.sqrt(2) / 6)
    res = PlanResult("x", True, L_PATH, 7.0, 10, 42, 0.1, 0.2)
    assert path_metrics(res).nodes == 42
    unsolved = PlanResult("x", False, np.zeros((0, 3)), math.inf, 10, 5, math.nan, 0.2)
    mu = path_metrics(unsolved)
    assert math.isnan(mu.length) and mu.nodes == 5 and mu.waypoints == 0
    with pytest.raises(ValueError, match="spacing"):
        path_metrics(L_PATH, spacing=-1.0)


@pytest.fixture(scope="module")
def wall_world() -> Iterator[World]:
    scene = Scene(
        name="wall",
        bounds_min=(0.0, 0.0, 0.0),
        bounds_max=(20.0, 10.0, 6.0),
        start=(2.0, 5.0, 3.0),
        goal=(18.0, 5.0, 3.0),
        formation=Formation(positions=((2.0, 5.0, 3.0),), offsets=((0.0, 0.0, 0.0),)),
        static=(Box(center=(10.0, 3.0, 3.0), size=(1.0, 6.0, 6.0)),),
    )
    w = World(scene)
    yield w
    w.close()


def test_check_path_against_world(wall_world: World) -> None:
    through = np.array([[2.0, 5.0, 3.0], [18.0, 5.0, 3.0]])  # wall spans y 0..6
    around = np.array([[2.0, 5.0, 3.0], [9.0, 8.0, 3.0], [11.0, 8.0, 3.0], [18.0, 5.0, 3.0]])
    assert not check_path(wall_world, through, 0.8)
    assert check_path(wall_world, around, 0.8)
    assert not check_path(wall_world, around, 2.5)  # y = 8 is only 2 m from the wall's end
    assert check_path(wall_world, around[:1], 0.8)
    assert not check_path(wall_world, np.array([[2.0, 5.0, 30.0]]), 0.8)  # out of bounds
    assert not check_path(wall_world, np.zeros((0, 3)), 0.8)
    with pytest.raises(ValueError, match="margin"):
        check_path(wall_world, around, -1.0)


def test_ellipse_share_against_the_spheroid_volume() -> None:
    # foci (±3, 0, 0), c_best = 10: a prolate spheroid with a = 5, b = 4, volume 4/3 π a b²
    # = 335.1 m³, wholly inside the 12 × 10 × 10 m box (1200 m³): share 0.2793
    lo, hi = np.array([-6.0, -5.0, -5.0]), np.array([6.0, 5.0, 5.0])
    start, goal = np.array([-3.0, 0.0, 0.0]), np.array([3.0, 0.0, 0.0])
    share = ellipse_share(lo, hi, start, goal, 10.0, samples=200_000)
    assert share == pytest.approx(4.0 / 3.0 * np.pi * 5 * 16 / 1200.0, abs=0.005)
    assert ellipse_share(lo, hi, start, goal, 10.0) == ellipse_share(lo, hi, start, goal, 10.0)
    assert ellipse_share(lo, hi, start, goal, 6.0) == 0.0  # c_best = c_min: a segment
    assert ellipse_share(lo, hi, start, goal, 100.0) == 1.0
    assert ellipse_share(lo, hi, start, goal, np.inf) == 1.0
    with pytest.raises(ValueError, match=r"samples must be ≥ 1, got 0"):
        ellipse_share(lo, hi, start, goal, 10.0, samples=0)
    with pytest.raises(ValueError, match=r"c_best is NaN"):
        ellipse_share(lo, hi, start, goal, np.nan)
