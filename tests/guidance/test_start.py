"""Start states that cannot be silently wrong (issue 11 §3): checked scene slots and given
positions, re-placed generated slots, errors naming the UAV and the obstacle."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.env.envkit import SMALL_PATH, SMALL_SCENE, StraightLinePlanner
from uav_env.env import UAVFormationEnv
from uav_env.guidance.start import SHRINK, check_start, first_blocked, place_formation
from uav_env.scenario.scene import Box
from uav_env.sim.world import World


def test_twenty_uavs_on_paper_urban_start_inside_the_map() -> None:
    # before: the generated V put UAVs at x = −18 m (the map starts at 0)
    env = UAVFormationEnv("paper_urban", 20, planner=StraightLinePlanner(), max_cycles=2)
    try:
        env.reset(seed=0)
        p = env.positions
        assert p[:, 0].min() >= 0.0 and env.alive.all()
        world = env.mission.world
        assert first_blocked(world, p, env.config.safety.delta_safe) is None
        d = np.linalg.norm(p[:, None] - p[None], axis=2) + np.eye(20) * 9
        assert d.min() >= 1.0 - 1e-9  # the grid keeps them apart
    finally:
        env.close()


def test_generated_slots_shrink_before_they_move() -> None:
    # the lead at x = 4 m; a thin wall over x ∈ [0.6, 1.0] m touches the outer slots of the
    # 2 m V (x = 0) and of the V shrunk to 3/4 (x = 1), while the V shrunk to 1/2 (outer
    # slots at x = 2, 1.0 m from the wall > δ_safe = 0.8 m) is free
    scene = dataclasses.replace(
        SMALL_SCENE,
        static=(Box(center=(0.8, 10.0, 5.0), size=(0.4, 18.0, 10.0)),),
        dynamic=(),
    )
    world = World(scene)
    lead = np.array([4.0, 10.0, 5.0])
    offsets = np.array([[0, 0, 0], [-2, 2, 0], [-2, -2, 0], [-4, 4, 0], [-4, -4, 0]], float)
    p, d = place_formation(world, lead, offsets, SMALL_PATH, 0.8)
    np.testing.assert_allclose(d, offsets * SHRINK[2])
    np.testing.assert_allclose(p, lead + d)
    world.close()


def test_a_blocked_given_position_names_the_uav_and_the_obstacle() -> None:
    env = UAVFormationEnv(SMALL_SCENE, 3, path=SMALL_PATH)
    try:
        env.reset(seed=0)
        before = env.positions
        inside = np.array([[4.0, 10.0, 5.0], [15.0, 2.5, 5.0], [2.0, 8.0, 5.0]])  # in static[0]
        with pytest.raises(
            ValueError, match=r"options\['positions'\]\[1\]: .* from obstacle static\[0\]"
        ):
            env.reset(seed=1, options={"positions": inside})
        far = np.array([[4.0, 10.0, 5.0], [2.0, 12.0, 5.0], [1e6, 8.0, 5.0]])
        with pytest.raises(ValueError, match=r"options\['positions'\]\[2\]: .* outside the map"):
            env.reset(seed=1, options={"positions": far})
        np.testing.assert_array_equal(env.positions, before)  # nothing changed
    finally:
        env.close()


def test_a_scene_whose_own_slots_collide_is_refused_at_reset() -> None:
    # the World itself refuses such a scene file; a check of the env's own covers the slots
    world = World(SMALL_SCENE)
    blocked = np.array([[15.0, 4.0, 5.0]])
    with pytest.raises(ValueError, match=r"x\[0\]: \[15.0, 4.0, 5.0\] is .* static\[0\]"):
        check_start(world, blocked, 0.8, "x")
    world.close()


def test_reset_after_close_reopens() -> None:
    env = UAVFormationEnv(SMALL_SCENE, 3, path=SMALL_PATH, max_cycles=3)
    env.reset(seed=0)
    env.close()
    obs, _ = env.reset(seed=0)  # before: "World is closed"
    assert set(obs) == {"uav_0", "uav_1", "uav_2"}
    env.step({a: np.zeros(3, np.float32) for a in env.agents})
    env.close()


def test_reset_after_close_reopens_when_the_path_comes_from_the_cache() -> None:
    # a cached path is re-checked against the world before the reset reaches it: the world
    # must be open by then. SuperSuit closes the env it copies for its vector env, whose
    # copies plan into the process-wide cache; the user then resets the original.
    from uav_env.guidance.mission import path_cache

    path_cache().clear()
    planner = StraightLinePlanner()
    first = UAVFormationEnv(SMALL_SCENE, 3, planner=planner, max_cycles=3)
    first.reset(seed=0)  # plans, into the cache
    original = UAVFormationEnv(SMALL_SCENE, 3, planner=planner, max_cycles=3)
    original.close()
    original.reset(seed=0)  # before: "World is closed" from the cache's re-check
    assert planner.calls == 1
    first.close()
    original.close()


@pytest.mark.parametrize("spacing", [float("nan"), 0.0, -1.0, True])
def test_a_bad_spacing_is_refused_even_when_unused(spacing: float) -> None:
    with pytest.raises(ValueError, match="spacing: must be a finite number > 0"):
        UAVFormationEnv(SMALL_SCENE, 3, path=SMALL_PATH, spacing=spacing)


def test_a_ragged_action_names_the_agent() -> None:
    env = UAVFormationEnv(SMALL_SCENE, 3, path=SMALL_PATH)
    try:
        env.reset(seed=0)
        actions = {a: [0.0, 0.0, 0.0] for a in env.agents}
        actions["uav_1"] = [0.0, [1.0, 2.0], 0.0]  # type: ignore[list-item]
        with pytest.raises(ValueError, match=r"actions\['uav_1'\]: expected 3 numbers"):
            env.step(actions)
    finally:
        env.close()
