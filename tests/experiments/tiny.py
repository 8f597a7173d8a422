"""The tiny scenes, the small budget and the test planners of the experiment and CLI tests.

The planners are registered by module path (``registry`` fixture in ``conftest.py``), so
this module must stay importable by spawned worker processes.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from uav_env.config import PlannerConfig
from uav_env.experiments.records import RunRecord
from uav_env.planning.base import Budget, Planner, PlanningProblem, PlanResult
from uav_env.scenario.scene import Box, Formation, Scene

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
SMALL = PlannerConfig(n_max=150, eps_goal=1.0, delta_safe=0.5)

SCENE = Scene(
    name="tiny",
    bounds_min=(0.0, 0.0, 0.0),
    bounds_max=(30.0, 12.0, 6.0),
    start=(2.0, 6.0, 3.0),
    goal=(28.0, 6.0, 3.0),
    formation=Formation(positions=((2.0, 6.0, 3.0),), offsets=((0.0, 0.0, 0.0),)),
    static=(Box(center=(15.0, 4.5, 3.0), size=(1.0, 9.0, 6.0)),),
)
OPEN = dataclasses.replace(SCENE, name="open", static=())


class StraightLine(Planner):
    """Reports the straight segment start → goal as solved, whatever is in the way."""

    name = "straight"

    def __init__(self, config: PlannerConfig, **options: Any) -> None:
        self.config = config

    def _solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator
    ) -> PlanResult:
        mid = 0.5 * (problem.start + problem.goal) + rng.normal(0.0, 0.01, 3)
        path = np.stack([problem.start, mid, problem.goal])
        return PlanResult(self.name, True, path, 26.0, 1, 3, 0.001, 0.002)


class Exploding(Planner):
    name = "exploding"

    def __init__(self, config: PlannerConfig, **options: Any) -> None:
        pass

    def _solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator
    ) -> PlanResult:
        raise ArithmeticError("boom")


def record(label: str, seed: int, length: float, solved: bool = True) -> RunRecord:
    nan = math.nan
    return RunRecord(
        label,
        label,
        seed,
        solved,
        solved,
        length if solved else nan,
        10,
        3,
        5,
        1.0,
        0.5,
        0.1,
        30.0,
        0.05,
        20.0,
    )


#: the run-file line of SMALL
SMALL_RUN = "planner: {n_max: 150, eps_goal: 1.0, delta_safe: 0.5}\n"


def cli_inputs(tmp_path: Path, **runs: str) -> tuple[Path, dict[str, Path]]:
    """The tiny scene as a file, and one run file ``<name>.yaml`` per keyword (its text)."""
    from uav_env.scenario.io import save_scene

    files = {}
    for name, text in runs.items():
        files[name] = tmp_path / f"{name}.yaml"
        files[name].write_text(text)
    return save_scene(SCENE, tmp_path / "tiny.yaml"), files
