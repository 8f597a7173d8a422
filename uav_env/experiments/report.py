"""The report of a planner experiment: tables, ``paths.npz`` and pictures from its table of record.

:func:`write_report` rebuilds everything derived from a run folder's ``runs.csv`` and
``paths.jsonl`` (:func:`~uav_env.experiments.records.runs_table`), guided by the definition in
its ``run.yaml``: paper Table 2 and 3 (``table2.md``, ``table3.md``) and the path pictures for
a planner comparison, Table 4 (``table4.md``) and ``ablation.png`` for an ablation. The
suites call it at the end of a run; ``uav-formation experiment report`` calls it at any time.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from uav_env.experiments.plots import plot_ablation_bars, plot_paths_3d, plot_paths_top
from uav_env.experiments.records import RunRecord, first_paths, read_runs
from uav_env.experiments.store import prepare_output_dir, read_manifest
from uav_env.experiments.tables import (
    REFERENCE_PLANNER,
    table2_markdown,
    table3_markdown,
    table4_markdown,
)

#: the files derived from ``runs.csv`` and ``paths.jsonl`` (:func:`write_report`)
REPORT_OUTPUTS = (
    "paths.npz",
    "table2.md",
    "table3.md",
    "table4.md",
    "paths_top.png",
    "paths_3d.png",
    "ablation.png",
)


def write_report(folder: str | Path, *, plots: bool = True) -> list[RunRecord]:
    """Rebuild the tables, ``paths.npz`` and pictures of a run folder from its table of record.

    Works on any folder a suite of :mod:`uav_env.experiments.planning` started, finished or
    not (the tables then cover the runs done); replaces the files of :data:`REPORT_OUTPUTS`
    and nothing else.

    Args:
        folder: the run folder.
        plots: draw the pictures.

    Returns:
        The runs of the table, grouped by label in the experiment's order, seeds ascending.

    Raises:
        ValueError: not a run folder of a planner experiment, or a malformed table.
    """
    out = Path(folder)
    definition = read_manifest(out)["definition"]
    kind = definition.get("kind")
    if kind not in ("planners", "ablation"):
        raise ValueError(f"{out / 'run.yaml'}: kind: expected planners or ablation, got {kind!r}")
    labels = list(definition["planners"] if kind == "planners" else definition["groups"])
    order = {lb: i for i, lb in enumerate(labels)}
    records = sorted(read_runs(out), key=lambda r: (order.get(r.label, len(order)), r.seed))
    prepare_output_dir(out, REPORT_OUTPUTS)
    arrays: dict[str, Any] = {f"{r.label}__seed{r.seed}": r.path for r in records if r.solved}
    np.savez_compressed(out / "paths.npz", **arrays)
    scene = None
    if plots:
        from uav_env.scenario.io import load_scene

        scene = load_scene(out / "scene.yaml")
    if kind == "planners":
        (out / "table2.md").write_text(table2_markdown(records, labels), "utf-8")
        reference = definition.get("reference", REFERENCE_PLANNER)
        if len(labels) > 1 and any(r.label == reference for r in records):
            (out / "table3.md").write_text(table3_markdown(records, reference, labels), "utf-8")
        if scene is not None:
            paths = first_paths(records)
            plot_paths_top(scene, paths, out / "paths_top.png")
            plot_paths_3d(scene, paths, out / "paths_3d.png")
    else:
        (out / "table4.md").write_text(table4_markdown(records, labels), "utf-8")
        if scene is not None:
            plot_ablation_bars(records, out / "ablation.png", groups=labels)
    return records


__all__ = ["REPORT_OUTPUTS", "write_report"]
