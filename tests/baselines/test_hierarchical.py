"""The hierarchical controller as a policy: it reads only the observation, its law against
hand-computed values, its ablations, its errors (docs/model.md §3–§4)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from baselines import POLICIES, HierarchicalController, NoDualMode, TraditionalAPF
from tests.env.envkit import SMALL_PATH, SMALL_SCENE
from uav_env.config import Config, ControllerConfig
from uav_env.env import UAVFormationEnv
from uav_env.scenario.scene import Formation, Scene
from uav_env.task.observation import ObservationLayout, ObservationScale, encode_observations

LAYOUT = ObservationLayout(k_neighbours=4, k_obstacles=4, k_ranges=8)
SCALE = ObservationScale()
CFG = Config()


def _obs(
    p: np.ndarray,
    e_p: np.ndarray,
    *,
    obstacles: np.ndarray | None = None,
    leader_p: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> np.ndarray:
    """Observations of UAVs at rest at ``p`` with errors ``e_p`` (and one obstacle point
    per UAV at ``obstacles``, absolute, if given); the goal far away along +x."""
    n = len(p)
    z = np.zeros((n, 3))
    k = 0 if obstacles is None else 1
    pts = np.zeros((n, k, 3)) if obstacles is None else obstacles[:, None, :]
    lp = np.asarray(leader_p, dtype=float)
    return encode_observations(
        LAYOUT, p, z, e_p, z, lp, z[0], lp, lp, np.array([200.0, 0, 0]), pts, np.zeros((n, k, 3)),
        np.ones((n, k), dtype=bool), np.ones(n, dtype=bool), None, SCALE,
    )  # fmt: skip


def _controller(
    n: int, cls: type[HierarchicalController] = HierarchicalController
) -> HierarchicalController:
    return cls([f"uav_{i}" for i in range(n)], LAYOUT, SCALE, CFG)


def test_u1_in_open_space_tracks_the_leader_by_hand() -> None:
    # one UAV, 1 m off its slot, at rest, nothing near: Mode 1, η = 0, k_u1 = k1max = 1, and
    # with h_1 = a_i0 = 1: F = −k1f e_p − k2f e_v = −k1f (1, 0, 0)
    c = _controller(1)
    act = c({"uav_0": _obs(np.zeros((1, 3)), np.array([[1.0, 0, 0]]))[0]})["uav_0"]
    cfg = CFG.controller
    np.testing.assert_allclose(act, [-cfg.k1f * 1.0 / CFG.dynamics.u_max, 0, 0], rtol=1e-6)
    d = c.diagnostics()
    assert d["mode"].tolist() == [[1.0]] and d["eta"].tolist() == [[0.0]]
    assert d["k_u1"][0, 0] == pytest.approx(cfg.k1max)


def test_a_follower_tracks_u1_not_the_leader() -> None:
    # U2, 5 m from U1 (beyond the 3 m barrier range), 1 m off its slot while U1 is on its
    # own: the §5.2 topology gives F_2 = −k1f (e_2 − e_1) = −k1f (0, 1, 0); the leader's
    # weight on U2 is 0, so U1's error moving with it changes nothing
    c = _controller(2)
    p = np.array([[0.0, 0, 0], [0.0, 5.0, 0]])
    e = np.array([[0.0, 0, 0], [0.0, 1.0, 0]])
    acts = c({a: o for a, o in zip(("uav_0", "uav_1"), _obs(p, e), strict=True)})
    k1f, u_max = CFG.controller.k1f, CFG.dynamics.u_max
    np.testing.assert_allclose(acts["uav_1"], [0, -k1f / u_max, 0], atol=1e-6)
    e_both = np.array([[0.0, 0.5, 0], [0.0, 1.5, 0]])  # the same relative error
    acts2 = c({a: o for a, o in zip(("uav_0", "uav_1"), _obs(p, e_both), strict=True)})
    np.testing.assert_allclose(acts2["uav_1"], acts["uav_1"], atol=1e-6)


def test_a_near_obstacle_switches_to_emergency_mode_with_the_papers_weights() -> None:
    # one obstacle point 1.0 m away: η = 1/(1 + ε) = 0.909 > η1 = 0.5 → Mode 2,
    # k_u1 = k1min, k_u2 = k2_0 (1 + η/η1), k_u3 = k3_0 exp((η/η1 − 1)/σ)
    c = _controller(1)
    obs = _obs(np.zeros((1, 3)), np.zeros((1, 3)), obstacles=np.array([[1.0, 0, 0]]))
    act = c({"uav_0": obs[0]})["uav_0"]
    cfg = CFG.controller
    eta = 1.0 / (1.0 + cfg.eps)
    d = c.diagnostics()
    assert d["mode"][0, 0] == 2
    assert d["eta"][0, 0] == pytest.approx(eta, rel=1e-5)
    assert d["k_u1"][0, 0] == pytest.approx(cfg.k1min)
    assert d["k_u2"][0, 0] == pytest.approx(cfg.k2_0 * (1 + eta / cfg.eta1), rel=1e-5)
    assert d["k_u3"][0, 0] == pytest.approx(
        cfg.k3_0 * np.exp((eta / cfg.eta1 - 1) / cfg.sigma), rel=1e-4
    )
    assert act[0] < 0  # pushed away from the obstacle at +x


def test_ablations_never_switch_and_weigh_every_term_one() -> None:
    obs = _obs(np.zeros((1, 3)), np.zeros((1, 3)), obstacles=np.array([[1.0, 0, 0]]))
    for cls in (TraditionalAPF, NoDualMode):
        c = _controller(1, cls)
        c({"uav_0": obs[0]})
        d = c.diagnostics()
        assert d["mode"][0, 0] == 1 and d["k_u1"][0, 0] == d["k_u3"][0, 0] == 1.0
    assert _controller(1, TraditionalAPF).cfg.n == 0 and _controller(1, TraditionalAPF).cfg.k3o == 0
    assert _controller(1, NoDualMode).cfg == CFG.controller
    assert set(POLICIES) == {
        "hierarchical",
        "traditional_apf",
        "no_dual_mode",
        "hierarchical_passage",
    }


def test_bad_observations_and_agents_are_errors_naming_them() -> None:
    c = _controller(2)
    good = _obs(np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(KeyError, match="unknown agent 'uav_7'"):
        c({"uav_7": good[0]})
    with pytest.raises(ValueError, match=r"expected shape \(119,\)|expected shape"):
        c({"uav_0": good[0][:-1]})
    bad = good.copy()
    bad[1, 0] = np.nan
    with pytest.raises(RuntimeError, match="non-finite action for agent 'uav_1'"):
        c({"uav_0": good[0], "uav_1": bad[1]})
    with pytest.raises(ValueError, match="k_ranges = 0"):
        HierarchicalController(["uav_0"], ObservationLayout(4, 4), SCALE, CFG)
    assert c({}) == {}


def test_the_same_seed_flies_the_same_episode() -> None:
    runs = []
    for _ in range(2):
        env = UAVFormationEnv(SMALL_SCENE, 3, path=SMALL_PATH, max_cycles=60)
        policy = HierarchicalController.for_env(env)
        obs, _ = env.reset(seed=3)
        policy.reset(3)
        while env.agents:
            obs, *_ = env.step(policy(obs))
        runs.append((env.trajectory().p, policy.diagnostics()["mode"]))
        env.close()
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


def test_reset_forgets_the_episode() -> None:
    c = _controller(1)
    obs = _obs(np.zeros((1, 3)), np.zeros((1, 3)), obstacles=np.array([[1.0, 0, 0]]))
    c({"uav_0": obs[0]})
    c.reset(0)
    assert c.diagnostics()["mode"].shape == (0, 1)
    assert c._modes.tolist() == [1]


def test_hysteresis_keeps_emergency_mode_inside_the_band() -> None:
    # η just below η1 after Mode 2: with a 20 % band the UAV stays in Mode 2 (back only
    # below 0.8 η1); without a band (the paper's rule) it returns to Mode 1 at once
    cfg = Config(controller=dataclasses.replace(ControllerConfig(), eta_hyst=0.2))
    paper = Config(controller=dataclasses.replace(ControllerConfig(), eta_hyst=0.0))
    d_near = 1.0 / (0.95 * cfg.controller.eta1) - cfg.controller.eps  # η = 0.95 η1
    near = _obs(np.zeros((1, 3)), np.zeros((1, 3)), obstacles=np.array([[d_near, 0, 0]]))
    close = _obs(np.zeros((1, 3)), np.zeros((1, 3)), obstacles=np.array([[0.5, 0, 0]]))
    for hyst, want in ((cfg, 2), (paper, 1)):
        c = HierarchicalController(["uav_0"], LAYOUT, SCALE, hyst)
        c({"uav_0": close[0]})  # η > η1: Mode 2
        c({"uav_0": near[0]})
        assert c.diagnostics()["mode"][-1, 0] == want


def test_for_env_reads_the_envs_layout_and_config() -> None:
    scene = Scene(
        name="open", bounds_min=(0, 0, 0), bounds_max=(30, 20, 10), start=(2, 10, 5),
        goal=(28, 10, 5),
        formation=Formation(positions=((2, 10, 5),), offsets=((0, 0, 0),)),
    )  # fmt: skip
    env = UAVFormationEnv(
        scene, 1, path=np.array([[2, 10, 5.0], [28, 10, 5.0]]),
        config={"env": {"k_ranges": 5}, "controller": {"k1f": 2.0}},
    )  # fmt: skip
    c = HierarchicalController.for_env(env)
    assert c.layout == env.layout and c.layout.k_ranges == 5
    assert c.cfg.k1f == 2.0 and c.scale == env.observation_scale
    env.close()
