"""Monte Carlo planner experiments: paper Tables 2–4 (comparison, p-values, ablation).

:func:`run_planner_experiment` runs every (planner, seed) pair in worker processes
(:mod:`uav_env.experiments.runner`; one run is
:func:`~uav_env.experiments.planner_worker.run_row`), checks every reported path against the
world, and optionally writes under ``out_dir``:

- before the first run: ``run.yaml`` — the experiment's definition (scene digest, planners,
  seeds, configuration) and the code version, checked on resume; ``scene.yaml``;
  ``config.yaml`` — the resolved configuration, its ``planner``, ``planner_options`` and
  ``world`` groups (loadable with :func:`uav_env.config.load_config`); ``experiment.yaml`` —
  scene, planners, seeds, code version, and at the end the wall time. ``run.yaml`` and
  ``experiment.yaml`` record, under ``planner_options``, the groups of the planners that ran
  (:func:`option_groups`);
- as each run finishes: its row of ``runs.csv``
  (:data:`~uav_env.experiments.records.CSV_COLUMNS`, completion order) and its path in
  ``paths.jsonl`` — the table of record, flushed at once;
- at the end, derived from the table (:func:`~uav_env.experiments.report.write_report`,
  which rebuilds them at any time, also of an interrupted run): ``table2.md`` — mean, std
  and 95 % confidence interval of each metric per planner (solved runs only; the success
  and failure counts are the first row), like paper Table 2; ``table3.md`` — Welch t-test
  p-values of the reference planner (DASRRT*) against every other planner for each metric,
  like paper Table 3; ``paths.npz`` — every solved path, keyed ``<label>__seed<k>``;
  ``paths_top.png`` / ``paths_3d.png`` — the first solved path of every planner.

Everything is checked before the first run (:func:`check_run`). A re-run into the same
folder replaces every file of :data:`EXPERIMENT_OUTPUTS` (and leaves other files alone), so
no earlier run's table stays beside the new results; with ``resume=True`` it runs only the
runs missing from ``runs.csv`` and refuses a changed definition, naming the differing keys.
A run whose worker process dies or that exceeds ``run_timeout`` is one failed row
(:attr:`~uav_env.experiments.records.RunRecord.failure`); Ctrl-C raises
:class:`~uav_env.experiments.runner.Interrupted` with everything finished kept.

:func:`run_ablation_experiment` does the same for the 12 module groups of paper Table 4
(:data:`ABLATION_GROUPS`, planner ``dasrrt_star``) and writes ``table4.md`` and
``ablation.png``.

A run whose reported path collides is an unsolved run (``solved = False``,
``collision_free = False``), never a reported path.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from uav_env.config import (
    Config,
    PlannerConfig,
    PlannerOptions,
    WorldConfig,
    save_config,
    to_dict,
)
from uav_env.experiments.planner_worker import (
    RunTask,
    describe,
    failed_row,
    run_row,
    task_key,
    use_planners,
)
from uav_env.experiments.records import (
    RunRecord,
    record_from_row,
    runs_table,
)
from uav_env.experiments.report import REPORT_OUTPUTS, write_report
from uav_env.experiments.runfiles import check_unique
from uav_env.experiments.runner import (
    ProgressCallback,
    check_processes,
    check_run_timeout,
    run_tasks,
)
from uav_env.experiments.store import read_manifest, start_run
from uav_env.experiments.tables import (
    REFERENCE_PLANNER,
)
from uav_env.planning import OPTION_GROUPS, PLANNERS, make_planner
from uav_env.planning.base import Budget, PlanningProblem
from uav_env.scenario.reachability import require_reachable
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
    "paths.jsonl",
    "run.yaml",
    "scene.yaml",
    "config.yaml",
    "experiment.yaml",
    *REPORT_OUTPUTS,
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
    run_timeout: float | None = None,
) -> Scene:
    """Check an experiment's settings before any run starts, and return its scene.

    Checks ``seeds`` (integer ≥ 1), ``processes`` (integer ≥ 0), ``run_timeout`` (``None`` or
    > 0 s), the budget (``config.n_max`` and ``seconds``, :class:`Budget`), the scene (a
    shipped name or a file) and the planning
    problem its mission makes with ``config``'s ε_goal and δ_safe
    (:meth:`PlanningProblem.validate`: start and goal inside the bounds and clear by the
    margin), and that the static obstacles do not close the goal off from the start at δ_safe
    (:func:`~uav_env.scenario.reachability.require_reachable`).

    Raises:
        ValueError: the first thing that is wrong, named (``seeds: …``, ``budget.seconds: …``,
            the scene file and field, ``problem.start: … is in collision …``, ``scene 'x':
            the goal cannot be reached from the start at margin 0.8 m …``).
    """
    from uav_env.sim.world import World

    _check_seeds(seeds)
    check_processes(processes)
    check_run_timeout(run_timeout)
    cfg = config if config is not None else PlannerConfig()
    Budget(iterations=cfg.n_max, seconds=seconds)
    scene = _scene(scene_name_or_path)
    with World(scene, world) as w:
        PlanningProblem.from_world(w, goal_tolerance=cfg.eps_goal, margin=cfg.delta_safe).validate()
    require_reachable(scene, cfg.delta_safe)  # no run spends its budget on a closed-off goal
    return scene


def option_groups(planners: Sequence[str]) -> tuple[str, ...]:
    """The groups of ``planner_options`` that ``planners`` use, in order of first use (the
    four ``ompl_*`` planners share ``ompl``; ``rrt_star`` and ``dasrrt_star`` use none)."""
    groups = (OPTION_GROUPS[name][0] for name in planners if name in OPTION_GROUPS)
    return tuple(dict.fromkeys(groups))


def _check_planners(
    planners: Sequence[str], config: PlannerConfig, options: PlannerOptions
) -> None:
    """Build every planner once, so an unknown name (the registry's own check in
    :func:`make_planner`), a planner that rejects its settings or a missing optional
    dependency fails before any run."""
    if not isinstance(options, PlannerOptions):
        raise ValueError(f"options: expected a PlannerOptions, got {type(options).__name__}")
    for name in planners:
        make_planner(name, config, options=options)


def _scene_digest(scene: Scene) -> str:
    from uav_env.scenario.io import scene_to_dict

    text = json.dumps(scene_to_dict(scene), sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _execute(
    tasks: Sequence[RunTask],
    config: Config,
    definition: Mapping[str, Any],
    meta: Mapping[str, Any],
    *,
    out_dir: str | Path | None,
    resume: bool,
    processes: int,
    run_timeout: float | None,
    progress: ProgressCallback | None,
    plots: bool,
) -> list[RunRecord]:
    """Run ``tasks`` (streaming them to ``out_dir``'s table of record) and write the report.

    ``config`` is the experiment's resolved configuration (``config.yaml``): the base planner
    settings, before an ablation group sets its module switches.
    """
    table = None
    out = None
    meta = dict(meta)
    if out_dir is not None:
        from uav_env.scenario.io import save_scene

        out = start_run(out_dir, definition, resume=resume, outputs=EXPERIMENT_OUTPUTS)
        meta["code_version"] = read_manifest(out)["sessions"][-1]["code_version"]
        save_scene(tasks[0].scene, out / "scene.yaml")
        save_config(config, out / "config.yaml")
        _write_meta(out, {**meta, "wall_time_s": None})
        table = runs_table(out)
    elif resume:
        raise ValueError("resume: needs an out_dir to resume from")
    t0 = time.perf_counter()
    rows = run_tasks(
        tasks,
        run_row,
        key=task_key,
        failed=failed_row,
        describe=describe,
        table=table,
        processes=processes,
        run_timeout=run_timeout,
        fresh_processes=any(t.planner.startswith("ompl_") for t in tasks),
        initializer=use_planners,
        initargs=({t.planner: PLANNERS[t.planner] for t in tasks},),
        progress=progress,
    )
    if out is not None:
        _write_meta(out, {**meta, "wall_time_s": round(time.perf_counter() - t0, 3)})
        write_report(out, plots=plots)
    return [record_from_row(r) for r in rows]


def _write_meta(out: Path, meta: Mapping[str, Any]) -> None:
    (out / "experiment.yaml").write_text(yaml.safe_dump(dict(meta), sort_keys=False), "utf-8")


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
    options: PlannerOptions | None = None,
    world: WorldConfig | None = None,
    resume: bool = False,
    run_timeout: float | None = None,
) -> list[RunRecord]:
    """Run every planner with seeds ``0 .. seeds−1`` (paper Tables 2–3).

    Args:
        scene_name_or_path: a :class:`Scene`, a shipped scene's name or a scene file.
        planners: registry names (:data:`uav_env.planning.PLANNERS`).
        seeds: runs per planner.
        config: planner parameters (default: the paper's).
        processes: worker processes (≤ 1: in this process, unless OMPL is involved).
        progress: called as ``progress(done, total)`` after every run (and at the start with
            the runs a resume keeps).
        out_dir: where to write the CSV, the tables, the config and the pictures (nothing is
            written when ``None``).
        reference: the planner the p-values of ``table3.md`` compare against (the table is
            skipped when it is not among ``planners``).
        seconds: optional wall-time cap per run, s.
        plots: draw ``paths_top.png`` and ``paths_3d.png``.
        options: the comparison planners' own parameters (``planner_options`` group; default
            the paper's); each planner takes its group (:data:`OPTION_GROUPS`), and the
            groups of ``planners`` are recorded in ``run.yaml`` and ``experiment.yaml``.
        world: the collision world's settings (default :class:`WorldConfig`).
        resume: keep the runs already in ``out_dir``'s ``runs.csv`` and run the others.
        run_timeout: a run's wall-time limit, s; a run over it is killed and recorded as
            failed (runs then go to worker processes even with ``processes ≤ 1``).

    Returns:
        One record per run, grouped by planner in the given order, seeds ascending.

    Raises:
        ValueError: no planners, an unknown or repeated planner name, ``options`` not a
            :class:`PlannerOptions`, anything :func:`check_run` rejects, or a resume whose
            stored definition differs (all checked before any run starts).
        RuntimeError: a run raised (the runs finished are kept in ``runs.csv``).
        Interrupted: Ctrl-C (the runs finished are kept in ``runs.csv``).
    """
    if not planners:
        raise ValueError("planners: give at least one planner")
    check_unique("planners", planners)
    cfg = config if config is not None else PlannerConfig()
    wcfg = world if world is not None else WorldConfig()
    opts = options if options is not None else PlannerOptions()
    _check_planners(planners, cfg, opts)
    scene = check_run(
        scene_name_or_path, cfg, wcfg, seeds=seeds, processes=processes, seconds=seconds,
        run_timeout=run_timeout,
    )  # fmt: skip
    tasks = [
        RunTask(p, p, s, scene, cfg, seconds, options=opts, world=wcfg)
        for p in planners
        for s in range(seeds)
    ]
    common = {"scene": scene.name, "planners": list(planners), "seeds": seeds}
    used = {group: to_dict(getattr(opts, group)) for group in option_groups(planners)}
    definition = {
        "kind": "planners",
        **common,
        "scene_sha256": _scene_digest(scene),
        "reference": reference,
        "seconds_per_run": seconds,
        "planner_options": used,
        "config": {"planner": to_dict(cfg), "world": to_dict(wcfg)},
    }
    meta = {
        "kind": "planners",
        **common,
        "processes": processes,
        "seconds_per_run": seconds,
        "run_timeout_s": run_timeout,
        "planner_options": used,
    }
    resolved = Config(planner=cfg, planner_options=opts, world=wcfg)
    return _execute(
        tasks, resolved, definition, meta, out_dir=out_dir, resume=resume, processes=processes,
        run_timeout=run_timeout, progress=progress, plots=plots,
    )  # fmt: skip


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
    resume: bool = False,
    run_timeout: float | None = None,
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
        resume: keep the runs already in ``out_dir``'s ``runs.csv`` and run the others.
        run_timeout: a run's wall-time limit, s (as in :func:`run_planner_experiment`).

    Raises:
        ValueError: unknown or repeated group, unknown planner, anything :func:`check_run`
            rejects, or a resume whose stored definition differs (all checked before any
            run starts).
        RuntimeError: a run raised (the runs finished are kept in ``runs.csv``).
        Interrupted: Ctrl-C (the runs finished are kept in ``runs.csv``).
    """
    groups = list(groups) if groups is not None else list(ABLATION_GROUPS)
    if not groups:
        raise ValueError("groups: give at least one ablation group")
    check_unique("groups", groups)
    cfg = config if config is not None else PlannerConfig()
    _check_planners([planner], cfg, PlannerOptions())
    wcfg = world if world is not None else WorldConfig()
    configs = {g: ablation_config(g, cfg) for g in groups}
    scene = check_run(
        scene_name_or_path, cfg, wcfg, seeds=seeds, processes=processes, seconds=seconds,
        run_timeout=run_timeout,
    )  # fmt: skip
    tasks = [
        RunTask(g, planner, s, scene, configs[g], seconds, world=wcfg)
        for g in groups
        for s in range(seeds)
    ]
    common = {"scene": scene.name, "planner": planner, "groups": groups, "seeds": seeds}
    definition = {
        "kind": "ablation",
        **common,
        "scene_sha256": _scene_digest(scene),
        "seconds_per_run": seconds,
        "config": {"planner": to_dict(cfg), "world": to_dict(wcfg)},
    }
    meta = {
        "kind": "ablation",
        **common,
        "processes": processes,
        "seconds_per_run": seconds,
        "run_timeout_s": run_timeout,
    }
    return _execute(
        tasks, Config(planner=cfg, world=wcfg), definition, meta, out_dir=out_dir,
        resume=resume, processes=processes, run_timeout=run_timeout, progress=progress,
        plots=plots,
    )  # fmt: skip


__all__ = [
    "ABLATION_GROUPS",
    "EXPERIMENT_OUTPUTS",
    "ablation_config",
    "check_run",
    "option_groups",
    "run_ablation_experiment",
    "run_planner_experiment",
]
