"""Benchmark ``urban_formation_v1`` env steps per second beside PettingZoo MPE2 simple_spread.

Random actions (pre-drawn, so action sampling is not timed), no rendering; the timed part is
``env.step`` only (resets happen outside the clock). For each N the median over ``--repeats``
runs of ``--steps`` steps is printed, with the cost per step and per step per UAV, next to
MPE2 ``simple_spread_v4`` (continuous actions) at the same N when ``mpe2`` is installed.
Target (issue 4): ≥ 4,000 steps/s at N = 5 including the PyBullet perception queries, and a
cost per step no worse than linear in N up to 20.

    python scripts/bench_env.py [--scene paper_urban] [--sizes 3 5 9 20] [--steps 2000]
        [--iterations 7000] [--seconds S] [--config run.yaml] [--set GROUP.FIELD=VALUE ...]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from typing import Any

import numpy as np

from uav_env.cli.checks import HelpFormatter, run_script
from uav_env.cli.common import add_budget_arguments, add_config_arguments, resolve_config


def _time_steps(env: Any, actions: list[dict[str, np.ndarray]], seed: int) -> float:
    """Seconds spent in ``env.step`` over ``len(actions)`` steps (resets untimed)."""
    env.reset(seed=seed)
    spent = 0.0
    for k, table in enumerate(actions):
        if not env.agents:
            env.reset(seed=seed + k + 1)
        step_actions = {a: table[a] for a in env.agents}
        t0 = time.perf_counter()
        env.step(step_actions)
        spent += time.perf_counter() - t0
    return spent


def _draw_actions(
    env: Any, steps: int, rng: np.random.Generator, low: float, high: float
) -> list[dict[str, np.ndarray]]:
    agents = list(env.possible_agents)
    shape = env.action_space(agents[0]).shape
    draws = rng.uniform(low, high, size=(steps, len(agents), *shape)).astype(np.float32)
    return [{a: draws[k, i] for i, a in enumerate(agents)} for k in range(steps)]


def _median_rate(env: Any, steps: int, repeats: int, low: float, high: float) -> float:
    rng = np.random.default_rng(0)
    actions = _draw_actions(env, steps, rng, low, high)
    _time_steps(env, actions[: min(50, steps)], seed=123)  # warm up
    rates = [steps / _time_steps(env, actions, seed=r) for r in range(repeats)]
    return statistics.median(rates)


def _ours(scene: Any, n: int, path: np.ndarray, max_cycles: int, config: Any) -> Any:
    from uav_env.env import UAVFormationEnv

    return UAVFormationEnv(scene, n, path=path, max_cycles=max_cycles, config=config)


def _mpe(n: int, max_cycles: int) -> Any:
    from mpe2 import simple_spread_v4

    return simple_spread_v4.parallel_env(N=n, continuous_actions=True, max_cycles=max_cycles)


def _global_path(
    scene: Any, planner: str, iterations: int, seconds: float | None, config: Any
) -> tuple[np.ndarray, str]:
    """The scene's global path from ``planner`` (``config.planner``'s parameters), or the
    straight line if planning fails."""
    from uav_env.guidance.mission import plan_global_path
    from uav_env.planning import Budget
    from uav_env.sim.world import World

    world = World(scene)
    try:
        path, _ = plan_global_path(
            world, planner=planner, planner_config=config.planner,
            budget=Budget(iterations=iterations, seconds=seconds), seed=0,
            attempts=config.mission.plan_attempts,
        )  # fmt: skip
        return path, f"{planner} ({len(path)} waypoints)"
    except (RuntimeError, ValueError, ImportError) as exc:
        line = np.array([scene.start, scene.goal], dtype=np.float64)
        return line, f"straight line ({planner} failed: {exc})"
    finally:
        world.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=HelpFormatter)
    ap.add_argument("--scene", default="paper_urban", help="shipped scene name or file")
    ap.add_argument("--sizes", type=int, nargs="+", default=[3, 5, 9, 20], help="values of N")
    ap.add_argument("--steps", type=int, default=2000, help="timed steps per run")
    ap.add_argument("--repeats", type=int, default=5, help="runs per size; median reported")
    ap.add_argument("--max-cycles", type=int, default=500, help="episode length")
    ap.add_argument("--planner", default="dasrrt_star", help="planner of the global path")
    add_budget_arguments(ap, iterations=7000)
    ap.add_argument("--no-mpe", action="store_true", help="skip the MPE2 comparison")
    add_config_arguments(ap)
    args = ap.parse_args(argv)
    for flag, value in (
        ("--steps", args.steps), ("--repeats", args.repeats), ("--max-cycles", args.max_cycles),
        *(("--sizes", n) for n in args.sizes),
    ):  # fmt: skip
        if value < 1:
            ap.error(f"{flag}: must be ≥ 1, got {value}")

    from uav_env.scenario.io import get_scene

    try:
        scene = get_scene(args.scene)
        cfg = resolve_config(args.config, args.sets)
    except ValueError as exc:
        ap.error(str(exc))
    path, path_note = _global_path(scene, args.planner, args.iterations, args.seconds, cfg)
    have_mpe = not args.no_mpe
    if have_mpe:
        try:
            _mpe(3, 5).close()
        except Exception as exc:  # any failure only disables the comparison
            print(f"MPE2 comparison disabled: {type(exc).__name__}: {exc}", file=sys.stderr)
            have_mpe = False

    print(f"scene {scene.name}, path: {path_note}")
    print(f"{args.steps} steps × median of {args.repeats} runs, random actions, no rendering")
    head = f"{'N':>3} | {'ours steps/s':>12} | {'µs/step':>8} | {'µs/step/N':>9}"
    if have_mpe:
        head += f" | {'MPE2 steps/s':>12} | {'µs/step':>8} | {'ours/MPE2 cost':>14}"
    print(head)
    print("-" * len(head))
    for n in args.sizes:
        env = _ours(scene, n, path, args.max_cycles, cfg)
        ours = _median_rate(env, args.steps, args.repeats, -1.0, 1.0)
        env.close()
        row = f"{n:>3} | {ours:>12.0f} | {1e6 / ours:>8.1f} | {1e6 / ours / n:>9.1f}"
        if have_mpe:
            menv = _mpe(n, args.max_cycles)
            mpe = _median_rate(menv, args.steps, args.repeats, 0.0, 1.0)
            menv.close()
            row += f" | {mpe:>12.0f} | {1e6 / mpe:>8.1f} | {mpe / ours:>14.2f}"
        print(row, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(run_script(main))
