"""Helpers of the environment tests: a small scene with a known-free path, env factories."""

from __future__ import annotations

from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

import numpy as np

from uav_env.env import UAVFormationEnv
from uav_env.planning import Budget, Planner, PlanningProblem, PlanResult
from uav_env.scenario.scene import Box, Cylinder, DynamicObstacle, Formation, Scene

# A 40 m × 20 m × 10 m block: two buildings, a tree and a crossing dynamic cylinder. The
# straight corridor y = 10 from the start to the goal is free, so a straight path is valid.
SMALL_SCENE = Scene(
    name="small_test",
    bounds_min=(0.0, 0.0, 0.0),
    bounds_max=(40.0, 20.0, 10.0),
    start=(4.0, 10.0, 5.0),
    goal=(36.0, 10.0, 5.0),
    formation=Formation(
        positions=((4.0, 10.0, 5.0), (2.0, 12.0, 5.0), (2.0, 8.0, 5.0)),
        offsets=((0.0, 0.0, 0.0), (-2.0, 2.0, 0.0), (-2.0, -2.0, 0.0)),
    ),
    static=(
        Box(center=(15.0, 2.5, 5.0), size=(4.0, 4.0, 10.0)),
        Box(center=(25.0, 17.5, 4.0), size=(6.0, 4.0, 8.0), yaw=0.3),
        Cylinder(center=(20.0, 4.0, 3.0), radius=0.5, height=6.0),
    ),
    dynamic=(
        DynamicObstacle(
            shape=Cylinder(center=(30.0, 0.0, 5.0), radius=1.0, height=10.0),
            velocity=(0.0, 0.5, 0.0),
            motion="bounce",
        ),
    ),
)
SMALL_PATH = np.array([[4.0, 10.0, 5.0], [20.0, 10.0, 5.0], [36.0, 10.0, 5.0]])
"""A collision-free global path of SMALL_SCENE (straight along y = 10)."""


def make_small_env(**kwargs: Any) -> UAVFormationEnv:
    """An env on SMALL_SCENE with the injected straight path (no planning)."""
    kwargs.setdefault("scenario", SMALL_SCENE)
    kwargs.setdefault("path", SMALL_PATH)
    kwargs.setdefault("num_uavs", 3)
    kwargs.setdefault("max_cycles", 40)
    return UAVFormationEnv(**kwargs)


def env_module(factory: Callable[..., UAVFormationEnv], **fixed: Any) -> SimpleNamespace:
    """A module-like object with ``env`` / ``parallel_env`` (for pettingzoo.test helpers)."""
    from pettingzoo.utils.conversions import parallel_to_aec

    def parallel_env(**kw: Any) -> UAVFormationEnv:
        return factory(**{**fixed, **kw})

    def env(**kw: Any) -> Any:
        return parallel_to_aec(parallel_env(**kw))

    return SimpleNamespace(parallel_env=parallel_env, env=env)


class StraightLinePlanner(Planner):
    """A test planner: the straight segment from start to goal (it ignores obstacles).

    The PettingZoo suites exercise the environment shell, not the planner, so they plan with
    this to stay fast and independent of the planners' state. ``calls`` counts plans;
    ``path`` replaces the line by a given (K, 3) path.
    """

    name = "straight_line_test"

    def __init__(self, solved: bool = True, path: np.ndarray | None = None) -> None:
        self.solved = solved
        self.fixed = path
        self.calls = 0

    def _solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator
    ) -> PlanResult:
        self.calls += 1
        path = np.stack([problem.start, 0.5 * (problem.start + problem.goal), problem.goal])
        if self.fixed is not None:
            path = self.fixed
        if not self.solved:
            path = np.zeros((0, 3))
        cost = float(np.linalg.norm(problem.goal - problem.start)) if self.solved else np.inf
        return PlanResult(
            planner=self.name, solved=self.solved, path=path, cost=cost, iterations=0,
            num_nodes=0, time_first_solution=0.0, total_time=0.0,
        )  # fmt: skip
