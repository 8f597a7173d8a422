"""Run records and runs.csv."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from tests.experiments.tiny import record
from uav_env.experiments.records import (
    CSV_COLUMNS,
    KEY_COLUMNS,
    MEASURED_COLUMNS,
    METRICS,
    failed_record,
    read_runs,
    read_runs_csv,
    record_from_row,
    record_row,
    runs_table,
    write_runs_csv,
)
from uav_env.experiments.store import Row


def test_csv_round_trip_and_bad_header(tmp_path: Path) -> None:
    recs = [record("a", 0, 10.0), record("a", 1, 0.0, solved=False)]
    f = write_runs_csv(recs, tmp_path / "runs.csv")
    back = read_runs_csv(f)
    assert back[0] == recs[0]
    assert back[1].solved is False and math.isnan(back[1].length)
    (tmp_path / "bad.csv").write_text("planner,seed\nx,1\n")
    with pytest.raises(ValueError, match=r"bad\.csv: unexpected columns"):
        read_runs_csv(tmp_path / "bad.csv")


def test_rows_of_the_table_of_record_read_back_as_the_records(tmp_path: Path) -> None:
    solved = dataclasses.replace(record("a", 0, 10.0), path=np.array([[0.0, 0, 0], [1 / 3, 2, 3]]))
    failed = failed_record("a", "rrt_star", 1, "worker died (SIGSEGV)")
    assert failed.failed and not solved.failed and not failed.solved and failed.nodes == 0
    assert CSV_COLUMNS[-1] == "failure" and set(KEY_COLUMNS) <= set(CSV_COLUMNS)
    assert set(MEASURED_COLUMNS) <= set(METRICS)
    table = runs_table(tmp_path)
    with table.appending() as append:
        for r in (solved, failed):
            append(record_row(r))
    back = read_runs(tmp_path)
    assert list(map(repr, back)) == [repr(solved), repr(failed)]  # every field (nan too)
    np.testing.assert_array_equal(back[0].path, solved.path)
    assert back[1].path.shape == (0, 3) and back[1].failure == "worker died (SIGSEGV)"
    assert list(map(repr, read_runs_csv(tmp_path / "runs.csv"))) == list(map(repr, back))
    bad = Row({**record_row(solved).values, "seed": "x"})
    with pytest.raises(ValueError, match="seed: expected int, got 'x'"):
        record_from_row(bad)
