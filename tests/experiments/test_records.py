"""Run records and runs.csv."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from tests.experiments.tiny import record
from uav_env.experiments.records import read_runs_csv, write_runs_csv


def test_csv_round_trip_and_bad_header(tmp_path: Path) -> None:
    recs = [record("a", 0, 10.0), record("a", 1, 0.0, solved=False)]
    f = write_runs_csv(recs, tmp_path / "runs.csv")
    back = read_runs_csv(f)
    assert back[0] == recs[0]
    assert back[1].solved is False and math.isnan(back[1].length)
    (tmp_path / "bad.csv").write_text("planner,seed\nx,1\n")
    with pytest.raises(ValueError, match=r"bad\.csv: unexpected columns"):
        read_runs_csv(tmp_path / "bad.csv")
