"""Dual-mode switching (paper §3.3.3): complexity η, adaptive weights, the mode rule with its
hysteresis band, the Mode 2 attraction and the total force, against hand-computed values."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from uav_env.config import ControllerConfig
from uav_env.control.switching import (
    MODE_EMERGENCY,
    MODE_FORMATION,
    ModeWeights,
    adaptive_weights,
    combine,
    complexity,
    emergency_attraction,
    select_mode,
)

CFG = ControllerConfig()
NAN = np.nan


# ---------------------------------------------------------------------------- complexity η


def test_complexity_with_none_one_and_many_obstacles() -> None:
    dist = np.array(
        [
            [np.inf, np.inf, np.inf],  # none sensed (the World pads with inf)
            [0.9, NAN, NAN],  # one: 1/(0.9 + 0.1) = 1
            [0.9, 1.9, 3.9],  # many: (1 + 1/2 + 1/4) / 3
        ]
    )
    mask = np.array([[False] * 3, [True, False, False], [True] * 3])
    eta = complexity(dist, mask, 0.1)
    np.testing.assert_allclose(eta, [0.0, 1.0, 1.75 / 3.0], rtol=1e-15)
    assert eta[0] == 0.0


def test_complexity_is_a_mean_over_the_valid_points_only() -> None:
    # a masked slot holding a finite distance is ignored, not counted in N_obs
    eta = complexity(np.array([[0.9, 0.0]]), np.array([[True, False]]), 0.1)
    np.testing.assert_allclose(eta, [1.0])
    # an obstacle point at d = 0 gives the bound 1/ε
    np.testing.assert_allclose(complexity(np.zeros((1, 1)), np.ones((1, 1), bool), 0.25), [4.0])


def test_complexity_check_false_equals_checked() -> None:
    rng = np.random.default_rng(0)
    d = rng.uniform(0, 5, size=(6, 4))
    m = rng.uniform(size=(6, 4)) < 0.6
    np.testing.assert_array_equal(complexity(d, m, 0.1, check=False), complexity(d, m, 0.1))


def test_complexity_rejects_bad_input() -> None:
    ok = np.ones((2, 2), dtype=bool)
    with pytest.raises(ValueError, match="dist: expected shape"):
        complexity(np.ones(2), ok, 0.1)
    with pytest.raises(ValueError, match="mask: expected shape"):
        complexity(np.ones((2, 3)), ok, 0.1)
    with pytest.raises(ValueError, match="mask: expected a bool"):
        complexity(np.ones((2, 2)), np.ones((2, 2)), 0.1)
    with pytest.raises(ValueError, match=r"dist: slot \[1, 0\] is valid but is -0.5"):
        complexity(np.array([[1.0, 1.0], [-0.5, 1.0]]), ok, 0.1)
    with pytest.raises(ValueError, match=r"dist: slot \[0, 1\] is valid but is nan"):
        complexity(np.array([[1.0, NAN], [1.0, 1.0]]), ok, 0.1)
    with pytest.raises(ValueError, match="eps"):
        complexity(np.ones((2, 2)), ok, 0.0)


# ---------------------------------------------------------------------------- weights


W_CFG = dataclasses.replace(CFG, k1max=2.0, k1min=0.5, k2_0=0.7, k3_0=1.5, eta1=0.4, sigma=0.5)


def test_weights_at_zero_eta1_and_twice_eta1() -> None:
    eta = np.array([0.0, 0.1, 0.4, 0.8])  # 0, η1/4, η1, 2 η1
    w = adaptive_weights(eta, W_CFG)
    # k_u1 = max(2 (1 − η/η1), 0.5)
    np.testing.assert_allclose(w.k_u1, [2.0, 1.5, 0.5, 0.5])
    # k_u2 = 0.7 (1 + η/η1)
    np.testing.assert_allclose(w.k_u2, [0.7, 0.875, 1.4, 2.1])
    # k_u3 = 1.5 exp((η/η1 − 1)/0.5)
    np.testing.assert_allclose(
        w.k_u3, [1.5 * math.exp(-2.0), 1.5 * math.exp(-1.5), 1.5, 1.5 * math.exp(2.0)]
    )
    p = adaptive_weights(eta, W_CFG, k_u3_form="power")  # 1.5 (η/η1)^2
    np.testing.assert_allclose(p.k_u3, [0.0, 1.5 / 16.0, 1.5, 6.0])
    np.testing.assert_array_equal(p.k_u1, w.k_u1)
    np.testing.assert_array_equal(p.k_u2, w.k_u2)


def test_k_u3_rises_sharper_past_eta1_for_small_sigma() -> None:
    eta = np.array([0.0, CFG.eta1, 1.2 * CFG.eta1])
    sharp = adaptive_weights(eta, dataclasses.replace(CFG, sigma=0.3)).k_u3
    smooth = adaptive_weights(eta, dataclasses.replace(CFG, sigma=1.0)).k_u3
    assert sharp[0] < smooth[0] < CFG.k3_0  # small in open space
    assert sharp[1] == smooth[1] == CFG.k3_0
    assert sharp[2] / sharp[1] > smooth[2] / smooth[1] > 1.0


def test_weights_reject_bad_input() -> None:
    with pytest.raises(ValueError, match="eta: expected shape"):
        adaptive_weights(np.zeros((2, 1)), CFG)
    with pytest.raises(ValueError, match="eta: entries must be ≥ 0"):
        adaptive_weights(np.array([0.1, -0.1]), CFG)
    with pytest.raises(ValueError, match="eta: contains NaN"):
        adaptive_weights(np.array([NAN]), CFG)
    with pytest.raises(ValueError, match="k_u3_form"):
        adaptive_weights(np.zeros(2), CFG, k_u3_form="linear")  # type: ignore[arg-type]


# ---------------------------------------------------------------------------- mode rule

_UP = math.inf


def _above(x: float) -> float:
    return float(np.nextafter(x, _UP))


def test_mode_rule_exactly_at_the_thresholds() -> None:
    cfg = dataclasses.replace(CFG, eta1=0.5, delta_f=3.0, eta_hyst=0.0)
    eta = np.array([0.5, _above(0.5), 0.5, 0.0])
    e = np.array([3.0, 3.0, _above(3.0), 0.0])
    want = [MODE_FORMATION, MODE_EMERGENCY, MODE_EMERGENCY, MODE_FORMATION]
    np.testing.assert_array_equal(select_mode(eta, e, None, cfg), want)
    # with h = 0 the history does not matter
    for prev in (MODE_FORMATION, MODE_EMERGENCY):
        np.testing.assert_array_equal(select_mode(eta, e, np.full(4, prev), cfg), want)
    modes = select_mode(eta, e, None, cfg)
    assert modes.dtype == np.int64


def test_hysteresis_table() -> None:
    # η1 = 0.5, h = 0.2: the band is [η1 (1 − h), η1 (1 + h)] = [0.4, 0.6]
    cfg = dataclasses.replace(CFG, eta1=0.5, delta_f=3.0, eta_hyst=0.2)
    assert cfg.eta1 * (1 + cfg.eta_hyst) == 0.6 and cfg.eta1 * (1 - cfg.eta_hyst) == 0.4
    eta = np.array([0.0, 0.4, _above(0.4), 0.5, _above(0.5), 0.6, _above(0.6), 0.0])
    e = np.array([0.0] * 7 + [_above(3.0)])  # the last: formation error too large
    one, two = MODE_FORMATION, MODE_EMERGENCY
    table = {
        # η:           0    0.4  0.4+ 0.5  0.5+ 0.6  0.6+ e > δ_f
        None: [one, one, one, one, two, two, two, two],  # the paper's rule
        one: [one, one, one, one, one, one, two, two],  # Mode 1 leaves only above 0.6
        two: [one, one, two, two, two, two, two, two],  # Mode 2 returns only at ≤ 0.4
    }
    for prev, want in table.items():
        previous = None if prev is None else np.full(eta.shape, prev)
        np.testing.assert_array_equal(select_mode(eta, e, previous, cfg), want, err_msg=str(prev))
    # mixed history in one call, and check=False agrees
    prev_mix = np.array([two, one, two, one, two, one, two, one])
    want_mix = [one, one, two, one, two, one, two, two]
    np.testing.assert_array_equal(select_mode(eta, e, prev_mix, cfg), want_mix)
    np.testing.assert_array_equal(select_mode(eta, e, prev_mix, cfg, check=False), want_mix)


def test_mode_rule_rejects_bad_input() -> None:
    z = np.zeros(3)
    with pytest.raises(ValueError, match="eta: expected shape"):
        select_mode(np.zeros((3, 1)), z, None, CFG)
    with pytest.raises(ValueError, match="e_norm: expected shape"):
        select_mode(z, np.zeros(2), None, CFG)
    with pytest.raises(ValueError, match="e_norm: entries must be ≥ 0"):
        select_mode(z, -np.ones(3), None, CFG)
    with pytest.raises(ValueError, match="eta: contains NaN"):
        select_mode(np.array([0, NAN, 0]), z, None, CFG)
    with pytest.raises(ValueError, match="previous: expected shape"):
        select_mode(z, z, np.ones(2, dtype=int), CFG)
    with pytest.raises(ValueError, match=r"previous: modes must be 1 or 2, got \[0, 1\]"):
        select_mode(z, z, np.array([0, 1, 1]), CFG)


# ---------------------------------------------------------------------------- Mode 2 and total


def test_emergency_attraction_by_hand() -> None:
    cfg = dataclasses.replace(CFG, k_att1=0.6, k_att2=0.4)
    f = emergency_attraction(np.array([[1.0, 2.0, 0.0]]), np.array([[0.0, -1.0, 3.0]]), cfg)
    np.testing.assert_allclose(f, [[0.6, 0.8, 1.2]])
    with pytest.raises(ValueError, match="p_rel_leader: expected shape"):
        emergency_attraction(np.zeros(3), np.zeros((1, 3)), cfg)
    with pytest.raises(ValueError, match="p_rel_nearest: expected 1 rows"):
        emergency_attraction(np.zeros((1, 3)), np.zeros((2, 3)), cfg)
    with pytest.raises(ValueError, match="p_rel_nearest: contains NaN"):
        emergency_attraction(np.zeros((1, 3)), np.array([[0.0, NAN, 0.0]]), cfg)


def test_combine_by_hand() -> None:
    mode = np.array([MODE_FORMATION, MODE_EMERGENCY])
    w = ModeWeights(np.array([2.0, 0.5]), np.array([1.0, 3.0]), np.array([0.1, 10.0]))
    f_f = np.array([[1.0, 0, 0], [100.0, 100, 100]])  # UAV 1's formation term is unused
    f_att = np.array([[-50.0, -50, -50], [0, 2.0, 0]])  # UAV 0's attraction is unused
    f_c = np.array([[0, 1.0, 0], [0, 0, 1.0]])
    f_o = np.array([[0, 0, 10.0], [0.1, 0, 0]])
    f = combine(mode, w, f_f, f_att, f_c, f_o)
    np.testing.assert_allclose(f, [[2.0, 1.0, 1.0], [1.0, 1.0, 3.0]])
    np.testing.assert_array_equal(combine(mode, w, f_f, f_att, f_c, f_o, check=False), f)


def test_mode_2_attraction_is_scaled_by_k1min() -> None:
    # beyond η1, k_u1 = k1min: the emergency attraction acts at the smallest formation weight
    cfg = dataclasses.replace(CFG, k1max=1.0, k1min=0.2, eta1=0.5, eta_hyst=0.0)
    eta = np.array([1.0])
    mode = select_mode(eta, np.zeros(1), None, cfg)
    assert mode.tolist() == [MODE_EMERGENCY]
    w = adaptive_weights(eta, cfg)
    f_att = emergency_attraction(np.array([[5.0, 0, 0]]), np.zeros((1, 3)), cfg)
    zero = np.zeros((1, 3))
    f = combine(mode, w, np.full((1, 3), 7.0), f_att, zero, zero)
    np.testing.assert_allclose(f, 0.2 * f_att)


def test_combine_rejects_bad_input() -> None:
    z = np.zeros((2, 3))
    w = ModeWeights(np.ones(2), np.ones(2), np.ones(2))
    mode = np.array([1, 2])
    with pytest.raises(ValueError, match="mode: expected shape"):
        combine(np.array([1]), w, z, z, z, z)
    with pytest.raises(ValueError, match=r"mode: modes must be 1 or 2, got \[1, 3\]"):
        combine(np.array([1, 3]), w, z, z, z, z)
    with pytest.raises(ValueError, match=r"weights\.k_u2: expected shape"):
        combine(mode, ModeWeights(np.ones(2), np.ones(3), np.ones(2)), z, z, z, z)
    with pytest.raises(ValueError, match=r"weights\.k_u3: contains NaN"):
        combine(mode, ModeWeights(np.ones(2), np.ones(2), np.array([1.0, NAN])), z, z, z, z)
    with pytest.raises(ValueError, match="weights: expected a ModeWeights"):
        combine(mode, (np.ones(2), np.ones(2)), z, z, z, z)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="f_obstacle: expected 2 rows"):
        combine(mode, w, z, z, z, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="f_attraction: contains NaN"):
        combine(mode, w, z, np.full((2, 3), NAN), z, z)
