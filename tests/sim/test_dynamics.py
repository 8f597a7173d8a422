"""Damped double integrator and norm saturation (docs/model.md §1.1)."""

from __future__ import annotations

import numpy as np
import pytest

from uav_env.config import DynamicsConfig
from uav_env.sim.dynamics import integrate, saturate_norm, step_double_integrator


def test_saturate_norm_scales_long_rows_and_keeps_direction() -> None:
    x = np.array([[3.0, 4.0, 0.0], [0.3, 0.4, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, -10.0]])
    out = saturate_norm(x, 2.5)
    np.testing.assert_allclose(out[0], [1.5, 2.0, 0.0])
    np.testing.assert_allclose(out[1], x[1])  # shorter than the limit: unchanged
    np.testing.assert_array_equal(out[2], 0.0)  # zero stays zero (no NaN)
    np.testing.assert_allclose(out[3], [0.0, 0.0, -2.5])


def test_saturate_norm_random_rows_parallel_and_bounded() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(scale=10.0, size=(200, 3))
    out = saturate_norm(x, 3.0)
    norms = np.linalg.norm(out, axis=1)
    assert np.all(norms <= 3.0 + 1e-12)
    np.testing.assert_allclose(np.cross(out, x), 0.0, atol=1e-9)  # same line
    assert np.all(np.einsum("ij,ij->i", out, x) > 0.0)  # same orientation
    long = np.linalg.norm(x, axis=1) > 3.0
    np.testing.assert_allclose(norms[long], 3.0)


def test_saturate_norm_single_vector_and_zero_limit() -> None:
    np.testing.assert_allclose(saturate_norm(np.array([0.0, 6.0, 8.0]), 5.0), [0.0, 3.0, 4.0])
    np.testing.assert_array_equal(saturate_norm(np.ones((2, 3)), 0.0), 0.0)


@pytest.mark.parametrize("limit", [-1.0, float("nan"), float("inf")])
def test_saturate_norm_rejects_bad_limit(limit: float) -> None:
    with pytest.raises(ValueError, match="limit"):
        saturate_norm(np.ones((1, 3)), limit)


def test_saturate_norm_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match=r"x: expected shape"):
        saturate_norm(np.ones((2, 2)), 1.0)
    with pytest.raises(ValueError, match="x: contains NaN"):
        saturate_norm(np.array([[np.nan, 0.0, 0.0]]), 1.0)


def test_integrate_one_step_by_hand() -> None:
    cfg = DynamicsConfig(dt=0.1, gamma=0.5, u_max=6.0, v_max=3.5)
    p = np.array([[1.0, 2.0, 3.0]])
    v = np.array([[1.0, 0.0, 0.0]])
    u = np.array([[0.0, 2.0, 0.0]])
    p1, v1 = integrate(p, v, u, cfg)
    # v' = (1 − 0.05)·(1,0,0) + 0.1·(0,2,0) = (0.95, 0.2, 0);  p' = p + 0.1 v'
    np.testing.assert_allclose(v1, [[0.95, 0.2, 0.0]])
    np.testing.assert_allclose(p1, [[1.095, 2.02, 3.0]])


def test_integrate_saturates_u_then_v() -> None:
    cfg = DynamicsConfig(dt=0.1, gamma=0.0, u_max=6.0, v_max=3.5)
    # u clipped to 6 along x: from rest v' = 0.6
    p1, v1 = integrate(np.zeros((1, 3)), np.zeros((1, 3)), np.array([[100.0, 0.0, 0.0]]), cfg)
    np.testing.assert_allclose(v1, [[0.6, 0.0, 0.0]])
    np.testing.assert_allclose(p1, [[0.06, 0.0, 0.0]])
    # already at v_max and pushed further: stays at v_max, keeps direction
    v0 = np.array([[0.0, 3.5, 0.0]])
    p1, v1 = integrate(np.zeros((1, 3)), v0, np.array([[0.0, 6.0, 0.0]]), cfg)
    np.testing.assert_allclose(v1, [[0.0, 3.5, 0.0]])
    np.testing.assert_allclose(p1, [[0.0, 0.35, 0.0]])


def test_integrate_is_vectorised_row_by_row() -> None:
    rng = np.random.default_rng(1)
    cfg = DynamicsConfig()
    p, v, u = rng.normal(size=(3, 7, 3)) * np.array([10.0, 3.0, 9.0])[:, None, None]
    p1, v1 = integrate(p, v, u, cfg)
    for i in range(7):
        pi, vi = integrate(p[i : i + 1], v[i : i + 1], u[i : i + 1], cfg)
        np.testing.assert_allclose(p1[i], pi[0])
        np.testing.assert_allclose(v1[i], vi[0])
    assert np.all(np.linalg.norm(v1, axis=1) <= cfg.v_max + 1e-12)


def test_constant_input_converges_to_terminal_velocity() -> None:
    # fixed point of v = (1 − γΔt) v + u Δt is v = u/γ = 2 m/s (< v_max)
    cfg = DynamicsConfig(dt=0.05, gamma=0.5)
    p, v = np.zeros((1, 3)), np.zeros((1, 3))
    u = np.array([[1.0, 0.0, 0.0]])
    for _ in range(2000):
        p, v = integrate(p, v, u, cfg)
    np.testing.assert_allclose(v, [[2.0, 0.0, 0.0]], atol=1e-9)


def test_integrate_rejects_mismatched_shapes_and_nan() -> None:
    cfg = DynamicsConfig()
    with pytest.raises(ValueError, match="shapes differ"):
        integrate(np.zeros((2, 3)), np.zeros((3, 3)), np.zeros((2, 3)), cfg)
    with pytest.raises(ValueError, match="u: contains NaN"):
        integrate(np.zeros((1, 3)), np.zeros((1, 3)), np.full((1, 3), np.nan), cfg)
    with pytest.raises(ValueError, match=r"p: expected shape"):
        integrate(np.zeros((1, 2)), np.zeros((1, 3)), np.zeros((1, 3)), cfg)


@pytest.mark.parametrize(("dt", "gamma", "match"), [(0.0, 0.5, "dt"), (0.1, -1.0, "gamma")])
def test_step_rejects_bad_parameters(dt: float, gamma: float, match: str) -> None:
    z = np.zeros((1, 3))
    with pytest.raises(ValueError, match=match):
        step_double_integrator(z, z, z, dt=dt, gamma=gamma, u_max=1.0, v_max=1.0)


# ------------------------------------------------ fast paths (env hot loop) = validated paths


def _random_bodies(
    rng: np.random.Generator, shape: tuple[int, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p = rng.normal(scale=50.0, size=shape)
    v = rng.normal(scale=3.0, size=shape)
    u = rng.normal(scale=float(rng.choice([0.1, 5.0, 50.0])), size=shape)
    return p, v, u


def test_unchecked_calls_equal_the_validated_ones() -> None:
    rng = np.random.default_rng(3)
    cfg = DynamicsConfig()
    for n in (1, 2, 5, 20):
        p, v, u = _random_bodies(rng, (n, 3))
        u[0] = 0.0  # a zero row
        want = saturate_norm(u, 2.0)
        np.testing.assert_array_equal(saturate_norm(u, 2.0, check=False), want)
        for got, exp in zip(
            integrate(p, v, u, cfg, check=False), integrate(p, v, u, cfg), strict=True
        ):
            np.testing.assert_array_equal(got, exp)


def test_single_body_step_equals_a_one_row_batch() -> None:
    rng = np.random.default_rng(4)
    for k in range(300):
        p, v, u = _random_bodies(rng, (3,))
        if k % 10 == 0:
            u[:] = 0.0
        if k % 11 == 0:
            v[:] = 0.0
        dt, gamma = float(rng.uniform(0.01, 0.2)), float(rng.uniform(0.0, 2.0))
        u_max, v_max = float(rng.uniform(0.0, 8.0)), float(rng.uniform(0.0, 5.0))
        kw = {"dt": dt, "gamma": gamma, "u_max": u_max, "v_max": v_max}
        one = step_double_integrator(p, v, u, **kw)
        batch = step_double_integrator(p[None], v[None], u[None], **kw)
        np.testing.assert_array_equal(one[0], batch[0][0])
        np.testing.assert_array_equal(one[1], batch[1][0])


@pytest.mark.parametrize("bad", [{"u_max": -1.0}, {"v_max": float("nan")}])
def test_step_rejects_bad_bounds(bad: dict[str, float]) -> None:
    z = np.zeros((1, 3))
    kwargs = {"dt": 0.1, "gamma": 0.5, "u_max": 1.0, "v_max": 1.0, **bad}
    with pytest.raises(ValueError, match=f"{next(iter(bad))}: must be a finite number"):
        step_double_integrator(z, z, z, **kwargs)
