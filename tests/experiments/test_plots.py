"""Pictures of planner results."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path

import matplotlib
import numpy as np
import pytest

from tests.experiments.tiny import PNG_MAGIC, SCENE, record
from uav_env.experiments.plots import (
    plot_ablation_bars,
    plot_paths_3d,
    plot_paths_top,
    plot_tree_growth,
)
from uav_env.planning.base import Budget, PlanningProblem, PlanResult
from uav_env.sim.world import World

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def bit_result() -> Iterator[PlanResult]:
    with World(SCENE) as w:
        prob = PlanningProblem.from_world(w, goal_tolerance=1.0, margin=0.5)
        from uav_env.planning import make_planner

        yield make_planner("bit_star").solve(prob, Budget(300), np.random.default_rng(0))


def test_plots_write_png(tmp_path: Path, bit_result: PlanResult) -> None:
    paths = {"bit_star": bit_result.path, "line": np.array([[2, 6, 3], [28, 6, 3.0]])}
    for fn, name in ((plot_paths_top, "top.png"), (plot_paths_3d, "sub/3d.png")):
        f = fn(SCENE, paths, tmp_path / name)
        assert f.read_bytes()[:8] == PNG_MAGIC
    f = plot_tree_growth(SCENE, bit_result, tmp_path / "tree.png")
    assert f.read_bytes()[:8] == PNG_MAGIC
    final_only = dataclasses.replace(bit_result, tree_snapshots={})
    f = plot_tree_growth(SCENE, {"a": bit_result, "b": final_only}, tmp_path / "grid.png")
    assert f.read_bytes()[:8] == PNG_MAGIC
    recs = [record(g, s, 20.0 + s + i) for i, g in enumerate(["A", "A+B"]) for s in range(3)]
    f = plot_ablation_bars(recs, tmp_path / "bars.png")
    assert f.read_bytes()[:8] == PNG_MAGIC


def test_plot_errors(tmp_path: Path, bit_result: PlanResult) -> None:
    with pytest.raises(ValueError, match=r"paths\['bad'\]: expected shape"):
        plot_paths_top(SCENE, {"bad": np.zeros((3, 2))}, tmp_path / "x.png")
    with pytest.raises(ValueError, match="metric 'speed': unknown"):
        plot_ablation_bars([], tmp_path / "x.png", metrics=["speed"])
    broken = dataclasses.replace(
        bit_result, tree_snapshots={5: (np.zeros((3, 3)), np.zeros(2, dtype=np.int64))}
    )
    with pytest.raises(ValueError, match=r"bit_star\.tree_snapshots\[5\]: 3 nodes but 2 parents"):
        plot_tree_growth(SCENE, broken, tmp_path / "x.png")
    with pytest.raises(ValueError, match="nothing to draw"):
        plot_tree_growth(SCENE, {}, tmp_path / "x.png")
