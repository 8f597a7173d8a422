"""agents.vec_env: one row per UAV, a UAV's end is its row's end (truncation bootstrapped,
crash terminal), finished UAVs masked, lanes auto-reset, workers equal to in-process."""

from __future__ import annotations

import numpy as np
import pytest

from tests.clients.clientkit import client
from tests.env.envkit import SMALL_SCENE, StraightLinePlanner
from tests.env.test_env import CRASH_SCENE

pytestmark = [pytest.mark.clients]

client("stable_baselines3", "clients")

from agents.vec_env import EnvMaker, FixedScenario, FormationVecEnv, TeamSpec  # noqa: E402
from uav_env import urban_formation_v2  # noqa: E402
from uav_env.config import Config, override  # noqa: E402


def maker(max_cycles: int = 10, **kwargs: object) -> EnvMaker:
    return EnvMaker(Config(), max_cycles=max_cycles, planner=StraightLinePlanner(), **kwargs)  # type: ignore[arg-type]


def zeros(venv: FormationVecEnv) -> np.ndarray:
    return np.zeros((venv.num_envs, 3), np.float32)


def test_a_truncated_uav_row_carries_its_terminal_observation_and_truncated_flag() -> None:
    venv = FormationVecEnv(maker(10), 2, FixedScenario(SMALL_SCENE, 3), seed=0)
    twin = urban_formation_v2.parallel_env(
        scenario=SMALL_SCENE, num_uavs=3, max_cycles=10, planner=StraightLinePlanner()
    )
    obs = venv.reset()
    assert obs.shape == (6, 119) and venv.active.all()
    for _ in range(9):
        obs, _rew, dones, infos = venv.step(zeros(venv))
        assert not dones.any() and infos == [{}] * 6
    last_obs = obs
    obs, _rew, dones, infos = venv.step(zeros(venv))
    assert dones.all()
    for row, info in enumerate(infos):
        assert info["TimeLimit.truncated"] is True and info["is_success"] is False
        assert info["terminal_observation"].shape == (119,)
        assert info["episode"]["l"] == 10
        assert not np.array_equal(info["terminal_observation"], last_obs[row])  # one step on
    # lane 0's first team flew the seed the vector env drew: the same episode by hand
    seed = int(np.random.default_rng(0).integers(0, 2**31 - 1))
    t_obs, _ = twin.reset(seed=seed)
    total = np.zeros(3)
    for _ in range(10):
        t_obs, t_rew, *_ = twin.step({a: np.zeros(3) for a in twin.agents})
        total += [t_rew[a] for a in twin.possible_agents]
    for i, a in enumerate(twin.possible_agents):
        np.testing.assert_array_equal(infos[i]["terminal_observation"], t_obs[a])
        assert infos[i]["episode"]["r"] == pytest.approx(total[i], abs=1e-9)
    assert venv.active.all()  # both lanes started new team episodes at once
    assert [e.crashed.tolist() for e in venv.team_ends] == [[False] * 3] * 2
    venv.close()
    twin.close()


def test_a_crashed_uav_ends_its_row_and_stays_masked_until_its_team_ends() -> None:
    venv = FormationVecEnv(maker(6), 1, FixedScenario(CRASH_SCENE, 3), seed=0)
    venv.reset()
    obs, rew, dones, infos = venv.step(zeros(venv))  # uav_2 is hit at step 1
    assert dones.tolist() == [False, False, True]
    assert infos[2]["TimeLimit.truncated"] is False  # terminated: no bootstrap
    assert infos[2]["is_success"] is False and rew[2] < -9.0
    assert "terminal_observation" in infos[2]
    assert venv.active.tolist() == [True, True, False] and venv.acted_mask.all()
    for _ in range(4):
        obs, rew, dones, infos = venv.step(zeros(venv))
        assert not obs[2].any() and rew[2] == 0.0 and dones[2] and infos[2] == {}
        assert venv.acted_mask.tolist() == [True, True, False]
    obs, rew, dones, infos = venv.step(zeros(venv))  # step 6: the others are truncated
    assert dones.tolist() == [True, True, True]
    assert infos[0]["TimeLimit.truncated"] and infos[1]["TimeLimit.truncated"]
    assert infos[2] == {}  # its episode ended at step 1
    assert venv.active.all() and obs[2].any()  # the new team episode flies all three
    (end,) = venv.team_ends
    assert end.crashed.tolist() == [False, False, True] and not end.success
    venv.close()


def test_a_smaller_team_leaves_its_spare_rows_inactive() -> None:
    venv = FormationVecEnv(maker(5), 2, FixedScenario(SMALL_SCENE, 2), capacity=4, seed=0)
    obs = venv.reset()
    assert obs.shape == (8, 119)
    assert venv.active.tolist() == [True, True, False, False] * 2
    obs, _rew, dones, _infos = venv.step(zeros(venv))
    assert not obs[[2, 3, 6, 7]].any() and dones[[2, 3, 6, 7]].all()
    assert not dones[[0, 1, 4, 5]].any()
    venv.close()


def test_a_team_larger_than_the_lanes_is_refused_by_name() -> None:
    class Growing(FixedScenario):
        def sample(self, rng: np.random.Generator) -> TeamSpec:
            spec = super().sample(rng)
            self.num_uavs = 5
            return spec

    venv = FormationVecEnv(maker(5), 1, Growing(SMALL_SCENE, 3), seed=0)
    with pytest.raises(
        ValueError, match=r"small_test/5: cannot be flown: .*5 UAVs, the vector env 3 rows per lane"
    ):
        venv.reset()
    venv.close()


def test_worker_processes_step_the_same_rows_as_in_process() -> None:
    rng = np.random.default_rng(5)
    actions = rng.uniform(-1, 1, size=(25, 6, 3)).astype(np.float32)
    runs = []
    for processes in (0, 2):
        venv = FormationVecEnv(
            maker(8), 2, FixedScenario(CRASH_SCENE, 3), processes=processes, seed=3
        )
        rows = [venv.reset()]
        for a in actions:
            obs, rew, dones, _infos = venv.step(a)
            rows.append(np.concatenate([obs.ravel(), rew, dones]))
        runs.append(np.concatenate([r.ravel() for r in rows]))
        venv.close()
    np.testing.assert_array_equal(runs[0], runs[1])


def test_residual_rows_see_the_controller_action_and_zero_flies_it() -> None:
    from baselines import HierarchicalController

    venv = FormationVecEnv(maker(30), 1, FixedScenario(SMALL_SCENE, 3), residual_scale=0.3)
    twin = urban_formation_v2.parallel_env(
        scenario=SMALL_SCENE, num_uavs=3, max_cycles=30, planner=StraightLinePlanner()
    )
    ctrl = HierarchicalController.for_env(twin)
    obs = venv.reset()
    seed = int(np.random.default_rng(0).integers(0, 2**31 - 1))
    t_obs, _ = twin.reset(seed=seed)
    ctrl.reset(seed=seed)
    assert venv.observation_space.shape == (122,)
    for _ in range(29):
        base = ctrl(t_obs)
        for i, a in enumerate(twin.possible_agents):
            np.testing.assert_array_equal(obs[i, :119], t_obs[a])
            np.testing.assert_array_equal(obs[i, 119:], base[a])
        obs, *_ = venv.step(zeros(venv))
        t_obs, *_ = twin.step(base)
    venv.close()
    twin.close()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"num_lanes": 0}, "num_lanes: expected an integer ≥ 1"),
        ({"processes": -1}, "processes: expected an integer ≥ 0"),
        ({"residual_scale": 3.0}, r"residual_scale: expected a number in \[0, 2\]"),
    ],
)
def test_bad_arguments_name_the_argument(kwargs: dict[str, object], message: str) -> None:
    args: dict[str, object] = {"num_lanes": 1, **kwargs}
    with pytest.raises(ValueError, match=message):
        FormationVecEnv(maker(), scenarios=FixedScenario(SMALL_SCENE, 3), **args)  # type: ignore[arg-type]


def test_non_finite_actions_of_flying_rows_are_refused_before_a_step() -> None:
    venv = FormationVecEnv(maker(), 1, FixedScenario(SMALL_SCENE, 3))
    venv.reset()
    bad = zeros(venv)
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match=r"actions\[1\]: not finite"):
        venv.step(bad)
    with pytest.raises(ValueError, match=r"actions: expected shape \(3, 3\)"):
        venv.step(np.zeros((2, 3), np.float32))
    venv.close()


class FailsFirst(StraightLinePlanner):
    """Finds no path on its first ``failures`` plans, then the straight line (a name of its
    own, so that no path cached by another test's straight line stands in for a plan)."""

    name = "fails_first_test"

    def __init__(self, failures: int) -> None:
        super().__init__()
        self.failures = failures

    def _solve(self, problem, budget, rng):  # type: ignore[no-untyped-def]
        self.solved = self.calls >= self.failures
        return super()._solve(problem, budget, rng)


def test_a_failed_plan_of_a_random_planner_seed_is_drawn_again_not_rejected() -> None:
    cfg = override(Config(), {"mission": {"plan_seed": -1, "plan_attempts": 1}})
    planner = FailsFirst(1)
    venv = FormationVecEnv(
        EnvMaker(cfg, max_cycles=5, planner=planner), 1, FixedScenario(SMALL_SCENE, 3), seed=0
    )
    assert venv.reset().shape == (3, 119) and venv.active.all()  # the second draw flew
    ((key, reason),) = venv.reset_failures
    assert key == f"{SMALL_SCENE.name}/3" and "found no path" in reason
    venv.close()


def test_a_failed_plan_of_the_fixed_planner_seed_rejects_the_scenario() -> None:
    cfg = override(Config(), {"mission": {"plan_attempts": 1}})
    maker = EnvMaker(cfg, max_cycles=5, planner=FailsFirst(1))
    with pytest.raises(ValueError, match=r"cannot be flown: .*found no path"):
        FormationVecEnv(maker, 1, FixedScenario(SMALL_SCENE, 3), seed=0).reset()
