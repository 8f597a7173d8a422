"""The batched controller: B missions of the vector env get, to the bit, the actions that a
controller of their own gives each of B parallel envs."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from baselines import HierarchicalController, TraditionalAPF
from baselines.hierarchical import BatchedController
from uav_env import make_vector_env, urban_formation_v1


def _copies(
    kwargs: dict[str, Any], policy: type[HierarchicalController], b: int, seed: int, steps: int
) -> tuple[np.ndarray, np.ndarray]:
    """(T, B, N, 3) actions and positions of B parallel envs, each flown by its own
    controller, reset (env and controller) when its episode ends."""
    envs = [urban_formation_v1.parallel_env(**kwargs) for _ in range(b)]
    ctrls = [policy.for_env(e) for e in envs]
    obs = [e.reset(seed=seed + k)[0] for k, e in enumerate(envs)]
    n = envs[0].num_uavs
    acts, pos = [], []
    for _ in range(steps):
        a_t, p_t = np.zeros((b, n, 3), np.float32), []
        for k, (env, ctrl) in enumerate(zip(envs, ctrls, strict=True)):
            act = ctrl(obs[k])
            for agent, a in act.items():
                a_t[k, env.possible_agents.index(agent)] = a
            obs[k] = env.step(act)[0]
            p_t.append(env.positions)
            if not env.agents:
                obs[k] = env.reset()[0]
                ctrl.reset()
        acts.append(a_t)
        pos.append(np.stack(p_t))
    for env in envs:
        env.close()
    return np.stack(acts), np.stack(pos)


def _batched(
    kwargs: dict[str, Any], policy: type[HierarchicalController], b: int, seed: int, steps: int
) -> tuple[np.ndarray, np.ndarray, int]:
    venv = make_vector_env(num_envs=b, **kwargs)
    ctrl = BatchedController.for_vector_env(venv, policy)
    obs, infos = venv.reset(seed=seed)
    acts, pos, done = [], [], 0
    for _ in range(steps):
        a = ctrl(obs, infos["active"])
        obs, _, _, _, infos = venv.step(a)
        ctrl.reset(infos["mission_done"])
        done += int(infos["mission_done"].sum())
        acts.append(a)
        pos.append(infos["positions"])
    venv.close()
    return np.stack(acts), np.stack(pos), done


@pytest.mark.parametrize(
    ("kwargs", "policy"),
    [
        ({"scenario": "paper_urban", "num_uavs": 4, "max_cycles": 70}, HierarchicalController),
        ({"scenario": "random_city", "num_uavs": 3, "max_cycles": 60}, TraditionalAPF),
    ],
    ids=["paper_urban-hierarchical", "random_city-traditional_apf"],
)
def test_b_missions_get_the_actions_of_b_controllers(
    kwargs: dict[str, Any], policy: type[HierarchicalController]
) -> None:
    b, steps = 3, 150
    ours, ours_p, done = _batched(kwargs, policy, b, 11, steps)
    theirs, theirs_p = _copies(kwargs, policy, b, 11, steps)
    assert done >= b  # every mission ended and started again at least once
    assert np.abs(ours).max() > 0.1  # the controller acts
    np.testing.assert_array_equal(ours, theirs)
    np.testing.assert_allclose(ours_p, theirs_p, rtol=0, atol=1e-9)


def test_modes_are_kept_per_mission_and_reset_per_mission() -> None:
    venv = make_vector_env(num_envs=2, num_uavs=3, max_cycles=50)
    ctrl = BatchedController.for_vector_env(venv)
    ctrl.modes[:] = 2
    ctrl.reset(np.array([False, True]))
    np.testing.assert_array_equal(ctrl.modes, [[2, 2, 2], [1, 1, 1]])
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.modes, np.ones((2, 3)))
    venv.close()


def test_bad_inputs_are_named() -> None:
    venv = make_vector_env(num_envs=2, num_uavs=3, max_cycles=20)
    ctrl = BatchedController.for_vector_env(venv)
    obs, infos = venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"obs: expected shape \(2, 3, 119\), got \(2, 3\)"):
        ctrl(obs[..., 0], infos["active"])
    with pytest.raises(ValueError, match=r"active: expected shape \(2, 3\), got \(3,\)"):
        ctrl(obs, infos["active"][0])
    bad = obs.copy()
    bad[1, 2] = np.nan
    ctrl.modes[0, 1] = 2
    before = ctrl.modes.copy()
    with pytest.raises(RuntimeError, match="non-finite action for mission 1, uav_2"):
        ctrl(bad, infos["active"])
    np.testing.assert_array_equal(ctrl.modes, before)  # no mode changed
    # inactive rows get no action, and their observations are not read
    active = infos["active"].copy()
    active[1, 2] = False
    a = ctrl(bad, active)
    np.testing.assert_array_equal(a[1, 2], 0.0)
    venv.close()
