"""Worker processes of the planner experiments: one task per (label, planner, seed) run.

:func:`run_tasks` runs :class:`RunTask` items with :func:`run_task` in spawned worker
processes (each worker builds its own :class:`~uav_env.sim.world.World` from the scene: a
World owns a PyBullet client and is never shared) or, with ``processes ≤ 1``, in this process.
OMPL planners seed a process-global RNG that can be set once per process, so they always run
in fresh worker processes (one run per process).
"""

from __future__ import annotations

import math
import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uav_env.config import PlannerConfig, WorldConfig
from uav_env.experiments.records import RunRecord
from uav_env.planning import make_planner
from uav_env.planning.base import Budget, PlanningProblem
from uav_env.planning.metrics import check_path, path_metrics
from uav_env.scenario.scene import Scene

ProgressCallback = Callable[[int, int], None]  # (runs done, runs in total)


@dataclass(frozen=True)
class RunTask:
    """One run to do in a worker: what to plan with, on which scene, with which seed."""

    label: str
    planner: str
    seed: int
    scene: Scene
    config: PlannerConfig
    seconds: float | None = None
    spacing: float = 1.0
    options: tuple[tuple[str, Any], ...] = ()  # planner keyword options (make_planner)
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
    """Plan once and measure: the body of every worker.

    The problem is the scene's own mission with ``ε_goal`` and ``δ_safe`` from the config;
    the budget is ``config.n_max`` iterations (and ``task.seconds`` if given).
    """
    world = _world_for(task.scene, task.world)
    cfg = task.config
    problem = PlanningProblem.from_world(world, goal_tolerance=cfg.eps_goal, margin=cfg.delta_safe)
    planner = make_planner(task.planner, cfg, **dict(task.options))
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


def _safe_run(task: RunTask) -> RunRecord:
    try:
        return run_task(task)
    except Exception as exc:  # re-raised in the parent with the run named
        raise RuntimeError(
            f"run {task.label!r} seed {task.seed}: {type(exc).__name__}: {exc}"
        ) from exc


def check_processes(processes: int) -> None:
    """Raise ``ValueError`` unless ``processes`` is an integer ≥ 0."""
    if isinstance(processes, bool) or not isinstance(processes, int) or processes < 0:
        raise ValueError(f"processes: must be an integer ≥ 0, got {processes!r}")


def run_tasks(
    tasks: Sequence[RunTask], processes: int = 2, progress: ProgressCallback | None = None
) -> list[RunRecord]:
    """Run tasks in ``processes`` spawned workers (in this process if ``processes ≤ 1`` and no
    task uses OMPL); records come back in task order.

    Raises:
        ValueError: ``processes`` < 0.
        RuntimeError: a run failed (the message names the label and the seed; the runs not
            yet started are cancelled), or a worker process died (e.g. a script without an
            ``if __name__ == "__main__":`` guard, which every spawned worker re-imports).
    """
    check_processes(processes)
    total = len(tasks)
    fresh = any(t.planner.startswith("ompl_") for t in tasks)
    records: list[RunRecord | None] = [None] * total
    if processes <= 1 and not fresh:
        for i, task in enumerate(tasks):
            records[i] = _safe_run(task)
            if progress is not None:
                progress(i + 1, total)
    else:
        pool = ProcessPoolExecutor(
            max(1, processes),
            mp_context=multiprocessing.get_context("spawn"),
            max_tasks_per_child=1 if fresh else None,
        )
        try:
            futures = {pool.submit(_safe_run, task): i for i, task in enumerate(tasks)}
            for done, fut in enumerate(as_completed(futures), start=1):
                records[futures[fut]] = fut.result()
                if progress is not None:
                    progress(done, total)
        except BrokenProcessPool as exc:
            pool.shutdown(wait=False, cancel_futures=True)
            raise RuntimeError(
                "a worker process died while starting or running (a script that runs an "
                "experiment must guard its entry point with `if __name__ == '__main__':`, "
                "because workers are spawned and re-import it)"
            ) from exc
        except BaseException:  # a failed run or Ctrl-C: do not start the remaining runs
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()
    return [r for r in records if r is not None]


__all__ = ["ProgressCallback", "RunTask", "check_processes", "run_task", "run_tasks"]
