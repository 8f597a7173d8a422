"""One planner run as a record, and ``runs.csv``: the table of every run of an experiment.

:class:`RunRecord` holds what one (planner, seed) run measured; :data:`CSV_COLUMNS` are its
fields in file order (all but the path); :data:`METRICS` names the metric fields the tables
and pictures summarise. ``runs.csv`` is the experiment's table of record
(:class:`~uav_env.experiments.store.RecordTable`, key :data:`KEY_COLUMNS`), its paths are in
``paths.jsonl`` beside it (:func:`runs_table`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from uav_env.experiments.store import RecordTable, Row

FloatArray = npt.NDArray[np.float64]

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
        failure: why the run has no result (its worker process died or it timed out), empty
            for a run that finished; a failed run is unsolved and counted apart.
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
    failure: str = ""
    path: FloatArray = field(default_factory=lambda: np.zeros((0, 3)), compare=False, repr=False)

    @property
    def failed(self) -> bool:
        """The run has no result (see :attr:`failure`)."""
        return bool(self.failure)


CSV_COLUMNS: tuple[str, ...] = tuple(
    f.name for f in dataclasses.fields(RunRecord) if f.name != "path"
)
#: the columns that identify a run in ``runs.csv``
KEY_COLUMNS = ("label", "seed")
#: wall-clock measurements: the only columns that differ between two runs of one seed
MEASURED_COLUMNS = ("time", "time_first")
_TYPES = {f.name: f.type for f in dataclasses.fields(RunRecord)}


def runs_table(folder: str | Path, name: str = "runs.csv") -> RecordTable:
    """The table of record of an experiment in ``folder``: ``runs.csv`` and ``paths.jsonl``."""
    folder = Path(folder)
    return RecordTable(folder / name, CSV_COLUMNS, KEY_COLUMNS, arrays_path=folder / "paths.jsonl")


def record_row(record: RunRecord) -> Row:
    """``record`` as a row of :func:`runs_table` (its path as the array ``path`` if solved)."""
    values = {c: getattr(record, c) for c in CSV_COLUMNS}
    return Row(values, {"path": record.path} if record.solved else {})


def record_from_row(row: Row) -> RunRecord:
    """The record of a row of :func:`runs_table` (values as strings, as the table stores them).

    Raises:
        ValueError: a value that does not read as its field's type (the message names it).
    """
    values: dict[str, Any] = {}
    for c in CSV_COLUMNS:
        v, t = str(row.values[c]), _TYPES[c]
        try:
            values[c] = (
                (v == "True")
                if t == "bool"
                else int(v)
                if t == "int"
                else (float(v) if t == "float" else v)
            )
        except ValueError:
            raise ValueError(f"{c}: expected {t}, got {v!r}") from None
    path = row.arrays.get("path")
    return RunRecord(**values, path=np.zeros((0, 3)) if path is None else path)


def failed_record(label: str, planner: str, seed: int, reason: str) -> RunRecord:
    """The record of a run without a result: unsolved, counts 0, metrics ``nan``."""
    nan = math.nan
    return RunRecord(
        label, planner, seed, False, False, nan, 0, 0, 0, nan, nan, nan, nan, nan, nan, reason
    )


def write_runs_csv(records: Sequence[RunRecord], path: str | Path) -> Path:
    """Write ``runs.csv`` anew with one row per run (``nan`` for undefined metrics)."""
    path = Path(path)
    table = RecordTable(path, CSV_COLUMNS, KEY_COLUMNS)
    path.unlink(missing_ok=True)
    with table.appending() as append:
        for r in records:
            append(record_row(r))
    return path


def read_runs_csv(path: str | Path) -> list[RunRecord]:
    """Read a ``runs.csv`` (paths are not in it); a half-written last line is left out.

    Raises:
        ValueError: the header does not match :data:`CSV_COLUMNS`, or a row is malformed
            (the message names the file).
    """
    return [record_from_row(r) for r in RecordTable(path, CSV_COLUMNS, KEY_COLUMNS).read()]


def read_runs(folder: str | Path) -> list[RunRecord]:
    """Every complete run of the experiment in ``folder``, with its path (:func:`runs_table`)."""
    return [record_from_row(r) for r in runs_table(folder).read()]


def first_paths(records: Sequence[RunRecord]) -> dict[str, FloatArray]:
    """The first solved path of every label (lowest seed), in label order."""
    out: dict[str, FloatArray] = {}
    for r in sorted(records, key=lambda r: r.seed):
        if r.solved and r.label not in out:
            out[r.label] = r.path
    order = list(dict.fromkeys(r.label for r in records))
    return {lb: out[lb] for lb in order if lb in out}


__all__ = [
    "CSV_COLUMNS",
    "KEY_COLUMNS",
    "MEASURED_COLUMNS",
    "METRICS",
    "RunRecord",
    "failed_record",
    "first_paths",
    "read_runs",
    "read_runs_csv",
    "record_from_row",
    "record_row",
    "runs_table",
    "write_runs_csv",
]
