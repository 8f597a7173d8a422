"""OMPL reference planners (RRT*, Informed RRT*, BIT*, AORRTC) behind the project's interface.

Optional extra ``ompl`` (``pip install 'uav-formation[ompl]'``): the bindings are imported
only inside :meth:`OMPLPlanner._solve`, so importing this module never needs them.

How a :class:`~uav_env.planning.base.PlanningProblem` maps to OMPL (every choice is recorded
in ``PlanResult.settings``):

- state space ``RealVectorStateSpace(3)`` with the problem bounds;
- validity: ``world.is_free(point[None], margin)`` (bounds and clearance ≥ δ_safe); motions
  are checked discretely at ``resolution_m / max extent`` of the space (≈ 0.2 m);
- goal: ``setStartAndGoalStates(start, goal, ε_goal)``; objective: path length;
- ``range = δ_max`` for RRT*, Informed RRT* and AORRTC. OMPL's RRT* rewire radius is capped
  by its range, so its neighbourhood is at most δ_max, not the paper's r_rewire = 10 m;
- RRT* neighbourhoods: OMPL's default k-nearest (``k_nearest``); an r-disc
  (``k_nearest=False``) would be capped by the range δ_max = 2 m, far below the paper's
  r_rewire = 10 m. BIT*: r-disc (``setUseKNearest(False)``), ``samplesPerBatch = N_b`` and
  ``rewireFactor = η_BIT`` (OMPL has no [r_min, r_max] clamp);
- stop: RRT* and Informed RRT* after ``Budget.iterations`` iterations, BIT* once
  ``Budget.iterations`` samples have been batched, AORRTC (no iteration counter) at
  ``Budget.seconds`` or, without one, ``OMPLConfig.fallback_seconds``; a time budget applies
  to every planner. ``settings["stop"]`` says which condition was used.

The reported path (after optional simplification and the optional exact-goal connection) is
re-validated with ``world.segments_free``; a colliding path is reported unsolved with
``settings["collision"] = True``.

Seeding: OMPL's global RNG seed (``ou.RNG.setSeed``) takes effect only if it is set before
any OMPL sampler exists, i.e. once per process. The adapter seeds from the injected
generator on its first plan in a process and records ``settings["seed_effective"]``; later
plans in the same process are not reproducible. The experiment runner therefore runs every
OMPL plan in a fresh worker process.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict
from typing import Any

import numpy as np
import numpy.typing as npt

from uav_env.config import OMPLConfig, PlannerConfig, override
from uav_env.planning.base import Budget, Planner, PlanningProblem, PlanResult
from uav_env.planning.metrics import check_path, path_length

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

SNAPSHOT_FRACTIONS = (1 / 3, 2 / 3)  # mid-run tree snapshots; the final tree is the third
_SEED_MAX = 2**31 - 1
_process_seed: int | None = None  # the OMPL seed of this process, once set


def _import_ompl() -> tuple[Any, Any, Any]:
    """(base, geometric, util) of the OMPL bindings; ImportError with a hint if missing."""
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError as exc:
        raise ImportError(
            "the OMPL planners need the optional 'ompl' extra: pip install 'uav-formation[ompl]'"
        ) from exc
    return ob, og, ou


def ompl_available() -> bool:
    """Whether the OMPL bindings can be imported."""
    try:
        _import_ompl()
    except ImportError:
        return False
    return True


class OMPLPlanner(Planner):
    """One OMPL geometric planner; subclasses name the OMPL class.

    Args:
        config: the common planner parameters (δ_max is the range; ε_goal and δ_safe come
            from the problem).
        **options: :class:`OMPLConfig` field overrides, or ``ompl=OMPLConfig(...)``.

    Raises:
        ValueError: unknown option or out-of-range value (the message names the key).
    """

    name = "ompl"
    ompl_class = ""
    has_iterations = True  # whether the planner has an iteration counter to stop on

    def __init__(self, config: PlannerConfig, **options: Any) -> None:
        base = options.pop("ompl", OMPLConfig())
        if not isinstance(base, OMPLConfig):
            raise ValueError(f"{self.name}.ompl: expected an OMPLConfig, got {type(base).__name__}")
        self.config = config
        self.ompl_config = override(base, options, where=f"{self.name}.")

    # ------------------------------------------------------------------------- hooks

    def _configure(self, planner: Any, settings: dict[str, object]) -> None:
        """Set the planner's parameters and record them in ``settings``."""
        planner.setRange(self.config.delta_max)
        settings["range"] = self.config.delta_max

    def _progress(self, planner: Any) -> int:
        """Iterations (or samples, for BIT*) done so far."""
        return int(planner.numIterations())

    # ------------------------------------------------------------------------- solve

    def _solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator
    ) -> PlanResult:
        global _process_seed
        ob, og, ou = _import_ompl()
        if not hasattr(og, self.ompl_class):
            raise ImportError(f"{self.name}: this OMPL build has no geometric.{self.ompl_class}")
        cfg = self.ompl_config
        seed = int(rng.integers(1, _SEED_MAX))
        if _process_seed is None:
            ou.setLogLevel(ou.LOG_WARN)
            ou.RNG.setSeed(seed)
            _process_seed = seed
            seed_effective = True
        else:
            seed_effective = False
        t0 = time.perf_counter()
        lo = np.asarray(problem.bounds_min, dtype=np.float64)
        hi = np.asarray(problem.bounds_max, dtype=np.float64)
        space = ob.RealVectorStateSpace(3)
        bounds = ob.RealVectorBounds(3)
        for k in range(3):
            bounds.setLow(k, float(lo[k]))
            bounds.setHigh(k, float(hi[k]))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        world, margin = problem.world, problem.margin

        def is_valid(state: Any) -> bool:
            point = np.array([[state[0], state[1], state[2]]])
            return bool(world.is_free(point, margin)[0])

        si.setStateValidityChecker(is_valid)
        resolution = cfg.resolution_m / float(space.getMaximumExtent())
        si.setStateValidityCheckingResolution(resolution)
        si.setup()
        start, goal = space.allocState(), space.allocState()
        for k in range(3):
            start[k] = float(problem.start[k])
            goal[k] = float(problem.goal[k])
        pdef = ob.ProblemDefinition(si)
        pdef.setStartAndGoalStates(start, goal, float(problem.goal_tolerance))
        pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
        planner = getattr(og, self.ompl_class)(si)
        settings: dict[str, object] = {
            **asdict(cfg),
            "ompl_class": self.ompl_class,
            "ompl_seed": seed,
            "seed_effective": seed_effective,
            "validity_resolution": resolution,
            "validity_resolution_m": resolution * float(space.getMaximumExtent()),
            "goal_threshold": float(problem.goal_tolerance),
            "margin": margin,
            "objective": "path_length",
        }
        self._configure(planner, settings)
        planner.setProblemDefinition(pdef)
        planner.setup()

        iterations = budget.iterations if self.has_iterations else None
        seconds = budget.seconds
        if iterations is None and seconds is None:
            seconds = cfg.fallback_seconds
        settings["stop"] = (
            "iterations+time"
            if iterations is not None and seconds is not None
            else "iterations"
            if iterations is not None
            else "time"
        )
        deadline = math.inf if seconds is None else t0 + seconds
        snap_at = (
            sorted({max(1, math.ceil(f * iterations)) for f in SNAPSHOT_FRACTIONS})
            if cfg.snapshots and iterations
            else []
        )
        snapshots: dict[int, tuple[FloatArray, IntArray]] = {}
        trace: list[float] = []
        state = {"t_first": math.nan, "done": 0}

        # the termination callback reaches the planner through `refs`, cleared after the
        # solve, so no Python ↔ C++ reference cycle outlives it
        refs: dict[str, Any] = {"planner": planner, "si": si}

        def terminate() -> bool:
            pl = refs["planner"]
            done = self._progress(pl) if self.has_iterations else 0
            state["done"] = done
            best = float(pl.bestCost().value())
            if math.isnan(state["t_first"]) and math.isfinite(best):
                state["t_first"] = time.perf_counter() - t0
            if self.has_iterations and done > len(trace):
                trace.extend([best] * (done - len(trace)))
            while snap_at and done >= snap_at[0]:
                snapshots[snap_at.pop(0)] = _planner_tree(ob, refs["si"], pl)
            if iterations is not None and done >= iterations:
                return True
            return time.perf_counter() >= deadline

        if iterations == 0:
            status = "not run"
        else:
            ptc = ob.PlannerTerminationCondition(terminate)
            status = str(planner.solve(ptc))
            del ptc
        refs.clear()
        settings["status"] = status
        exact = bool(pdef.hasExactSolution())
        raw = _solution_states(pdef) if exact else np.zeros((0, 3))
        path = raw.copy()
        if exact and cfg.simplify:
            simplifier = og.PathSimplifier(si)
            solution = pdef.getSolutionPath()
            simplifier.simplifyMax(solution)
            path = _path_states(solution)
        if exact and cfg.connect_goal and len(path):
            tail = np.stack([path[-1], np.asarray(problem.goal, dtype=np.float64)])
            if np.linalg.norm(tail[1] - tail[0]) > 1e-9 and check_path(world, tail, margin):
                path = np.vstack([path, tail[1:]])
                settings["goal_connected"] = True
            else:
                settings["goal_connected"] = False
        collision = bool(exact and not check_path(world, path, margin))
        settings["collision"] = collision
        solved = exact and not collision
        nodes, parents = _planner_tree(ob, si, planner)
        if iterations is not None:
            snapshots[iterations] = (nodes, parents)
        if not solved:
            path = np.zeros((0, 3))
        return PlanResult(
            planner=self.name,
            solved=solved,
            path=path,
            cost=path_length(path) if solved else math.inf,
            iterations=int(state["done"]) if self.has_iterations else 0,
            num_nodes=len(nodes),
            time_first_solution=state["t_first"] if solved else math.nan,
            total_time=time.perf_counter() - t0,
            tree_nodes=nodes,
            tree_parents=parents,
            best_cost_trace=np.asarray(trace, dtype=np.float64),
            raw_path=raw,
            settings=settings,
            tree_snapshots=snapshots,
        )


def _path_states(path: Any) -> FloatArray:
    """(K, 3) waypoints of an ``og.PathGeometric``."""
    n = int(path.getStateCount())
    return np.array([[path.getState(i)[k] for k in range(3)] for i in range(n)]).reshape(n, 3)


def _solution_states(pdef: Any) -> FloatArray:
    """(K, 3) waypoints of the problem definition's best solution."""
    return _path_states(pdef.getSolutionPath())


def _planner_tree(ob: Any, si: Any, planner: Any) -> tuple[FloatArray, IntArray]:
    """(M, 3) tree vertex positions and (M,) parents (−1 for the root) of the planner's graph.

    Graph vertices with no edge (BIT*'s unconnected samples) are left out; the start vertex
    is kept.
    """
    data = ob.PlannerData(si)
    planner.getPlannerData(data)
    m = int(data.numVertices())
    nodes = np.zeros((m, 3))
    parents = np.full(m, -1, dtype=np.int64)
    for i in range(m):
        s = data.getVertex(i).getState()
        nodes[i] = (s[0], s[1], s[2])
        for j in data.getEdges(i):
            parents[int(j)] = i
    keep = parents >= 0
    keep[parents[keep]] = True
    if m and data.numStartVertices():
        keep[int(data.getStartIndex(0))] = True
    idx = np.flatnonzero(keep)
    remap = np.full(m, -1, dtype=np.int64)
    remap[idx] = np.arange(len(idx))
    par = parents[idx]
    return nodes[idx], np.where(par >= 0, remap[np.maximum(par, 0)], -1)


class OMPLRRTStar(OMPLPlanner):
    """OMPL ``geometric.RRTstar``: k-nearest rewiring by default (``OMPLConfig.k_nearest``;
    False for the r-disc), range δ_max, iteration stop."""

    name = "ompl_rrt_star"
    ompl_class = "RRTstar"

    def _configure(self, planner: Any, settings: dict[str, object]) -> None:
        super()._configure(planner, settings)
        planner.setKNearest(self.ompl_config.k_nearest)
        settings["k_nearest"] = self.ompl_config.k_nearest
        settings["rewire_factor"] = float(planner.getRewireFactor())
        settings["goal_bias"] = float(planner.getGoalBias())
        settings["rewire_radius_cap"] = (
            None if self.ompl_config.k_nearest else self.config.delta_max
        )


class OMPLInformedRRTStar(OMPLRRTStar):
    """OMPL ``geometric.InformedRRTstar``."""

    name = "ompl_informed_rrt_star"
    ompl_class = "InformedRRTstar"


class OMPLBITStar(OMPLPlanner):
    """OMPL ``geometric.BITstar`` (N_b samples per batch, η_BIT rewire factor, sample stop).

    One iteration of the budget is one sample: the planner stops once
    ``Budget.iterations`` samples have been batched and processed.
    """

    name = "ompl_bit_star"
    ompl_class = "BITstar"

    def _configure(self, planner: Any, settings: dict[str, object]) -> None:
        planner.setName("BITstar")  # the default name is reserved for the k-nearest version
        planner.setSamplesPerBatch(self.ompl_config.batch_size)
        planner.setRewireFactor(self.ompl_config.eta)
        planner.setUseKNearest(False)
        settings["samples_per_batch"] = self.ompl_config.batch_size
        settings["rewire_factor"] = self.ompl_config.eta
        settings["k_nearest"] = False
        settings["radius_clamp"] = "none (OMPL has no r_min/r_max)"

    def _progress(self, planner: Any) -> int:
        # numBatches() counts the batch in progress; completed samples are one batch fewer.
        return max(0, int(planner.numBatches()) - 1) * self.ompl_config.batch_size


class OMPLAORRTC(OMPLPlanner):
    """OMPL ``geometric.AORRTC`` (asymptotically optimal RRT-Connect; time stop only)."""

    name = "ompl_aorrtc"
    ompl_class = "AORRTC"
    has_iterations = False


OMPL_PLANNERS: dict[str, Callable[..., OMPLPlanner]] = {
    "ompl_rrt_star": OMPLRRTStar,
    "ompl_informed_rrt_star": OMPLInformedRRTStar,
    "ompl_bit_star": OMPLBITStar,
    "ompl_aorrtc": OMPLAORRTC,
}

__all__ = [
    "OMPLAORRTC",
    "OMPL_PLANNERS",
    "OMPLBITStar",
    "OMPLInformedRRTStar",
    "OMPLPlanner",
    "OMPLRRTStar",
    "ompl_available",
]
