"""agents.curriculum: graded city stages, N from n_min to n_max, advanced on the running
success rate, reproducible from the generator, restored from its state."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tests.clients.clientkit import client

pytestmark = [pytest.mark.clients]

client("stable_baselines3", "clients")

from agents.curriculum import Curriculum, stage_city_config, stage_sizes  # noqa: E402
from uav_env.config import CurriculumConfig, override  # noqa: E402
from uav_env.scenario.random_city import RandomCityConfig  # noqa: E402

CFG = CurriculumConfig(stages=3, window=4, advance_at=0.5, cities_per_stage=3)


def test_stages_grow_from_small_sparse_cities_to_the_defaults() -> None:
    configs = [stage_city_config(CFG, k) for k in range(3)]
    base = RandomCityConfig()
    assert configs[0].size_x == pytest.approx(0.4 * base.size_x)
    assert configs[-1].size_x == base.size_x and configs[-1].size_y == base.size_y
    assert configs[-1].building_fill == pytest.approx(base.building_fill)
    for a, b in itertools.pairwise(configs):
        assert a.size_x < b.size_x and a.building_fill < b.building_fill
        assert a.walls_with_windows <= b.walls_with_windows and a.num_dynamic <= b.num_dynamic
    assert [list(stage_sizes(CFG, k)) for k in range(4)] == [
        [3, 4, 5], [3, 4, 5, 6, 7], [3, 4, 5, 6, 7, 8, 9], [5],
    ]  # fmt: skip
    with pytest.raises(ValueError, match=r"stage: 3 is not a city stage \(0..2\)"):
        stage_city_config(CFG, 3)


def test_the_stage_advances_on_a_full_window_at_the_rate() -> None:
    cur = Curriculum(CFG)
    spec = cur.sample(np.random.default_rng(0))
    assert spec.stage == 0 and spec.num_uavs in (3, 4, 5)
    assert spec.scenario.bounds_max[0] == pytest.approx(60.0)  # type: ignore[union-attr]
    for ok in (True, False, True):
        cur.record(spec, ok)
    assert cur.stage == 0  # three of a window of four
    cur.record(spec, False)  # 2/4 = 0.5 ≥ advance_at
    assert cur.stage == 1 and cur.history == [(0, 0), (4, 1)]
    cur.record(spec, True)  # a stage-0 episode that ends after the advance does not count
    assert np.isnan(cur.success_rate)
    for _ in range(4):
        cur.record(cur.sample(np.random.default_rng(1)), False)
    assert cur.stage == 1  # 0/4
    for _ in range(8):
        cur.record(cur.sample(np.random.default_rng(1)), True)
    assert cur.stage == 3 and cur.final
    final = cur.sample(np.random.default_rng(2))
    assert (final.scenario, final.num_uavs) == ("paper_urban", 5)


def test_the_same_generator_draws_the_same_cities_and_sizes() -> None:
    a = [Curriculum(CFG).sample(np.random.default_rng(7)) for _ in range(2)]
    draws = []
    for _ in range(2):
        cur, rng = Curriculum(CFG), np.random.default_rng(7)
        draws.append([cur.sample(rng).key for _ in range(10)])
    assert draws[0] == draws[1] and len(set(draws[0])) > 1
    assert a[0].scenario == a[1].scenario


def test_state_round_trips_and_a_foreign_state_is_refused() -> None:
    cur = Curriculum(CFG)
    spec = cur.sample(np.random.default_rng(0))
    for ok in (True, True, True, True, False):
        cur.record(spec if cur.stage == 0 else cur.sample(np.random.default_rng(0)), ok)
    cur.reject(cur.sample(np.random.default_rng(3)), "no free slots")
    twin = Curriculum(CFG)
    twin.load_state_dict(cur.state_dict())
    assert twin.state_dict() == cur.state_dict()
    short = Curriculum(override(CFG, {"stages": 1}))
    bad = {**cur.state_dict(), "stage": 3}
    with pytest.raises(ValueError, match=r"curriculum state: stage 3 not in 0..1"):
        short.load_state_dict(bad)


def test_a_rejected_city_is_never_drawn_again() -> None:
    cur = Curriculum(override(CFG, {"cities_per_stage": 2}))
    rng = np.random.default_rng(0)
    first = cur.sample(rng)
    cur.reject(first, "no free formation slots")
    assert all(cur.sample(rng).key != first.key for _ in range(30))
    assert cur.rejected == [(first.key, "no free formation slots")]


def test_a_vector_env_flies_the_curriculum_teams_in_fixed_rows() -> None:
    from agents.vec_env import EnvMaker, FormationVecEnv
    from uav_env.config import Config

    cur = Curriculum(override(CFG, {"cities_per_stage": 2}))
    venv = FormationVecEnv(EnvMaker(Config(), max_cycles=3), 2, cur, capacity=9, seed=0)
    venv.reset()
    for _ in range(12):
        active = venv.active.reshape(2, 9)
        for lane in active:
            n = int(lane.sum())
            assert n in (3, 4, 5) and lane[:n].all()  # a team's UAVs are its first rows
        venv.step(np.zeros((18, 3), np.float32))
    assert len(venv.team_ends) == 8 and cur.episodes == 8
    assert len({e.spec.key for e in venv.team_ends}) > 1  # other cities and sizes were drawn
    venv.close()
