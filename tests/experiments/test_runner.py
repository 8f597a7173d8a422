"""The generic runner: streaming, resume, crashing and hanging workers, Ctrl-C, errors."""

from __future__ import annotations

import math
import multiprocessing
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.experiments.tiny import TOY_COLUMNS, Toy, toy_failed, toy_key, toy_worker
from uav_env.experiments.runner import Interrupted, run_tasks
from uav_env.experiments.store import RecordTable, Row


def _table(tmp_path: Path) -> RecordTable:
    return RecordTable(
        tmp_path / "runs.csv", TOY_COLUMNS, ("name", "seed"), arrays_path=tmp_path / "x.jsonl"
    )


def _run(tasks: list[Toy], **kwargs: Any) -> list[Row]:
    return run_tasks(tasks, toy_worker, key=toy_key, failed=toy_failed, **kwargs)


def _by_seed(rows: list[Row]) -> dict[str, dict[str, Any]]:
    return {r.values["seed"]: dict(r.values) for r in rows}


def test_rows_stream_to_the_table_in_any_order_and_return_in_task_order(tmp_path: Path) -> None:
    # run 0 waits until the other three are stored (no timing: a file the progress callback
    # makes after the third row), so it is certainly the last to finish
    three = tmp_path / "three_stored"
    tasks = [Toy("a", s, "ok", wait_for=(str(three),) if s == 0 else ()) for s in range(4)]
    table = _table(tmp_path)
    seen: list[tuple[int, int]] = []

    def progress(done: int, total: int) -> None:
        seen.append((done, total))
        assert len(table.read()) == done  # on disk before progress hears of it
        if done == 3:
            three.touch()

    rows = _run(tasks, table=table, processes=2, progress=progress)
    assert [r.values["seed"] for r in rows] == ["0", "1", "2", "3"]
    assert seen == [(1, 4), (2, 4), (3, 4), (4, 4)]
    on_disk = table.read()
    assert on_disk[-1].values["seed"] == "0"  # the slow run finished last
    assert _by_seed(on_disk) == _by_seed(rows)
    assert rows[2].values == {"name": "a", "seed": "2", "value": str(4 / 7), "failure": ""}
    np.testing.assert_array_equal(rows[3].arrays["x"], np.full((2, 3), 3.0))
    local = _run(tasks, processes=0)  # in this process, no table: the same rows
    assert [r.values for r in local] == [r.values for r in rows]


def test_resume_runs_only_the_missing_runs(tmp_path: Path) -> None:
    table = _table(tmp_path)
    _run([Toy("a", 0), Toy("a", 2)], table=table, processes=0)
    seen: list[tuple[int, int]] = []
    # a task that would fail if it ran again proves the kept runs are not re-run
    tasks = [Toy("a", 0, "raise"), Toy("a", 1), Toy("a", 2, "raise"), Toy("a", 3)]
    rows = _run(tasks, table=table, processes=0, progress=lambda d, t: seen.append((d, t)))
    assert seen == [(2, 4), (3, 4), (4, 4)]
    assert [r.values["seed"] for r in rows] == ["0", "1", "2", "3"]
    np.testing.assert_array_equal(rows[0].arrays["x"], np.zeros((2, 3)))  # read back
    assert len(table.read()) == 4
    assert [r.values["seed"] for r in _run(tasks, table=table, processes=2)] == ["0", "1", "2", "3"]
    with pytest.raises(ValueError, match=r"run \('a', '3'\) is not a run of this experiment"):
        _run(tasks[:3], table=table)


def test_a_crashing_worker_is_one_failed_row_and_the_others_go_on(tmp_path: Path) -> None:
    tasks = [Toy("a", 0), Toy("a", 1, "exit"), Toy("a", 2, "segfault"), Toy("a", 3), Toy("a", 4)]
    rows = _run(tasks, table=_table(tmp_path), processes=2)
    failures = {r.values["seed"]: r.values["failure"] for r in rows}
    assert failures == {
        "0": "",
        "1": "worker exited with code 3 during the run",
        "2": "worker died (SIGSEGV)",
        "3": "",
        "4": "",
    }
    assert rows[1].values["value"] == "nan" and rows[3].values["value"] == str(9 / 7)
    assert len(_table(tmp_path).read()) == 5
    assert multiprocessing.active_children() == []


def test_a_run_over_the_timeout_is_killed_and_recorded_as_failed(tmp_path: Path) -> None:
    tasks = [Toy("a", 0, "hang"), Toy("a", 1), Toy("a", 2)]
    # processes=0 with a timeout still uses a worker process: only a process can be stopped
    rows = _run(tasks, table=_table(tmp_path), processes=0, run_timeout=1.0)
    assert [r.values["failure"] for r in rows] == ["timed out after 1 s", "", ""]
    assert multiprocessing.active_children() == []


def test_one_process_per_run(tmp_path: Path) -> None:
    tasks = [Toy("a", s) for s in range(3)] + [Toy("a", 3, "exit")]
    rows = _run(tasks, processes=2, fresh_processes=True)
    assert [r.values["failure"] for r in rows][:3] == ["", "", ""]
    assert rows[3].values["failure"] == "worker exited with code 3 during the run"


@pytest.mark.parametrize("processes", [0, 2])
def test_a_raising_run_is_an_error_naming_it_and_the_finished_rows_stay(
    tmp_path: Path, processes: int
) -> None:
    # run 1 raises once run 0's row is stored (progress hears of a row after the table): two
    # workers run 0 and 1 side by side, and a run still going when another raises is abandoned
    stored = tmp_path / "a_row_is_stored"
    tasks = [Toy("a", 0), Toy("a", 1, "raise", wait_for=(str(stored),)), Toy("a", 2, "sleep")]
    table = _table(tmp_path)
    with pytest.raises(RuntimeError, match=r"run a seed 1: ArithmeticError: boom 1") as exc:
        _run(
            tasks, table=table, processes=processes, describe=lambda t: f"{t.name} seed {t.seed}",
            progress=lambda done, total: stored.touch(),
        )  # fmt: skip
    if processes:  # the worker's traceback comes along
        assert "toy_worker" in "".join(exc.value.__notes__)
    rows = _by_seed(table.read())
    assert "0" in rows and "1" not in rows
    assert multiprocessing.active_children() == []


def test_a_row_sent_before_another_run_raised_is_stored(tmp_path: Path) -> None:
    # run 0 finishes once runs 1 and 2 have started; when its row is stored, runs 1 (raises)
    # and 2 (finishes) go on and their processes end (each after sending its outcome) before
    # the runner looks again, so the error and run 2's row are both waiting in their pipes:
    # run 2's row is stored whichever worker is looked at first
    started = (str(tmp_path / "started_1"), str(tmp_path / "started_2"))
    go = tmp_path / "go"
    tasks = [
        Toy("a", 0, wait_for=started),
        Toy("a", 1, "raise", touch=started[0], wait_for=(str(go),)),
        Toy("a", 2, touch=started[1], wait_for=(str(go),)),
    ]

    def progress(done: int, total: int) -> None:
        go.touch()
        deadline = time.monotonic() + 60.0
        while multiprocessing.active_children():  # every worker has sent its outcome
            assert time.monotonic() < deadline, "the workers did not end"
            time.sleep(0.005)

    table = _table(tmp_path)
    with pytest.raises(RuntimeError, match=r"run a 1: ArithmeticError: boom 1"):
        _run(tasks, table=table, processes=3, fresh_processes=True, progress=progress)
    assert set(_by_seed(table.read())) == {"0", "2"}
    assert multiprocessing.active_children() == []


@pytest.mark.parametrize("processes", [0, 2])
def test_ctrl_c_stops_keeps_the_finished_runs_and_leaves_no_worker(
    tmp_path: Path, processes: int
) -> None:
    tasks = [Toy("a", s, "sleep") for s in range(8)]
    table = _table(tmp_path)

    def progress(done: int, total: int) -> None:
        if done == 3:
            raise KeyboardInterrupt  # as Ctrl-C would, between two rows

    with pytest.raises(Interrupted) as exc:
        _run(tasks, table=table, processes=processes, progress=progress)
    assert (exc.value.kept, exc.value.total) == (3, 8) and str(
        exc.value
    ) == "stopped: 3/8 runs kept"
    assert isinstance(exc.value, KeyboardInterrupt)
    assert len(table.read()) == 3
    assert multiprocessing.active_children() == []
    rows = _run(tasks, table=table, processes=processes)  # and a resume finishes the rest
    assert [r.values["seed"] for r in rows] == [str(s) for s in range(8)]


def test_ctrl_c_inside_a_run_in_this_process(tmp_path: Path) -> None:
    tasks = [Toy("a", 0), Toy("a", 1, "interrupt"), Toy("a", 2)]
    with pytest.raises(Interrupted) as exc:
        _run(tasks, table=_table(tmp_path), processes=0)
    assert exc.value.kept == 1
    with pytest.raises(Interrupted) as exc:
        _run(tasks, processes=0)  # no table: the runs finished in memory
    assert exc.value.kept == 1


def test_runner_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="tasks: repeated keys"):
        _run([Toy("a", 0), Toy("a", 0)])
    for bad in (0.0, -1.0, math.nan, math.inf, True):
        with pytest.raises(ValueError, match="run_timeout: must be a number of seconds > 0"):
            _run([Toy("a", 0)], run_timeout=bad)
    with pytest.raises(ValueError, match="processes: must be an integer"):
        _run([Toy("a", 0)], processes=-1)
    with pytest.raises(RuntimeError, match="its row has the key of another run"):
        run_tasks(
            [Toy("a", 0)], toy_worker, key=lambda t: ("b", "0"), failed=toy_failed,
            table=_table(tmp_path), processes=0,
        )  # fmt: skip
    assert _run([], table=_table(tmp_path)) == []


def _failing_initializer() -> None:
    raise OSError("no licence")


def test_a_worker_initializer_that_fails_is_an_error() -> None:
    with pytest.raises(RuntimeError, match="a worker process failed to start: OSError: no lic"):
        _run([Toy("a", 0)], processes=1, run_timeout=5.0, initializer=_failing_initializer)
