"""Benchmark ``urban_formation_v1`` env steps per second beside PettingZoo MPE2 simple_spread.

Random actions (pre-drawn, so action sampling is not timed), no rendering; the timed part is
``env.step`` only (resets happen outside the clock). For each N the median over ``--repeats``
runs of ``--steps`` steps is printed, with the cost per step and per step per UAV, next to
MPE2 ``simple_spread_v4`` (continuous actions) at the same N when ``mpe2`` is installed.
Target (issue 4): ≥ 4,000 steps/s at N = 5 including the PyBullet perception queries, and a
cost per step no worse than linear in N up to 20.

    python scripts/bench_env.py [--scene paper_urban] [--sizes 3 5 9 20] [--steps 2000]
        [--iterations 7000] [--seconds S] [--config run.yaml] [--set GROUP.FIELD=VALUE ...]

``--vector`` times the batched vector env instead (``uav_env.make_vector_env``: env-steps/s =
missions stepped per second, ``--batches`` B × ``--sizes`` N, default B = 1 32 256, N = 5 20)
in both sensing modes (``env.sensing`` = ``bullet``, the default, and ``analytic``) beside
VMAS ``navigation`` on the CPU (one torch thread) at the same B and N and MPE2
``simple_spread_v4`` (one env), with the memory each mission adds, and ends with the line
``B=256 N=5 ours/VMAS: <ratio>`` (the faster mode's, named on the line before). VMAS and MPE2
are the ``bench`` extra (``pip install -e '.[bench]'``).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import sys
import time
from typing import Any

import numpy as np

from uav_env.cli.checks import HelpFormatter, resident_mb, run_script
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


def _vector_rate(venv: Any, steps: int, repeats: int, b: int, n: int) -> float:
    """Median missions stepped per second over ``repeats`` runs of ``steps`` batched steps."""
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, size=(min(steps, 50), b, n, 3)).astype(np.float32)
    for t in range(min(5, steps)):  # warm up
        venv.step(actions[t % len(actions)])
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for t in range(steps):
            venv.step(actions[t % len(actions)])
        rates.append(steps * b / (time.perf_counter() - t0))
    return statistics.median(rates)


def _vmas_rate(b: int, n: int, steps: int, repeats: int) -> float:
    """Median env-steps/s of VMAS navigation (B envs, N agents, CPU, one torch thread)."""
    import torch
    import vmas

    torch.set_num_threads(1)
    env = vmas.make_env(
        scenario="navigation", num_envs=b, device="cpu", continuous_actions=True, n_agents=n,
        seed=0,
    )  # fmt: skip
    env.reset()
    gen = torch.Generator().manual_seed(0)
    acts = [[torch.rand(b, 2, generator=gen) * 2 - 1 for _ in range(n)] for _ in range(8)]
    for t in range(5):
        env.step(acts[t % 8])
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for t in range(steps):
            env.step(acts[t % 8])
        rates.append(steps * b / (time.perf_counter() - t0))
    return statistics.median(rates)


def _vector_table(
    scene: Any, path: np.ndarray, cfg: Any, batches: list[int], sizes: list[int],
    args: argparse.Namespace, have_mpe: bool,
) -> int:  # fmt: skip
    """The ``--vector`` table (module docstring)."""
    from uav_env import make_vector_env

    have_vmas = True
    try:
        import vmas  # noqa: F401
    except ImportError as exc:
        print(f"VMAS comparison disabled: {exc} (pip install -e '.[bench]')", file=sys.stderr)
        have_vmas = False
    total = args.steps
    print(f"env-steps/s (missions × steps per second), median of {args.repeats} runs of "
          f"≈{total} env-steps, random actions, one process, one thread")  # fmt: skip
    modes = ("bullet", "analytic")
    head = (f"{'B':>4} {'N':>3} | {'bullet':>8} | {'analytic':>8} | {'µs/env-step':>11}"
            f" | {'MB/mission':>10} | {'VMAS nav':>9} | {'ours/VMAS':>9}")  # fmt: skip
    print(head)
    print("-" * len(head))
    ratio_256_5: tuple[float, str] | None = None
    for n in sizes:
        for b in batches:
            steps = max(10, total // b)
            rates, per_mission = {}, math.nan
            for mode in modes:
                mode_cfg = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, sensing=mode))
                before = resident_mb()
                venv = make_vector_env(
                    num_envs=b, scenario=scene, num_uavs=n, path=path,
                    max_cycles=args.max_cycles, config=mode_cfg,
                )  # fmt: skip
                venv.reset(seed=0)
                if mode == modes[0]:
                    per_mission = (resident_mb() - before) / b
                rates[mode] = _vector_rate(venv, steps, args.repeats, b, n)
                venv.close()
            best = max(modes, key=lambda m: rates[m])
            ours = rates[best]
            vm = _vmas_rate(b, n, steps, args.repeats) if have_vmas else math.nan
            if b == 256 and n == 5:
                ratio_256_5 = (ours / vm, best)
            print(f"{b:>4} {n:>3} | {rates['bullet']:>8.0f} | {rates['analytic']:>8.0f}"
                  f" | {1e6 / ours:>11.1f} | {per_mission:>10.2f} | {vm:>9.0f}"
                  f" | {ours / vm:>9.2f}", flush=True)  # fmt: skip
    if have_mpe:
        print("\none env (the parallel env's step, PettingZoo API) beside MPE2 simple_spread_v4:")
        for n in sizes:
            env = _ours(scene, n, path, args.max_cycles, cfg)
            one = _median_rate(env, args.steps, args.repeats, -1.0, 1.0)
            env.close()
            menv = _mpe(n, args.max_cycles)
            mpe = _median_rate(menv, args.steps, args.repeats, 0.0, 1.0)
            menv.close()
            print(f"  N={n}: ours {one:.0f} steps/s, MPE2 {mpe:.0f} steps/s, ours/MPE2 "
                  f"{one / mpe:.2f}")  # fmt: skip
    if ratio_256_5 is not None:
        print(f"(µs/env-step and ours/VMAS: the faster mode; at B=256 N=5 env.sensing "
              f"{ratio_256_5[1]})")  # fmt: skip
        print(f"B=256 N=5 ours/VMAS: {ratio_256_5[0]:.2f}")
    return 0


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
    ap.add_argument("--vector", action="store_true", help="time the batched vector env")
    ap.add_argument(
        "--batches", type=int, nargs="+", default=[1, 32, 256], help="values of B (--vector)"
    )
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
    if args.vector:
        sizes = args.sizes if args.sizes != [3, 5, 9, 20] else [5, 20]
        return _vector_table(scene, path, cfg, args.batches, sizes, args, have_mpe)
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
