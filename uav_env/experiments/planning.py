"""Monte Carlo planner experiments: paper Tables 2–4 (comparison, p-values, ablation).

:func:`run_planner_experiment` runs every (planner, seed) pair in worker processes (each
worker builds its own :class:`~uav_env.sim.world.World` from the scene: a World owns a PyBullet
client and is never shared), checks every reported path against the world, and optionally
writes under ``out_dir``:

- ``runs.csv`` — one row per run (:data:`CSV_COLUMNS`);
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
``collision_free = False``), never a reported path. OMPL planners seed a process-global RNG
that can be set once per process, so they always run in fresh worker processes
(``maxtasksperchild=1``).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import math
import multiprocessing
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml
from scipy import stats

from uav_env.config import (
    Config,
    PlannerConfig,
    WorldConfig,
    override,
    read_mapping,
    save_config,
)
from uav_env.planning import make_planner
from uav_env.planning.base import Budget, PlanningProblem
from uav_env.planning.metrics import check_path, path_metrics
from uav_env.scenario.scene import Scene

FloatArray = npt.NDArray[np.float64]
ProgressCallback = Callable[[int, int], None]  # (runs done, runs in total)

REFERENCE_PLANNER = "dasrrt_star"
CONFIDENCE = 0.95

# metric field -> (table heading, unit)
METRICS: dict[str, tuple[str, str]] = {
    "length": ("path length", "m"),
    "nodes": ("nodes", ""),
    "time": ("solution time", "s"),
    "time_first": ("time to first solution", "s"),
    "mean_curvature": ("mean curvature", "1/m"),
    "max_turn_deg": ("max turning angle", "°"),
    "mean_curvature_resampled": ("mean curvature (1 m resampled)", "1/m"),
    "max_turn_deg_resampled": ("max turning angle (1 m resampled)", "°"),
}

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


@dataclass(frozen=True)
class RunRecord:
    """One (planner, seed) run. Metrics are ``nan`` for unsolved runs.

    Attributes:
        label: the row name in the tables (the planner name, or the ablation group).
        planner: the registry name of the planner.
        seed: the seed of the run's ``numpy.random.Generator``.
        solved: a path was found and it is collision-free.
        collision_free: the reported path passed :func:`~uav_env.planning.metrics.check_path`
            (False when no path was reported).
        length: path length, m.
        nodes: live tree size at the end.
        waypoints: waypoints of the reported path.
        iterations: iterations (samples for BIT*) run.
        time: total planning time including post-processing, s.
        time_first: time to the first solution, s.
        mean_curvature: mean Menger curvature of the reported path, 1/m.
        max_turn_deg: largest turning angle of the reported path, degrees.
        mean_curvature_resampled: the same on the path resampled every 1 m, 1/m.
        max_turn_deg_resampled: the same on the resampled path, degrees.
        path: (K, 3) the reported path, m (empty if unsolved); not written to the CSV.
    """

    label: str
    planner: str
    seed: int
    solved: bool
    collision_free: bool
    length: float
    nodes: int
    waypoints: int
    iterations: int
    time: float
    time_first: float
    mean_curvature: float
    max_turn_deg: float
    mean_curvature_resampled: float
    max_turn_deg_resampled: float
    path: FloatArray = field(default_factory=lambda: np.zeros((0, 3)), compare=False, repr=False)


CSV_COLUMNS: tuple[str, ...] = tuple(
    f.name for f in dataclasses.fields(RunRecord) if f.name != "path"
)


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


@dataclass(frozen=True)
class Summary:
    """Sample statistics of one metric: mean, std (ddof = 1), t-based confidence interval."""

    n: int
    mean: float
    std: float
    ci_low: float
    ci_high: float


# ------------------------------------------------------------------------------ statistics


def summarize(values: Iterable[float], confidence: float = CONFIDENCE) -> Summary:
    """Mean, sample std and the two-sided Student-t confidence interval of the mean.

    ``CI = mean ± t_{(1+confidence)/2, n−1} · std / √n``. Non-finite values (unsolved runs)
    are left out. With n = 1 the std and the interval are ``nan``; with n = 0 everything is.

    Raises:
        ValueError: ``confidence`` outside (0, 1).
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence: must be in (0, 1), got {confidence}")
    x = np.asarray([v for v in values if math.isfinite(v)], dtype=np.float64)
    n = len(x)
    nan = math.nan
    if n == 0:
        return Summary(0, nan, nan, nan, nan)
    mean = float(x.mean())
    if n == 1:
        return Summary(1, mean, nan, nan, nan)
    std = float(x.std(ddof=1))
    half = float(stats.t.ppf(0.5 + 0.5 * confidence, n - 1)) * std / math.sqrt(n)
    return Summary(n, mean, std, mean - half, mean + half)


def welch_p_value(a: Iterable[float], b: Iterable[float]) -> float:
    """Two-sided Welch t-test p-value (``scipy.stats.ttest_ind(equal_var=False)``).

    Non-finite values are left out; ``nan`` when either side has fewer than two values.
    When both samples are constant (the t statistic is undefined) the limit is returned:
    1.0 for the same constant (no difference, e.g. ablation groups whose paths are
    identical), 0.0 for different ones.
    """
    x = np.asarray([v for v in a if math.isfinite(v)], dtype=np.float64)
    y = np.asarray([v for v in b if math.isfinite(v)], dtype=np.float64)
    if len(x) < 2 or len(y) < 2:
        return math.nan
    if np.ptp(x) == 0 and np.ptp(y) == 0:
        return 0.0 if x[0] != y[0] else 1.0
    return float(stats.ttest_ind(x, y, equal_var=False).pvalue)


def _by_label(records: Sequence[RunRecord]) -> dict[str, list[RunRecord]]:
    out: dict[str, list[RunRecord]] = {}
    for r in records:
        out.setdefault(r.label, []).append(r)
    return out


def _values(records: Sequence[RunRecord], metric: str) -> list[float]:
    return [float(getattr(r, metric)) for r in records if r.solved]


def _fmt(x: float) -> str:
    """Four significant-ish digits with a fixed number of decimals per magnitude."""
    if not math.isfinite(x):
        return "–"
    a = abs(x)
    if a == 0:
        return "0"
    if a < 1e-2 or a >= 1e5:
        return f"{x:.3g}"
    return f"{x:.3f}" if a < 10 else f"{x:.2f}" if a < 1000 else f"{x:.1f}"


def _fmt_p(p: float) -> str:
    if not math.isfinite(p):
        return "–"
    return f"{p:.3g}" if p >= 1e-3 else f"{p:.2e}"


def _heading(metric: str) -> str:
    name, unit = METRICS[metric]
    return f"{name} ({unit})" if unit else name


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def table2_markdown(records: Sequence[RunRecord], labels: Sequence[str] | None = None) -> str:
    """Paper Table 2: per metric (rows) and planner (columns) ``mean ± std [95 % CI]``.

    Statistics are over solved runs; the first row counts them.
    """
    groups = _by_label(records)
    labels = list(labels) if labels is not None else list(groups)
    rows = [
        ["solved runs"]
        + [
            f"{sum(r.solved for r in groups.get(lb, []))}/{len(groups.get(lb, []))}"
            for lb in labels
        ]
    ]
    for metric in METRICS:
        row = [_heading(metric)]
        for lb in labels:
            s = summarize(_values(groups.get(lb, []), metric))
            row.append(f"{_fmt(s.mean)} ± {_fmt(s.std)} [{_fmt(s.ci_low)}, {_fmt(s.ci_high)}]")
        rows.append(row)
    title = "Mean ± std [95 % confidence interval] over solved runs (paper Table 2).\n\n"
    return title + _md_table(["metric", *labels], rows)


def table3_markdown(
    records: Sequence[RunRecord],
    reference: str = REFERENCE_PLANNER,
    labels: Sequence[str] | None = None,
) -> str:
    """Paper Table 3: Welch t-test p-values of ``reference`` vs every other label, per metric.

    Raises:
        ValueError: ``reference`` has no run in ``records``.
    """
    groups = _by_label(records)
    if reference not in groups:
        raise ValueError(f"reference planner {reference!r}: no runs (have {', '.join(groups)})")
    labels = [lb for lb in (labels if labels is not None else groups) if lb != reference]
    ref = groups[reference]
    rows = []
    for lb in labels:
        rows.append(
            [lb]
            + [
                _fmt_p(welch_p_value(_values(ref, m), _values(groups.get(lb, []), m)))
                for m in METRICS
            ]
        )
    title = f"Welch t-test p-values, {reference} vs each planner (paper Table 3).\n\n"
    return title + _md_table(["planner", *(_heading(m) for m in METRICS)], rows)


def table4_markdown(records: Sequence[RunRecord], groups: Sequence[str] | None = None) -> str:
    """Paper Table 4: per ablation group (rows) and metric (columns) ``mean ± std``."""
    by = _by_label(records)
    groups = list(groups) if groups is not None else list(by)
    rows = []
    for i, g in enumerate(groups, start=1):
        runs = by.get(g, [])
        row = [str(i), g, f"{sum(r.solved for r in runs)}/{len(runs)}"]
        for metric in METRICS:
            s = summarize(_values(runs, metric))
            row.append(f"{_fmt(s.mean)} ± {_fmt(s.std)}")
        rows.append(row)
    title = "Ablation: mean ± std over solved runs (paper Table 4).\n\n"
    return title + _md_table(["group", "modules", "solved", *(_heading(m) for m in METRICS)], rows)


def write_runs_csv(records: Sequence[RunRecord], path: str | Path) -> Path:
    """Write one row per run with :data:`CSV_COLUMNS` (``nan`` for undefined metrics)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(CSV_COLUMNS)
        for r in records:
            writer.writerow([getattr(r, c) for c in CSV_COLUMNS])
    return path


def read_runs_csv(path: str | Path) -> list[RunRecord]:
    """Read a ``runs.csv`` written by :func:`write_runs_csv` (paths are not stored).

    Raises:
        ValueError: the header does not match :data:`CSV_COLUMNS` (the message names the file).
    """
    path = Path(path)
    with path.open(newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = tuple(next(reader, ()))
        if header != CSV_COLUMNS:
            raise ValueError(f"{path}: unexpected columns {list(header)}")
        out = []
        types = {f.name: f.type for f in dataclasses.fields(RunRecord)}
        for row in reader:
            values: dict[str, Any] = {}
            for c, v in zip(CSV_COLUMNS, row, strict=True):
                t = types[c]
                values[c] = (
                    (v == "True")
                    if t == "bool"
                    else int(v)
                    if t == "int"
                    else (float(v) if t == "float" else v)
                )
            out.append(RunRecord(**values))
    return out


# ---------------------------------------------------------------------------------- workers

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
    _check_processes(processes)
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


# ------------------------------------------------------------------------------ experiments


def _scene(scene: Scene | str | Path) -> Scene:
    if isinstance(scene, Scene):
        return scene
    from uav_env.scenario.io import get_scene

    return get_scene(scene)


def _check_seeds(seeds: int) -> None:
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ValueError(f"seeds: must be an integer ≥ 1, got {seeds!r}")


def _check_processes(processes: int) -> None:
    if isinstance(processes, bool) or not isinstance(processes, int) or processes < 0:
        raise ValueError(f"processes: must be an integer ≥ 0, got {processes!r}")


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
    _check_processes(processes)
    cfg = config if config is not None else PlannerConfig()
    Budget(iterations=cfg.n_max, seconds=seconds)
    scene = _scene(scene_name_or_path)
    with World(scene, world) as w:
        PlanningProblem.from_world(w, goal_tolerance=cfg.eps_goal, margin=cfg.delta_safe).validate()
    return scene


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


def check_output_dir(path: str | Path) -> Path:
    """``path`` as a :class:`Path`, checked usable as an output folder (it may not exist yet).

    Raises:
        ValueError: ``path`` exists and is not a folder.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{out}: exists and is not a folder")
    return out


def check_unique(what: str, names: Sequence[str]) -> None:
    """Raise ``ValueError`` naming ``what`` if ``names`` repeats one."""
    if len(set(names)) != len(names):
        raise ValueError(f"{what}: repeated names in {' '.join(names)}")


def prepare_output_dir(path: str | Path, outputs: Iterable[str]) -> Path:
    """Create the folder ``path`` and delete the files named in ``outputs`` from an earlier run.

    Only those files are touched: anything else in the folder stays.

    Raises:
        ValueError: ``path`` exists and is not a folder.
    """
    out = check_output_dir(path)
    out.mkdir(parents=True, exist_ok=True)
    for name in outputs:
        (out / name).unlink(missing_ok=True)
    return out


def first_paths(records: Sequence[RunRecord]) -> dict[str, FloatArray]:
    """The first solved path of every label (lowest seed), in label order."""
    out: dict[str, FloatArray] = {}
    for r in sorted(records, key=lambda r: r.seed):
        if r.solved and r.label not in out:
            out[r.label] = r.path
    order = list(dict.fromkeys(r.label for r in records))
    return {lb: out[lb] for lb in order if lb in out}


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
            :func:`parse_planner_options`); recorded in ``experiment.yaml``.
        world: the collision world's settings (default :class:`WorldConfig`).

    Returns:
        One record per run, grouped by planner in the given order, seeds ascending.

    Raises:
        ValueError: no planners, an unknown or repeated planner name, options for a
            planner not in the run or options that planner rejects, or anything
            :func:`check_run` rejects (all checked before any run starts).
        RuntimeError: a run failed.
    """
    from uav_env.planning import PLANNERS

    if not planners:
        raise ValueError("planners: give at least one planner")
    for name in planners:
        if name not in PLANNERS:
            raise ValueError(f"planner {name!r}: unknown (known: {', '.join(sorted(PLANNERS))})")
    check_unique("planners", planners)
    cfg = config if config is not None else PlannerConfig()
    wcfg = world if world is not None else WorldConfig()
    opts = {name: dict(o) for name, o in (options or {}).items()}
    for name, o in opts.items():
        if name not in planners:
            raise ValueError(f"options: planner {name!r} is not in this run ({list(planners)})")
        check_planner_options(name, cfg, o)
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
            from uav_env.experiments.plots import plot_paths_3d, plot_paths_top

            paths = first_paths(records)
            plot_paths_top(scene, paths, out / "paths_top.png")
            plot_paths_3d(scene, paths, out / "paths_3d.png")
    return records


def check_planner_options(name: str, config: PlannerConfig, options: Mapping[str, Any]) -> None:
    """Build planner ``name`` once with ``options``: ``ValueError`` if it rejects them.

    Raises:
        ValueError: an unknown planner, an option the planner does not have or a bad value
            (the message names the option).
    """
    if "config" in options:
        raise ValueError(f"{name}: config: not an option (the run file's planner: group sets it)")
    try:
        make_planner(name, config, **options)
    except TypeError as exc:  # e.g. a positional parameter given twice
        raise ValueError(f"{name}: {exc}") from None


def load_run_config(path: str | Path | None) -> tuple[Config, dict[str, dict[str, Any]]]:
    """A run's YAML/JSON file: the :class:`Config` groups and an optional ``planner_options``.

    ``planner_options`` maps a planner name to keyword options of :func:`make_planner` (the
    comparison planners' own parameters)::

        planner: {n_max: 5000}
        planner_options:
          rrt_star_apf: {k_apf: 2.0}
          bit_star: {batch_size: 100}

    Args:
        path: the file, or ``None`` for the defaults and no options.

    Returns:
        (the configuration, the options by planner name).

    Raises:
        ValueError: anything :func:`uav_env.config.load_config` rejects, a ``planner_options``
            that is not a mapping of mappings, an unknown planner or an option it rejects;
            the message names the file and the key.
    """
    from uav_env.planning import PLANNERS

    if path is None:
        return Config(), {}
    data = read_mapping(path)
    raw = data.pop("planner_options", None)
    raw = {} if raw is None else raw
    if not isinstance(raw, Mapping) or not all(isinstance(v, Mapping) for v in raw.values()):
        raise ValueError(f"{path}: planner_options: expected planner name -> mapping of options")
    cfg = override(Config(), data, where=f"{path}: ")
    options = {str(name): dict(opts) for name, opts in raw.items()}
    for name, opts in options.items():
        where = f"{path}: planner_options.{name}"
        if name not in PLANNERS:
            raise ValueError(f"{where}: unknown planner (known: {', '.join(sorted(PLANNERS))})")
        try:
            check_planner_options(name, cfg.planner, opts)
        except ValueError as exc:
            message = str(exc).removeprefix(f"{name}: ")  # the planner is named already
            raise ValueError(f"{where}: {message}") from None
    return cfg, options


def merge_planner_options(
    *layers: Mapping[str, Mapping[str, Any]],
) -> dict[str, dict[str, Any]]:
    """Options by planner name, later layers winning key by key (file, then command line)."""
    out: dict[str, dict[str, Any]] = {}
    for layer in layers:
        for name, opts in layer.items():
            out.setdefault(name, {}).update(opts)
    return out


def resolve_run(
    path: str | Path | None, planners: Sequence[str], option_items: Sequence[str]
) -> tuple[Config, dict[str, dict[str, Any]]]:
    """The configuration and per-planner options of a command-line run.

    The run file's ``planner_options`` for the planners in ``planners`` (a shared file may
    hold others), overridden key by key by ``PLANNER.OPTION=VALUE`` items, each planner's set
    checked with :func:`check_planner_options`.

    Raises:
        ValueError: a bad run file or item, an item for a planner not in ``planners``, or an
            option a planner rejects.
    """
    cfg, file_options = load_run_config(path)
    cli = parse_planner_options(option_items)
    for name in cli:
        if name not in planners:
            raise ValueError(f"--option: planner {name!r} is not in this run ({list(planners)})")
    used = {name: opts for name, opts in file_options.items() if name in planners}
    options = merge_planner_options(used, cli)
    for name, opts in options.items():
        check_planner_options(name, cfg.planner, opts)
    return cfg, options


def parse_planner_options(items: Sequence[str]) -> dict[str, dict[str, Any]]:
    """``["rrt_star_apf.k_apf=2.0", ...]`` → ``{"rrt_star_apf": {"k_apf": 2.0}}``.

    Values are read as YAML scalars (``2.0``, ``true``, ``resample``; ``1e3`` as a number). The
    planner and the option are checked by :func:`check_planner_options`, not here.

    Raises:
        ValueError: an item not of the form ``PLANNER.OPTION=VALUE``, or a repeated option;
            the message names the item.
    """
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, eq, raw = item.partition("=")
        name, dot, option = key.strip().partition(".")
        if not (eq and dot and name and option):
            raise ValueError(f"planner option {item!r}: expected PLANNER.OPTION=VALUE")
        if option in out.get(name, {}):
            raise ValueError(f"planner option {item!r}: {name}.{option} given twice")
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError as exc:
            raise ValueError(f"planner option {item!r}: cannot read the value ({exc})") from exc
        if isinstance(value, str):  # YAML 1.1 reads 1e3 as a string
            with contextlib.suppress(ValueError):
                value = float(value)
        out.setdefault(name, {})[option] = value
    return out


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
    from uav_env.planning import PLANNERS

    groups = list(groups) if groups is not None else list(ABLATION_GROUPS)
    if not groups:
        raise ValueError("groups: give at least one ablation group")
    check_unique("groups", groups)
    if planner not in PLANNERS:
        raise ValueError(f"planner {planner!r}: unknown (known: {', '.join(sorted(PLANNERS))})")
    cfg = config if config is not None else PlannerConfig()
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
            from uav_env.experiments.plots import plot_ablation_bars

            plot_ablation_bars(records, out / "ablation.png", groups=groups)
    return records


__all__ = [
    "ABLATION_GROUPS",
    "CSV_COLUMNS",
    "EXPERIMENT_OUTPUTS",
    "METRICS",
    "RunRecord",
    "RunTask",
    "Summary",
    "ablation_config",
    "check_output_dir",
    "check_planner_options",
    "check_run",
    "check_unique",
    "first_paths",
    "load_run_config",
    "merge_planner_options",
    "parse_planner_options",
    "prepare_output_dir",
    "read_runs_csv",
    "resolve_run",
    "run_ablation_experiment",
    "run_planner_experiment",
    "run_task",
    "run_tasks",
    "summarize",
    "table2_markdown",
    "table3_markdown",
    "table4_markdown",
    "welch_p_value",
    "write_runs_csv",
]
