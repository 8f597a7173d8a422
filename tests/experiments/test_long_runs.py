"""Long runs lose nothing: rows as they arrive, resume, clean stops, crashing runs (issue #13).

Each behaviour is checked for both runners, the planner experiment and the ablation.
"""

from __future__ import annotations

import csv
import os
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.experiments.tiny import (
    OPEN,
    SMALL,
    SMALL_RUN,
    children,
    is_gone,
    start_script,
    wait_for_rows,
)
from uav_env.experiments.planning import run_ablation_experiment, run_planner_experiment
from uav_env.experiments.records import read_runs, read_runs_csv
from uav_env.experiments.report import write_report
from uav_env.experiments.store import read_manifest
from uav_env.scenario.io import save_scene

SEEDS = 12


def _planners(out: Path | str, **kwargs: Any) -> Any:
    return run_planner_experiment(
        OPEN, ["sleepy", "straight"], seeds=SEEDS // 2, config=SMALL, out_dir=out, plots=False,
        **kwargs,
    )  # fmt: skip


def _ablation(out: Path | str, **kwargs: Any) -> Any:
    return run_ablation_experiment(
        OPEN, seeds=SEEDS // 2, config=SMALL, groups=["A", "A+B"], planner="sleepy",
        out_dir=out, plots=False, **kwargs,
    )  # fmt: skip


RUNNERS: dict[str, Callable[..., Any]] = {"planners": _planners, "ablation": _ablation}
#: the same call in a child process's script
SCRIPTS = {
    "planners": "run_planner_experiment(OPEN, ['sleepy', 'straight'], seeds=6, config=SMALL, "
    "out_dir='out', plots=False, processes=2)",
    "ablation": "run_ablation_experiment(OPEN, seeds=6, config=SMALL, groups=['A', 'A+B'], "
    "planner='sleepy', out_dir='out', plots=False, processes=2)",
}


def _rows(path: Path) -> list[tuple[str, ...]]:
    """The data rows of a CSV file, sorted (order-independent comparison)."""
    with path.open(newline="") as fh:
        return sorted(tuple(row) for row in list(csv.reader(fh))[1:])


def _same_results(a: Path, b: Path) -> None:
    assert _rows(a / "runs.csv") == _rows(b / "runs.csv")
    pa, pb = np.load(a / "paths.npz"), np.load(b / "paths.npz")
    assert sorted(pa.files) == sorted(pb.files) and pa.files
    for name in pa.files:
        np.testing.assert_array_equal(pa[name], pb[name])


@pytest.mark.parametrize("kind", ["planners", "ablation"])
def test_a_run_killed_part_way_and_resumed_equals_an_uninterrupted_one(
    tmp_path: Path, kind: str, registry: None
) -> None:
    proc = start_script(
        tmp_path,
        "from uav_env.experiments.planning import run_ablation_experiment, "
        "run_planner_experiment\n"
        "from tests.experiments.tiny import OPEN, SMALL\n" + SCRIPTS[kind],
    )
    out = tmp_path / "out"
    try:
        wait_for_rows(out / "runs.csv", 3, proc)
        workers = children(proc.pid)
        proc.kill()  # SIGKILL: no chance to clean up
        proc.wait(10)
    finally:
        proc.kill()
    before = len(read_runs_csv(out / "runs.csv"))
    assert 3 <= before < SEEDS
    assert workers and all(_soon(lambda p=p: is_gone(p)) for p in workers)  # died with it
    seen: list[tuple[int, int]] = []
    RUNNERS[kind](out, processes=0, resume=True, progress=lambda d, t: seen.append((d, t)))
    assert seen[0] == (before, SEEDS) and seen[-1] == (SEEDS, SEEDS)
    RUNNERS[kind](tmp_path / "whole", processes=0)
    _same_results(out, tmp_path / "whole")
    assert len(read_manifest(out)["sessions"]) == 2


def _soon(check: Callable[[], bool], timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while not check():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


@pytest.mark.parametrize(
    ("kind", "signum", "group"),
    [("planners", signal.SIGINT, True), ("ablation", signal.SIGTERM, False)],
)
def test_sigint_and_sigterm_stop_cleanly_with_exit_130(
    tmp_path: Path, kind: str, signum: int, group: bool
) -> None:
    save_scene(OPEN, tmp_path / "open.yaml")
    (tmp_path / "small.yaml").write_text(SMALL_RUN.replace("150", "1000"))
    # the ablation runs DASRRT* itself: 1000 iterations make its runs slow enough to stop
    what = ["--planners", "sleepy"] if kind == "planners" else ["--groups", "A", "A+B"]
    argv = [kind, "--scene", "open.yaml", "--config", "small.yaml", "--seeds", "20",
            "--processes", "2", "--name", "x", *what]  # fmt: skip
    body = "from uav_env.cli import experiment\nsys.exit(experiment.main(sys.argv[1:]))"
    proc = start_script(tmp_path, body, *argv, new_session=group)
    out = tmp_path / "runs" / "x"
    try:
        wait_for_rows(out / "runs.csv", 3, proc)
        workers = children(proc.pid)
        if group:  # a terminal's Ctrl-C reaches the whole process group, workers too
            os.killpg(proc.pid, signum)
        else:
            proc.send_signal(signum)
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        proc.kill()
    kept = read_runs_csv(out / "runs.csv")
    total = 20 * (1 if kind == "planners" else 2)
    assert proc.returncode == 130, stderr
    assert stdout.strip().splitlines()[-1] == (
        f"stopped: {len(kept)}/{total} runs kept in runs/x; resume with --resume"
    )
    assert "Traceback" not in stderr and 3 <= len(kept) < total
    left = [p for p in workers if not _soon(lambda p=p: is_gone(p))]
    assert workers and not left, [Path(f"/proc/{p}/cmdline").read_bytes() for p in left]
    assert all(r.solved and not r.failed for r in kept)  # cancelled runs are not failures
    assert read_manifest(out)["definition"]["kind"] == kind


def test_a_resume_with_a_changed_configuration_is_refused_naming_the_key(
    tmp_path: Path, registry: None
) -> None:
    import dataclasses

    out = tmp_path / "p"
    _planners(out, processes=0)
    rows = (out / "runs.csv").read_text()
    bigger = dataclasses.replace(SMALL, n_max=100)
    with pytest.raises(ValueError, match=r"config\.planner\.n_max \(stored 150, given 100\)"):
        run_planner_experiment(
            OPEN, ["sleepy", "straight"], seeds=SEEDS // 2, config=bigger, out_dir=out,
            resume=True,
        )  # fmt: skip
    with pytest.raises(ValueError, match=r"planners \(stored \['sleepy', 'straight'\], given"):
        run_planner_experiment(OPEN, ["sleepy"], seeds=6, config=SMALL, out_dir=out, resume=True)
    assert (out / "runs.csv").read_text() == rows  # nothing touched
    out = tmp_path / "a"
    _ablation(out, processes=0)
    with pytest.raises(ValueError, match=r"seeds \(stored 6, given 7\)"):
        run_ablation_experiment(
            OPEN, seeds=7, config=SMALL, groups=["A", "A+B"], planner="sleepy", out_dir=out,
            resume=True,
        )  # fmt: skip
    with pytest.raises(ValueError, match="resume: needs an out_dir"):
        run_planner_experiment(OPEN, ["sleepy"], seeds=1, config=SMALL, resume=True)


@pytest.mark.parametrize("kind", ["planners", "ablation"])
def test_a_run_that_kills_its_worker_is_one_failed_row(
    tmp_path: Path, kind: str, registry: None
) -> None:
    out = tmp_path / kind
    if kind == "planners":
        records = run_planner_experiment(
            OPEN, ["crashing"], seeds=4, config=SMALL, processes=2, out_dir=out, plots=False
        )
    else:
        records = run_ablation_experiment(
            OPEN, seeds=3, config=SMALL, groups=["A", "A+B"], planner="crashing", out_dir=out,
            processes=2, plots=False,
        )  # fmt: skip
    failed = [(r.label, r.seed, r.failure) for r in records if r.failed]
    reason = "worker exited with code 3 during the run"
    if kind == "planners":
        assert failed == [("crashing", 1, reason)]
        assert "| solved runs | 3/4 (1 failed) |" in (out / "table2.md").read_text()
    else:
        assert failed == [("A", 1, reason), ("A+B", 1, reason)]
        assert "| 1 | A | 2/3 (1 failed) |" in (out / "table4.md").read_text()
    assert all(r.solved for r in records if not r.failed)
    assert read_runs(out) and len(read_runs(out)) == len(records)


def test_a_run_over_the_time_limit_is_one_failed_row(tmp_path: Path, registry: None) -> None:
    records = run_planner_experiment(
        OPEN, ["hanging"], seeds=3, config=SMALL, processes=0, run_timeout=1.0, out_dir=tmp_path,
        plots=False,
    )  # fmt: skip
    assert [r.failure for r in records] == ["", "timed out after 1 s", ""]
    assert not records[1].solved and records[0].solved
    assert "run_timeout_s: 1.0" in (tmp_path / "experiment.yaml").read_text()


def test_a_half_written_last_row_is_dropped_and_its_run_redone(
    tmp_path: Path, registry: None
) -> None:
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    _planners(whole, processes=0)
    _planners(cut, processes=0)
    raw = (cut / "runs.csv").read_bytes()
    (cut / "runs.csv").write_bytes(raw[: len(raw) - 40])  # killed while writing the last row
    assert len(read_runs_csv(cut / "runs.csv")) == SEEDS - 1
    _planners(cut, processes=0, resume=True)
    _same_results(cut, whole)


@pytest.mark.parametrize("kind", ["planners", "ablation"])
def test_the_report_rebuilds_tables_and_pictures_from_the_table(
    tmp_path: Path, kind: str, registry: None
) -> None:
    out = tmp_path / kind
    records = RUNNERS[kind](out, processes=0)
    table = "table2.md" if kind == "planners" else "table4.md"
    text = (out / table).read_text()
    (out / table).unlink()
    (out / "paths.npz").unlink()
    again = write_report(out)
    assert (out / table).read_text() == text
    assert [(r.label, r.seed, r.length) for r in again] == [
        (r.label, r.seed, r.length) for r in records
    ]
    for a, b in zip(again, records, strict=True):
        np.testing.assert_array_equal(a.path, b.path)
    pictures = ["paths_top.png", "paths_3d.png"] if kind == "planners" else ["ablation.png"]
    for name in pictures:
        assert (out / name).is_file()
    # an interrupted run's report covers what was done
    lines = (out / "runs.csv").read_text().splitlines(keepends=True)
    (out / "runs.csv").write_text("".join(lines[:3]))
    assert len(write_report(out, plots=False)) == 2
    with pytest.raises(ValueError, match="not a run folder"):
        write_report(tmp_path)
    manifest = (out / "run.yaml").read_text()
    (out / "run.yaml").write_text(manifest.replace(f"kind: {kind}", "kind: formation"))
    with pytest.raises(ValueError, match="kind: expected planners or ablation, got 'formation'"):
        write_report(out)
