"""Benchmark the experiment runner: the cost of streaming rows, and the kill-and-resume check.

``overhead`` (the default) runs the same planner tasks through
:func:`uav_env.experiments.runner.run_tasks` without a table of record and with one
(``runs.csv`` + ``paths.jsonl``, each row appended and flushed as it finishes), alternating,
``--repeats`` times each, and prints the median wall times and their difference. Streaming
is work of the parent process only, and wall times on a shared machine scatter by more than
the effect, so it also prints the parent's CPU time in each mode, their difference as a
fraction of the runs' planning time, and the appends alone (timed on the run's real rows).

``resume`` is the check of issue 13: an uninterrupted ``uav-formation experiment planners``
run, then the same run killed with SIGKILL after ``--kill-after`` seconds and resumed with
``--resume``; it prints the rows before the kill and after the resume, and whether the two
``runs.csv`` hold the same rows (order-independent, the wall-clock columns ``time`` and
``time_first`` left out) and the same paths.

    python scripts/bench_experiments.py [overhead] [--scene paper_urban] [--seeds 10]
        [--iterations 2000] [--processes 2] [--repeats 3] [--planners rrt_star dasrrt_star]
    python scripts/bench_experiments.py resume --seeds 200 [--kill-after 60] [--out runs/bench]
"""

from __future__ import annotations

import argparse
import csv
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from subprocess import DEVNULL

import numpy as np

from uav_env.cli.checks import HelpFormatter, run_script
from uav_env.config import PlannerConfig
from uav_env.experiments.planner_worker import (
    RunTask,
    describe,
    failed_row,
    run_row,
    task_key,
)
from uav_env.experiments.records import CSV_COLUMNS, MEASURED_COLUMNS, runs_table
from uav_env.experiments.runner import run_tasks
from uav_env.experiments.store import Row
from uav_env.planning import make_planner
from uav_env.scenario.io import get_scene


def _run(
    tasks: list[RunTask], processes: int, folder: Path | None
) -> tuple[float, float, list[Row]]:
    """(wall s, this process's CPU s, rows) of one run of ``tasks``."""
    table = None
    if folder is not None:
        shutil.rmtree(folder, ignore_errors=True)
        table = runs_table(folder)
    t0, c0 = time.perf_counter(), time.process_time()
    rows = run_tasks(
        tasks, run_row, key=task_key, failed=failed_row, describe=describe, table=table,
        processes=processes,
    )  # fmt: skip
    return time.perf_counter() - t0, time.process_time() - c0, rows


def _append_seconds(rows: list[Row], folder: Path, repeats: int = 5) -> float:
    """Median time to append ``rows`` to a fresh table (with their paths), s per row."""
    times = []
    for _ in range(repeats):
        shutil.rmtree(folder, ignore_errors=True)
        table = runs_table(folder)
        with table.appending() as append:
            t0 = time.perf_counter()
            for row in rows:
                append(row)
            times.append((time.perf_counter() - t0) / len(rows))
    return statistics.median(times)


def overhead(args: argparse.Namespace) -> None:
    cfg = PlannerConfig(n_max=args.iterations)
    for name in args.planners:  # an unknown name fails here, in make_planner
        make_planner(name, cfg)
    scene = get_scene(args.scene)
    tasks = [RunTask(p, p, s, scene, cfg) for p in args.planners for s in range(args.seeds)]
    print(
        f"scene {scene.name}, {' '.join(args.planners)}, {args.seeds} seeds each, "
        f"{args.iterations} iterations, {args.processes} processes, {args.repeats} repeats"
    )
    walls: dict[str, list[float]] = {"no table": [], "streamed": []}
    cpus: dict[str, list[float]] = {"no table": [], "streamed": []}
    rows: list[Row] = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "run"
        for _ in range(args.repeats):
            for mode, where in (("no table", None), ("streamed", folder)):
                wall, cpu, rows = _run(tasks, args.processes, where)
                walls[mode].append(wall)
                cpus[mode].append(cpu)
        per_row = _append_seconds(rows, Path(tmp) / "append")
        size = (folder / "runs.csv").stat().st_size + (folder / "paths.jsonl").stat().st_size
    base = statistics.median(walls["no table"])
    runs_s = sum(float(r.values["time"]) for r in rows)  # the workers' planning time, s
    print(
        f"{'mode':<10} {'median wall s':>13} {'min s':>7} {'max s':>7} {'vs no table':>11} "
        f"{'parent cpu s':>12}"
    )
    for mode, xs in walls.items():
        med = statistics.median(xs)
        print(
            f"{mode:<10} {med:>13.2f} {min(xs):>7.2f} {max(xs):>7.2f} "
            f"{100 * (med / base - 1):>+10.1f}% {statistics.median(cpus[mode]):>12.3f}"
        )
    extra = statistics.median(cpus["streamed"]) - statistics.median(cpus["no table"])
    print(
        f"streaming costs the parent {1e3 * extra:+.1f} ms of CPU per experiment "
        f"({100 * extra / runs_s:+.3f} % of the {runs_s:.1f} s the runs planned); one append "
        f"alone {1e6 * per_row:.0f} µs, {size / len(rows) / 1024:.1f} KiB on disk per row"
    )


def _cli(args: argparse.Namespace, name: str, *extra: str) -> list[str]:
    return [
        sys.executable, "-m", "uav_env.cli.experiment", "planners", "--scene", args.scene,
        "--seeds", str(args.seeds), "--processes", str(args.processes), "--planners",
        *args.planners, "--out", str(Path(args.out) / name), *extra,
    ]  # fmt: skip


def _rows(path: Path) -> list[tuple[str, ...]]:
    keep = [i for i, c in enumerate(CSV_COLUMNS) if c not in MEASURED_COLUMNS]
    with path.open(newline="") as fh:
        return sorted(tuple(row[i] for i in keep) for row in list(csv.reader(fh))[1:])


def _count(path: Path) -> int:
    return path.read_bytes().count(b"\n") - 1 if path.is_file() else 0


def resume(args: argparse.Namespace) -> None:
    out = Path(args.out)
    whole, cut = out / "whole", out / "killed"
    t0 = time.perf_counter()
    subprocess.run(_cli(args, "whole"), check=True, stdout=DEVNULL, stderr=DEVNULL)
    t_whole = time.perf_counter() - t0
    proc = subprocess.Popen(_cli(args, "killed"), stdout=DEVNULL, stderr=DEVNULL)
    time.sleep(args.kill_after)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    before = _count(cut / "runs.csv")
    t0 = time.perf_counter()
    subprocess.run(_cli(args, "killed", "--resume"), check=True, stdout=DEVNULL, stderr=DEVNULL)
    t_resume = time.perf_counter() - t0
    after = _count(cut / "runs.csv")
    same_rows = _rows(whole / "runs.csv") == _rows(cut / "runs.csv")
    pa, pb = np.load(whole / "paths.npz"), np.load(cut / "paths.npz")
    same_paths = sorted(pa.files) == sorted(pb.files) and all(
        np.array_equal(pa[k], pb[k]) for k in pa.files
    )
    total = args.seeds * len(args.planners)
    print(f"{total} runs: {' '.join(args.planners)} × {args.seeds} seeds on {args.scene}")
    print(f"uninterrupted run         {t_whole:7.1f} s, {_count(whole / 'runs.csv')} rows")
    print(f"SIGKILL after             {args.kill_after:7.1f} s, {before} rows kept")
    print(f"--resume                  {t_resume:7.1f} s, {after} rows")
    print(f"same rows (no time cols)  {same_rows}")
    print(f"same paths ({len(pa.files)} solved)  {same_paths}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=HelpFormatter)
    ap.add_argument("mode", nargs="?", default="overhead", choices=("overhead", "resume"))
    ap.add_argument("--scene", default="paper_urban", help="shipped scene name or file")
    ap.add_argument("--planners", nargs="+", default=["rrt_star", "dasrrt_star"], help="names")
    ap.add_argument("--seeds", type=int, default=10, help="runs per planner")
    ap.add_argument("--iterations", type=int, default=2000, help="overhead: iterations per run")
    ap.add_argument("--processes", type=int, default=2, help="worker processes")
    ap.add_argument("--repeats", type=int, default=3, help="overhead: runs of each mode")
    ap.add_argument("--kill-after", type=float, default=60.0, help="resume: seconds, then kill")
    ap.add_argument("--out", default="runs/bench_experiments", help="resume: runs folder")
    args = ap.parse_args(argv)
    if args.seeds < 1 or args.repeats < 1 or args.processes < 1:
        ap.error("--seeds, --repeats and --processes: must be ≥ 1")
    try:
        (overhead if args.mode == "overhead" else resume)(args)
    except ValueError as exc:
        ap.error(str(exc))


if __name__ == "__main__":
    raise SystemExit(run_script(main))
