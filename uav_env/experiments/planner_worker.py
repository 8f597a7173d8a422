"""The worker of the planner experiments: one (label, planner, seed) task, one row of ``runs.csv``.

:func:`run_row` is what :func:`~uav_env.experiments.runner.run_tasks` runs in each worker
process: it builds the process's :class:`~uav_env.sim.world.World` from the scene once (a
World owns a PyBullet client and is never shared), plans, checks the reported path against
the world and measures it (:func:`run_task`). :func:`use_planners` is the workers'
initializer: it gives each spawned process the parent's registry entries of the run's
planners (a planner registered at run time, e.g. by a test, is not in a fresh import).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uav_env.config import PlannerConfig, PlannerOptions, WorldConfig
from uav_env.experiments.records import RunRecord, failed_record, record_row
from uav_env.experiments.store import Key, Row
from uav_env.planning import PLANNERS, make_planner
from uav_env.planning.base import Budget, PlanningProblem
from uav_env.planning.metrics import check_path, path_metrics
from uav_env.scenario.scene import Scene


@dataclass(frozen=True)
class RunTask:
    """One run to do in a worker: what to plan with, on which scene, with which seed.

    Attributes:
        label: the run's name in the tables (the planner, or an ablation group).
        planner: registry name (:data:`uav_env.planning.PLANNERS`).
        seed: seed of the run's generator.
        scene: the scene whose mission is planned.
        config: the RRT*-family parameters and the budget (``planner`` group).
        seconds: optional wall-time cap, s.
        spacing: resampling interval of the path metrics, m.
        options: the comparison planners' own parameters (``planner_options`` group); the
            planner takes its group of it (:data:`uav_env.planning.OPTION_GROUPS`).
        world: the collision world's settings.
    """

    label: str
    planner: str
    seed: int
    scene: Scene
    config: PlannerConfig
    seconds: float | None = None
    spacing: float = 1.0
    options: PlannerOptions = field(default_factory=PlannerOptions)
    world: WorldConfig = field(default_factory=WorldConfig)


#: (scene, world settings, World) cached in a worker process
_worker_world: tuple[Scene, WorldConfig, Any] | None = None


def _world_for(scene: Scene, settings: WorldConfig) -> Any:
    """This process's World of ``scene`` (built once per process, scene and settings)."""
    global _worker_world
    from uav_env.sim.world import World

    if _worker_world is not None and _worker_world[:2] == (scene, settings):
        return _worker_world[2]
    if _worker_world is not None:
        _worker_world[2].close()
    world = World(scene, settings)
    _worker_world = (scene, settings, world)
    return world


def run_task(task: RunTask) -> RunRecord:
    """Plan once and measure.

    The problem is the scene's own mission with ``ε_goal`` and ``δ_safe`` from the config;
    the budget is ``config.n_max`` iterations (and ``task.seconds`` if given). A reported
    path that collides is an unsolved run (``collision_free = False``).
    """
    world = _world_for(task.scene, task.world)
    cfg = task.config
    problem = PlanningProblem.from_world(world, goal_tolerance=cfg.eps_goal, margin=cfg.delta_safe)
    planner = make_planner(task.planner, cfg, options=task.options)
    result = planner.solve(
        problem,
        Budget(iterations=cfg.n_max, seconds=task.seconds),
        np.random.default_rng(task.seed),
    )
    free = bool(result.solved and check_path(world, result.path, problem.margin))
    solved = bool(result.solved and free)
    m = path_metrics(result, spacing=task.spacing) if solved else path_metrics(np.zeros((0, 3)))
    return RunRecord(
        label=task.label,
        planner=task.planner,
        seed=task.seed,
        solved=solved,
        collision_free=free,
        length=m.length,
        nodes=int(result.num_nodes),
        waypoints=m.waypoints,
        iterations=int(result.iterations),
        time=float(result.total_time),
        time_first=float(result.time_first_solution) if solved else math.nan,
        mean_curvature=m.mean_curvature,
        max_turn_deg=m.max_turn_deg,
        mean_curvature_resampled=m.mean_curvature_resampled,
        max_turn_deg_resampled=m.max_turn_deg_resampled,
        path=np.asarray(result.path, dtype=np.float64) if solved else np.zeros((0, 3)),
    )


def run_row(task: RunTask) -> Row:
    """The runner's worker: :func:`run_task` as a row of ``runs.csv``."""
    return record_row(run_task(task))


def failed_row(task: RunTask, reason: str) -> Row:
    """The row of a run whose worker died or timed out."""
    return record_row(failed_record(task.label, task.planner, task.seed, reason))


def task_key(task: RunTask) -> Key:
    """A task's key in ``runs.csv``: (label, seed)."""
    return (task.label, str(task.seed))


def describe(task: RunTask) -> str:
    """How messages name a run: ``'dasrrt_star' seed 3``."""
    return f"{task.label!r} seed {task.seed}"


def use_planners(entries: dict[str, tuple[str, str]]) -> None:
    """Worker initializer: register the parent's entries of the run's planners."""
    PLANNERS.update(entries)


__all__ = [
    "RunTask",
    "describe",
    "failed_row",
    "run_row",
    "run_task",
    "task_key",
    "use_planners",
]
