"""Pictures of planner results: paths over the scene, tree growth, ablation bars.

Every function builds its own :class:`matplotlib.figure.Figure` (no pyplot state, no
``show()``), saves it to the given path (format from the suffix, e.g. ``.png``) and returns
that path. The scene itself is drawn by :mod:`uav_env.scenario.plot`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from uav_env.experiments.records import METRICS, RunRecord
from uav_env.experiments.stats import summarize
from uav_env.planning.base import PlanResult
from uav_env.scenario.plot import draw_scene_3d, draw_scene_top
from uav_env.scenario.scene import Scene

FloatArray = npt.NDArray[np.float64]

DPI = 150
COLOURS = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#bcbd22",
    "#7f7f7f",
    "#d62728",
)


def _figure(width: float, height: float) -> Any:
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def _save(fig: Any, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path


def _check_path(name: str, p: npt.ArrayLike) -> FloatArray:
    a = np.asarray(p, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"paths[{name!r}]: expected shape (K, 3), got {a.shape}")
    return a


def _aspect_size(scene: Scene, width: float) -> tuple[float, float]:
    ext = scene.extent
    return width, max(2.5, width * float(ext[1] / ext[0]) + 0.8)


def plot_paths_top(
    scene: Scene, paths: Mapping[str, npt.ArrayLike], path: str | Path, *, title: str = ""
) -> Path:
    """Top view of the scene with one polyline per planner.

    Args:
        scene: the scene (obstacles drawn at t = 0).
        paths: label → (K, 3) path, m.
        path: output file.
        title: optional figure title.

    Raises:
        ValueError: a path of the wrong shape (the message names its label).
    """
    fig = _figure(*_aspect_size(scene, 10.0))
    ax = fig.add_subplot()
    draw_scene_top(ax, scene)
    for i, (label, p) in enumerate(paths.items()):
        a = _check_path(label, p)
        ax.plot(a[:, 0], a[:, 1], "-", color=COLOURS[i % len(COLOURS)], lw=1.4, label=label)
    if paths:  # no empty legend box when nothing was solved
        ax.legend(loc="upper left", fontsize=7, ncols=2)
    if title:
        ax.set_title(title)
    return _save(fig, path)


def plot_paths_3d(
    scene: Scene, paths: Mapping[str, npt.ArrayLike], path: str | Path, *, title: str = ""
) -> Path:
    """3D view of the scene with one polyline per planner (arguments as :func:`plot_paths_top`)."""
    fig = _figure(10.0, 6.0)
    ax = fig.add_subplot(projection="3d")
    draw_scene_3d(ax, scene)
    for i, (label, p) in enumerate(paths.items()):
        a = _check_path(label, p)
        ax.plot(
            a[:, 0], a[:, 1], a[:, 2], "-", color=COLOURS[i % len(COLOURS)], lw=1.6, label=label
        )
    if paths:
        ax.legend(loc="upper left", fontsize=7)
    if title:
        ax.set_title(title)
    return _save(fig, path)


def _draw_tree(ax: Any, nodes: FloatArray, parents: npt.NDArray[np.int64]) -> None:
    from matplotlib.collections import LineCollection

    child = np.flatnonzero(parents >= 0)
    segs = np.stack([nodes[parents[child], :2], nodes[child, :2]], axis=1)
    ax.add_collection(LineCollection(list(segs), colors="#4c72b0", linewidths=0.3, alpha=0.6))
    ax.plot(nodes[:, 0], nodes[:, 1], ".", color="#4c72b0", ms=0.8)


def _snapshots(result: PlanResult) -> dict[int, tuple[FloatArray, npt.NDArray[np.int64]]]:
    snaps = dict(sorted(result.tree_snapshots.items()))
    if not snaps:
        snaps = {result.iterations: (result.tree_nodes, result.tree_parents)}
    for k, (nodes, parents) in snaps.items():
        if len(nodes) != len(parents):
            raise ValueError(
                f"{result.planner}.tree_snapshots[{k}]: {len(nodes)} nodes but "
                f"{len(parents)} parents"
            )
    return snaps


def plot_tree_growth(
    scene: Scene, results: PlanResult | Mapping[str, PlanResult], path: str | Path
) -> Path:
    """Top views of the trees at their snapshots (1/3, 2/3, 3/3 of the iterations; Fig. 15).

    One row per planner, one column per snapshot; a result without snapshots shows its final
    tree only. The final path is drawn on the last panel of each row.

    Args:
        scene: the scene.
        results: one result, or label → result.
        path: output file.

    Raises:
        ValueError: no result, or a snapshot whose nodes and parents disagree in length.
    """
    rows = {results.planner: results} if isinstance(results, PlanResult) else dict(results)
    if not rows:
        raise ValueError("results: nothing to draw")
    snaps = {label: _snapshots(r) for label, r in rows.items()}
    ncols = max(len(v) for v in snaps.values())
    w, h = _aspect_size(scene, 5.0)
    fig = _figure(w * ncols, h * len(rows))
    axes = fig.subplots(len(rows), ncols, squeeze=False)
    for row, (label, result) in enumerate(rows.items()):
        items = list(snaps[label].items())
        for col in range(ncols):
            ax = axes[row, col]
            if col >= len(items):
                ax.set_axis_off()
                continue
            k, (nodes, parents) = items[col]
            draw_scene_top(ax, scene, show_mission=True)
            n = np.asarray(nodes, dtype=np.float64).reshape(-1, 3)
            _draw_tree(ax, n, np.asarray(parents, dtype=np.int64))
            if col == len(items) - 1 and result.solved and len(result.path):
                ax.plot(result.path[:, 0], result.path[:, 1], "-", color="#d62728", lw=1.6)
            ax.set_title(f"{label}: iteration {k}, {len(n)} nodes", fontsize=9)
    return _save(fig, path)


def plot_ablation_bars(
    records: Sequence[RunRecord],
    path: str | Path,
    *,
    groups: Sequence[str] | None = None,
    metrics: Sequence[str] = ("length", "nodes", "time", "mean_curvature", "max_turn_deg"),
) -> Path:
    """One bar chart per metric: mean over solved runs of each group, 95 % CI error bars.

    Args:
        records: :class:`~uav_env.experiments.records.RunRecord` items.
        path: output file.
        groups: bar order (default: labels in order of appearance).
        metrics: metric fields (keys of :data:`~uav_env.experiments.records.METRICS`).

    Raises:
        ValueError: an unknown metric.
    """
    for m in metrics:
        if m not in METRICS:
            raise ValueError(f"metric {m!r}: unknown (known: {', '.join(METRICS)})")
    labels = list(groups) if groups is not None else list(dict.fromkeys(r.label for r in records))
    fig = _figure(3.2 * len(metrics), 3.6)
    axes = fig.subplots(1, len(metrics), squeeze=False)[0]
    x = np.arange(len(labels))
    for ax, m in zip(axes, metrics, strict=True):
        sums = [
            summarize(getattr(r, m) for r in records if r.label == lb and r.solved) for lb in labels
        ]
        mean = np.array([s.mean for s in sums])
        err = np.array([s.ci_high - s.mean for s in sums])
        ax.bar(x, np.nan_to_num(mean), yerr=np.nan_to_num(err), color="#4c72b0", capsize=2)
        ax.set_xticks(x, labels, rotation=70, fontsize=7)
        name, unit = METRICS[m]
        ax.set_title(f"{name} ({unit})" if unit else name, fontsize=9)
    return _save(fig, path)


__all__ = ["plot_ablation_bars", "plot_paths_3d", "plot_paths_top", "plot_tree_growth"]
