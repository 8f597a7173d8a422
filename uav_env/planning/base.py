"""Planner interface in OMPL's split: problem, budget, planner, result.

A :class:`PlanningProblem` says what to connect (world, bounds, start, goal, tolerance,
safety margin); a :class:`Budget` says when to stop; a :class:`Planner` turns the two into a
:class:`PlanResult`. Planners are interchangeable behind :meth:`Planner.solve`, and take all
their randomness from the ``numpy.random.Generator`` they are given.
"""

from __future__ import annotations

import abc
import math
import numbers
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

#: start and goal closer than this are the same point: the problem is rejected, m.
COINCIDENT = 1e-6

if TYPE_CHECKING:
    from uav_env.sim.world import World

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class PlanningProblem:
    """What to plan.

    Attributes:
        world: the collision world; edges are checked with :meth:`World.segments_free`.
        bounds_min: (3,) lower corner of the sampling box, m.
        bounds_max: (3,) upper corner of the sampling box, m.
        start: (3,) start position, m.
        goal: (3,) goal position, m.
        goal_tolerance: a node within this distance of ``goal`` reaches it (ε_goal), m.
        margin: clearance every edge keeps from the obstacles (δ_safe), m.
    """

    world: World
    bounds_min: FloatArray
    bounds_max: FloatArray
    start: FloatArray
    goal: FloatArray
    goal_tolerance: float = 3.0
    margin: float = 0.8

    @classmethod
    def from_world(
        cls, world: World, *, goal_tolerance: float = 3.0, margin: float = 0.8
    ) -> PlanningProblem:
        """The scene's own mission: its bounds, leader start and goal."""
        s = world.scene
        return cls(
            world=world,
            bounds_min=np.asarray(s.bounds_min, dtype=np.float64),
            bounds_max=np.asarray(s.bounds_max, dtype=np.float64),
            start=np.asarray(s.start, dtype=np.float64),
            goal=np.asarray(s.goal, dtype=np.float64),
            goal_tolerance=goal_tolerance,
            margin=margin,
        )

    def validate(self) -> None:
        """Raise ``ValueError`` for NaN/inf, out-of-bounds or colliding start/goal, or a goal
        that coincides with the start (closer than :data:`COINCIDENT`; a goal merely within
        the goal tolerance is a valid problem whose answer is the straight segment)."""
        for name in ("bounds_min", "bounds_max", "start", "goal"):
            v = np.asarray(getattr(self, name), dtype=np.float64)
            if v.shape != (3,):
                raise ValueError(f"problem.{name}: expected shape (3,), got {v.shape}")
            if not np.all(np.isfinite(v)):
                raise ValueError(f"problem.{name}: not finite: {v.tolist()}")
        lo, hi = np.asarray(self.bounds_min), np.asarray(self.bounds_max)
        if np.any(hi <= lo):
            raise ValueError("problem.bounds_max: must exceed bounds_min on every axis")
        if not (math.isfinite(self.goal_tolerance) and self.goal_tolerance > 0):
            raise ValueError(f"problem.goal_tolerance: must be > 0, got {self.goal_tolerance}")
        if not (math.isfinite(self.margin) and self.margin >= 0):
            raise ValueError(f"problem.margin: must be ≥ 0, got {self.margin}")
        gap = float(np.linalg.norm(np.asarray(self.goal) - np.asarray(self.start)))
        if gap < COINCIDENT:
            raise ValueError(
                f"problem.goal: {np.asarray(self.goal).tolist()} coincides with the start "
                f"({gap:.1e} m away): nothing to plan"
            )
        for name in ("start", "goal"):
            q = np.asarray(getattr(self, name), dtype=np.float64)
            if np.any(q < lo) or np.any(q > hi):
                raise ValueError(f"problem.{name}: {q.tolist()} is outside the bounds")
            clearance = float(self.world.clearance(q[None, :], radius=self.margin + 1.0)[0])
            if clearance < self.margin:
                raise ValueError(
                    f"problem.{name}: {q.tolist()} is in collision "
                    f"(clearance {clearance:.3f} m < margin {self.margin} m)"
                )


@dataclass(frozen=True)
class Budget:
    """When a planner stops: after ``iterations`` and/or ``seconds``, whichever comes first.

    Attributes:
        iterations: iteration (sample) cap; ``None`` for no cap.
        seconds: wall-time cap, s; ``None`` for no cap.
    """

    iterations: int | None = 7000
    seconds: float | None = None

    def __post_init__(self) -> None:
        if self.iterations is None and self.seconds is None:
            raise ValueError("budget: give iterations, seconds or both")
        it = self.iterations
        if it is not None and (
            isinstance(it, bool) or not isinstance(it, numbers.Integral) or it < 0
        ):
            raise ValueError(f"budget.iterations: must be an integer ≥ 0, got {it!r}")
        sec = self.seconds
        if sec is not None and (
            isinstance(sec, bool)
            or not isinstance(sec, numbers.Real)
            or not (math.isfinite(sec) and sec >= 0)
        ):
            raise ValueError(f"budget.seconds: must be a finite number ≥ 0, got {sec!r}")
        if it is not None:
            object.__setattr__(self, "iterations", int(it))
        if sec is not None:
            object.__setattr__(self, "seconds", float(sec))


@dataclass
class PlanResult:
    """What a planner returns.

    Attributes:
        planner: the planner's name.
        solved: whether a path from start to goal was found.
        path: (K, 3) waypoints from start to goal, m (empty (0, 3) when unsolved).
        cost: path length, m (``inf`` when unsolved).
        iterations: iterations run.
        num_nodes: live tree size at the end (module D's efficient nodes for DASRRT*).
        time_first_solution: wall time to the first solution, s (``nan`` when unsolved).
        total_time: wall time including post-processing, s.
        tree_nodes: (M, 3) node positions for plotting.
        tree_parents: (M,) parent index per node, -1 for the root.
        best_cost_trace: (iterations,) best cost after each iteration (``inf`` before the
            first solution).
        raw_path: (K', 3) the tree path before post-processing, m.
        settings: the settings actually used (for the record).
        tree_snapshots: optional {iteration: (nodes, parents)} for growth pictures.
    """

    planner: str
    solved: bool
    path: FloatArray
    cost: float
    iterations: int
    num_nodes: int
    time_first_solution: float
    total_time: float
    tree_nodes: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    tree_parents: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    best_cost_trace: FloatArray = field(default_factory=lambda: np.zeros(0))
    raw_path: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    settings: dict[str, object] = field(default_factory=dict)
    tree_snapshots: dict[int, tuple[FloatArray, npt.NDArray[np.int64]]] = field(
        default_factory=dict
    )


class Planner(abc.ABC):
    """A global planner. Subclasses implement :meth:`_solve`; :meth:`solve` validates."""

    name: str = "planner"

    @abc.abstractmethod
    def _solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator
    ) -> PlanResult:
        """Plan on a validated problem."""

    def solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator
    ) -> PlanResult:
        """Plan from ``problem.start`` to ``problem.goal`` within ``budget``.

        Raises:
            ValueError: the problem is invalid (see :meth:`PlanningProblem.validate`).
        """
        problem.validate()
        return self._solve(problem, budget, rng)
