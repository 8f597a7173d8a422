"""One planner run as a record, and ``runs.csv``: the table of every run of an experiment.

:class:`RunRecord` holds what one (planner, seed) run measured; :data:`CSV_COLUMNS` are its
fields in file order (all but the path); :data:`METRICS` names the metric fields the tables
and pictures summarise.
"""

from __future__ import annotations

import csv
import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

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
    "METRICS",
    "RunRecord",
    "first_paths",
    "read_runs_csv",
    "write_runs_csv",
]
