"""The trajectory recorder and files carry the lost box, so a saved flight still counts the UAVs
that left the map."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from uav_env.task.metrics import lost_box_of
from uav_env.task.recording import (
    CSV_COLUMNS,
    TrajectoryRecorder,
    load_trajectory_npz,
    save_trajectory_csv,
    save_trajectory_npz,
)

GOAL = np.array([20.0, 0.0, 0.0])
BOX = lost_box_of((0.0, -5.0, 0.0), (20.0, 5.0, 10.0), 1.0)  # y within ±6 m


def _record(recorder: TrajectoryRecorder, steps: int = 4) -> None:
    """Two UAVs; UAV 1 is 7 m off in y (outside the box) at step 2 and gone after it."""
    for k in range(steps):
        p = np.array([[float(k), 0.0, 5.0], [float(k), 7.0 if k >= 2 else 1.0, 5.0]])
        alive = np.array([True, k <= 2])
        recorder.record(
            0.05 * k, p, np.zeros((2, 3)), np.zeros((2, 3)), np.array([k + 1.0, 0.0, 5.0]),
            np.full(2, 3.0), alive,
        )  # fmt: skip


def test_the_recorder_hands_its_lost_box_to_the_trajectory() -> None:
    rec = TrajectoryRecorder()
    rec.clear(GOAL, lost_box=BOX)
    _record(rec)
    traj = rec.trajectory()
    assert traj.lost_box is not None
    np.testing.assert_array_equal(traj.lost_box, [[-1, -6, -1], [21, 6, 11]])
    flags = traj.lost_flags()
    assert flags is not None and flags.tolist() == [[False, False]] * 2 + [
        [False, True],
        [False, False],  # not flying any more
    ]
    rec.clear(GOAL)  # the next episode without a box: nothing carried over
    _record(rec)
    assert rec.trajectory().lost_box is None and rec.trajectory().lost_flags() is None


def test_npz_keeps_the_lost_box_and_csv_has_a_lost_column(tmp_path: Path) -> None:
    rec = TrajectoryRecorder()
    rec.clear(GOAL, lost_box=BOX)
    _record(rec)
    traj = rec.trajectory(modes=np.ones((4, 2), dtype=np.int64))
    back = load_trajectory_npz(save_trajectory_npz(traj, tmp_path / "tr.npz"))
    assert back.lost_box is not None and back.modes is not None
    np.testing.assert_array_equal(back.lost_box, traj.lost_box)
    np.testing.assert_array_equal(back.modes, traj.modes)
    rows = list(csv.DictReader(save_trajectory_csv(traj, tmp_path / "tr.csv").open()))
    assert tuple(rows[0]) == CSV_COLUMNS
    lost = {(r["step"], r["uav"]) for r in rows if r["lost"] == "1"}
    assert lost == {("2", "1")} and {r["lost"] for r in rows} == {"0", "1"}

    rec.clear(GOAL)
    _record(rec)
    plain = rec.trajectory()
    assert load_trajectory_npz(save_trajectory_npz(plain, tmp_path / "p.npz")).lost_box is None
    rows = list(csv.DictReader(save_trajectory_csv(plain, tmp_path / "p.csv").open()))
    assert {r["lost"] for r in rows} == {""}  # unknown without a box, not 0


def test_a_bad_lost_box_is_refused_when_the_trajectory_is_built() -> None:
    rec = TrajectoryRecorder()
    rec.clear(GOAL, lost_box=np.zeros(3))
    _record(rec)
    with pytest.raises(ValueError, match=r"trajectory\.lost_box: expected a finite \(2, 3\)"):
        rec.trajectory()
