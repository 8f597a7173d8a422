"""Monte Carlo planner experiments: paper Tables 2–4 (comparison, p-values, ablation).

:func:`run_planner_experiment` runs every (planner, seed) pair in worker processes
(:mod:`uav_env.experiments.runner`), checks every reported path against the world, and
optionally writes under ``out_dir``:

- ``runs.csv`` — one row per run (:data:`~uav_env.experiments.records.CSV_COLUMNS`);
- ``table2.md`` — mean, std and 95 % confidence interval of each metric per planner
  (solved runs only; the success count is its own row), like paper Table 2;
- ``table3.md`` — Welch t-test p-values of the reference planner (DASRRT*) against every
  other planner for each metric, like paper Table 3;
- ``config.yaml`` — the resolved configuration, its ``planner`` and ``world`` groups
  (loadable with :func:`uav_env.config.load_config`), ``experiment.yaml`` — scene, planners,
  seeds, options, wall time;
- ``paths.npz`` — every solved path, keyed ``<label>__seed<k>``;
- ``paths_top.png`` / ``paths_3d.png`` — the first solved path of every planner.

Everything is checked before the first run (:func:`check_run`). A re-run into the same
folder replaces every file of :data:`EXPERIMENT_OUTPUTS` (and leaves other files alone), so
no earlier run's table stays beside the new results.

:func:`run_ablation_experiment` does the same for the 12 module groups of paper Table 4
(:data:`ABLATION_GROUPS`, planner ``dasrrt_star``) and writes ``table4.md`` and
``ablation.png``.

A run whose reported path collides is a failed run (``solved = False``,
``collision_free = False``), never a reported path.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uav_env.config import Config, PlannerConfig, WorldConfig, save_config
from uav_env.experiments.plots import plot_ablation_bars, plot_paths_3d, plot_paths_top
from uav_env.experiments.records import RunRecord, first_paths, write_runs_csv
from uav_env.experiments.runfiles import check_planner_options, check_unique, prepare_output_dir
from uav_env.experiments.runner import ProgressCallback, RunTask, check_processes, run_tasks
from uav_env.experiments.tables import (
    REFERENCE_PLANNER,
    table2_markdown,
    table3_markdown,
    table4_markdown,
)
from uav_env.planning.base import Budget, PlanningProblem
from uav_env.scenario.scene import Scene

# paper Table 4: group -> (module_b, module_c, module_d, module_e); module A is always on
ABLATION_GROUPS: dict[str, tuple[bool, bool, bool, bool]] = {
    "A": (False, False, False, False),
    "A+B": (True, False, False, False),
    "A+C": (False, True, False, False),
    "A+D": (False, False, True, False),
    "A+E": (False, False, False, True),
    "A+B+C": (True, True, False, False),
    "A+B+D": (True, False, True, False),
    "A+B+E": (True, False, False, True),
    "A+C+D": (False, True, True, False),
    "A+C+E": (False, True, False, True),
    "A+D+E": (False, False, True, True),
    "A+B+C+D+E": (True, True, True, True),
}

#: the files an experiment writes; a re-run into the same folder replaces all of them, so no
#: earlier run's table (e.g. a ``table3.md`` the new run does not make) is left beside the
#: new results.
EXPERIMENT_OUTPUTS = (
    "runs.csv",
    "config.yaml",
    "experiment.yaml",
    "paths.npz",
    "table2.md",
    "table3.md",
    "table4.md",
    "paths_top.png",
    "paths_3d.png",
    "ablation.png",
)


def _scene(scene: Scene | str | Path) -> Scene:
    if isinstance(scene, Scene):
        return scene
    from uav_env.scenario.io import get_scene

    return get_scene(scene)


def _check_seeds(seeds: int) -> None:
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ValueError(f"seeds: must be an integer ≥ 1, got {seeds!r}")


def check_run(
    scene_name_or_path: Scene | str | Path,
    config: PlannerConfig | None = None,
    world: WorldConfig | None = None,
    *,
    seeds: int = 1,
    processes: int = 1,
    seconds: float | None = None,
) -> Scene:
    """Check an experiment's settings before any run starts, and return its scene.

    Checks ``seeds`` (integer ≥ 1), ``processes`` (integer ≥ 0), the budget (``config.n_max``
    and ``seconds``, :class:`Budget`), the scene (a shipped name or a file) and the planning
    problem its mission makes with ``config``'s ε_goal and δ_safe
    (:meth:`PlanningProblem.validate`: start and goal inside the bounds and clear by the
    margin).

    Raises:
        ValueError: the first thing that is wrong, named (``seeds: …``, ``budget.seconds: …``,
            the scene file and field, ``problem.start: … is in collision …``).
    """
    from uav_env.sim.world import World

    _check_seeds(seeds)
    check_processes(processes)
    cfg = config if config is not None else PlannerConfig()
    Budget(iterations=cfg.n_max, seconds=seconds)
    scene = _scene(scene_name_or_path)
    with World(scene, world) as w:
        PlanningProblem.from_world(w, goal_tolerance=cfg.eps_goal, margin=cfg.delta_safe).validate()
    return scene


def _write_common(
    out: Path,
    records: Sequence[RunRecord],
    config: PlannerConfig,
    world: WorldConfig,
    meta: Mapping[str, Any],
) -> None:
    prepare_output_dir(out, EXPERIMENT_OUTPUTS)
    write_runs_csv(records, out / "runs.csv")
    save_config(Config(planner=config, world=world), out / "config.yaml")
    (out / "experiment.yaml").write_text(yaml.safe_dump(dict(meta), sort_keys=False), "utf-8")
    arrays: dict[str, Any] = {f"{r.label}__seed{r.seed}": r.path for r in records if r.solved}
    np.savez_compressed(out / "paths.npz", **arrays)


def run_planner_experiment(
    scene_name_or_path: Scene | str | Path,
    planners: Sequence[str],
    seeds: int = 50,
    config: PlannerConfig | None = None,
    processes: int = 2,
    progress: ProgressCallback | None = None,
    *,
    out_dir: str | Path | None = None,
    reference: str = REFERENCE_PLANNER,
    seconds: float | None = None,
    plots: bool = True,
    options: Mapping[str, Mapping[str, Any]] | None = None,
    world: WorldConfig | None = None,
) -> list[RunRecord]:
    """Run every planner with seeds ``0 .. seeds−1`` (paper Tables 2–3).

    Args:
        scene_name_or_path: a :class:`Scene`, a shipped scene's name or a scene file.
        planners: registry names (:data:`uav_env.planning.PLANNERS`).
        seeds: runs per planner.
        config: planner parameters (default: the paper's).
        processes: worker processes (≤ 1: in this process, unless OMPL is involved).
        progress: called as ``progress(done, total)`` after every run.
        out_dir: where to write the CSV, the tables, the config and the pictures (nothing is
            written when ``None``).
        reference: the planner the p-values of ``table3.md`` compare against (the table is
            skipped when it is not among ``planners``).
        seconds: optional wall-time cap per run, s.
        plots: draw ``paths_top.png`` and ``paths_3d.png``.
        options: per planner name, keyword options of :func:`make_planner` — the comparison
            planners' own parameters, e.g. ``{"rrt_star_apf": {"k_apf": 2.0}}`` (see
            :func:`~uav_env.experiments.runfiles.parse_planner_options`); recorded in
            ``experiment.yaml``.
        world: the collision world's settings (default :class:`WorldConfig`).

    Returns:
        One record per run, grouped by planner in the given order, seeds ascending.

    Raises:
        ValueError: no planners, an unknown or repeated planner name, options for a
            planner not in the run or options that planner rejects, or anything
            :func:`check_run` rejects (all checked before any run starts).
        RuntimeError: a run failed.
    """
    if not planners:
        raise ValueError("planners: give at least one planner")
    check_unique("planners", planners)
    cfg = config if config is not None else PlannerConfig()
    wcfg = world if world is not None else WorldConfig()
    opts = {name: dict(o) for name, o in (options or {}).items()}
    for name in opts:
        if name not in planners:
            raise ValueError(f"options: planner {name!r} is not in this run ({list(planners)})")
    for name in planners:  # an unknown name fails here, in make_planner
        check_planner_options(name, cfg, opts.get(name, {}))
    scene = check_run(
        scene_name_or_path, cfg, wcfg, seeds=seeds, processes=processes, seconds=seconds
    )
    tasks = [
        RunTask(
            p, p, s, scene, cfg, seconds, options=tuple(sorted(opts.get(p, {}).items())), world=wcfg
        )
        for p in planners
        for s in range(seeds)
    ]
    t0 = time.perf_counter()
    records = run_tasks(tasks, processes, progress)
    if out_dir is not None:
        out = Path(out_dir)
        meta = {
            "kind": "planners",
            "scene": scene.name,
            "planners": list(planners),
            "seeds": seeds,
            "processes": processes,
            "seconds_per_run": seconds,
            "planner_options": opts,
            "wall_time_s": round(time.perf_counter() - t0, 3),
        }
        _write_common(out, records, cfg, wcfg, meta)
        (out / "table2.md").write_text(table2_markdown(records, planners), "utf-8")
        if reference in planners and len(planners) > 1:
            (out / "table3.md").write_text(table3_markdown(records, reference, planners), "utf-8")
        if plots:
            paths = first_paths(records)
            plot_paths_top(scene, paths, out / "paths_top.png")
            plot_paths_3d(scene, paths, out / "paths_3d.png")
    return records


def ablation_config(group: str, base: PlannerConfig | None = None) -> PlannerConfig:
    """The DASRRT* configuration of an ablation group of paper Table 4 (``"A+B+D"``, ...).

    Raises:
        ValueError: unknown group (the message lists the known ones).
    """
    if group not in ABLATION_GROUPS:
        raise ValueError(f"ablation group {group!r}: unknown (known: {', '.join(ABLATION_GROUPS)})")
    b, c, d, e = ABLATION_GROUPS[group]
    base = base if base is not None else PlannerConfig()
    return dataclasses.replace(base, module_b=b, module_c=c, module_d=d, module_e=e)


def run_ablation_experiment(
    scene_name_or_path: Scene | str | Path,
    seeds: int = 50,
    config: PlannerConfig | None = None,
    processes: int = 2,
    progress: ProgressCallback | None = None,
    *,
    groups: Sequence[str] | None = None,
    planner: str = REFERENCE_PLANNER,
    out_dir: str | Path | None = None,
    seconds: float | None = None,
    plots: bool = True,
    world: WorldConfig | None = None,
) -> list[RunRecord]:
    """Run the module groups of paper Table 4 with seeds ``0 .. seeds−1``.

    Args:
        scene_name_or_path: a :class:`Scene`, a shipped scene's name or a scene file.
        seeds: runs per group.
        config: base planner parameters; the module flags are set per group.
        processes: worker processes.
        progress: called as ``progress(done, total)`` after every run.
        groups: subset of :data:`ABLATION_GROUPS` (default: all 12, in paper order).
        planner: the planner that reads the module flags.
        out_dir: where to write ``runs.csv``, ``table4.md``, ``config.yaml``, ``ablation.png``.
        seconds: optional wall-time cap per run, s.
        plots: draw ``ablation.png``.
        world: the collision world's settings (default :class:`WorldConfig`).

    Raises:
        ValueError: unknown or repeated group, unknown planner, or anything
            :func:`check_run` rejects (all checked before any run starts).
        RuntimeError: a run failed.
    """
    groups = list(groups) if groups is not None else list(ABLATION_GROUPS)
    if not groups:
        raise ValueError("groups: give at least one ablation group")
    check_unique("groups", groups)
    cfg = config if config is not None else PlannerConfig()
    check_planner_options(planner, cfg, {})  # an unknown name fails here, in make_planner
    wcfg = world if world is not None else WorldConfig()
    configs = {g: ablation_config(g, cfg) for g in groups}
    scene = check_run(
        scene_name_or_path, cfg, wcfg, seeds=seeds, processes=processes, seconds=seconds
    )
    tasks = [
        RunTask(g, planner, s, scene, configs[g], seconds, world=wcfg)
        for g in groups
        for s in range(seeds)
    ]
    t0 = time.perf_counter()
    records = run_tasks(tasks, processes, progress)
    if out_dir is not None:
        out = Path(out_dir)
        meta = {
            "kind": "ablation",
            "scene": scene.name,
            "planner": planner,
            "groups": groups,
            "seeds": seeds,
            "processes": processes,
            "seconds_per_run": seconds,
            "wall_time_s": round(time.perf_counter() - t0, 3),
        }
        _write_common(out, records, cfg, wcfg, meta)
        (out / "table4.md").write_text(table4_markdown(records, groups), "utf-8")
        if plots:
            plot_ablation_bars(records, out / "ablation.png", groups=groups)
    return records


__all__ = [
    "ABLATION_GROUPS",
    "EXPERIMENT_OUTPUTS",
    "ablation_config",
    "check_run",
    "run_ablation_experiment",
    "run_planner_experiment",
]
