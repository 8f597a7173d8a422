"""Benchmark the hierarchical controller's step alone, per UAV, on one core.

    python scripts/bench_controller.py [--repeats 5] [--steps 600] [--num-uavs 5 20]
        [--batched 64]

Records the observations of a ``paper_urban`` flight (the controller flying it, ``--steps``
steps), then times, on those recorded observations:

* ``policy``: the policy call ``controller(obs)`` (a dict of N observations in, N actions out:
  what a PettingZoo loop pays), and
* ``law``: :meth:`HierarchicalController.control` on the (N, size) array (the control law);
* with ``--batched B``: :class:`baselines.BatchedController` on B copies of each step's
  observations (B·N rows in one call).

Each is reported in µs per UAV per step, the median over ``--repeats`` passes. Target
(issue 21): the whole controller step ≤ 50 µs per UAV.
"""

from __future__ import annotations

import argparse
import functools
import statistics
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from baselines import BatchedController, HierarchicalController
from uav_env.cli.checks import run_script


def _record(num_uavs: int, steps: int) -> tuple[HierarchicalController, list[dict[str, Any]]]:
    from uav_env.env import UAVFormationEnv

    env = UAVFormationEnv("paper_urban", num_uavs, max_cycles=steps)
    ctrl = HierarchicalController.for_env(env)
    obs, _ = env.reset(seed=0)
    ctrl.reset()
    seen = []
    while env.agents:
        seen.append({a: np.asarray(o) for a, o in obs.items()})
        obs, *_ = env.step(ctrl(obs))
    env.close()
    return ctrl, seen


def _time(fn: Callable[[Any], object], calls: Sequence[Any], uavs: int) -> float:
    """µs per UAV per call of ``fn`` over ``calls``."""
    t0 = time.perf_counter()
    for c in calls:
        fn(c)
    return (time.perf_counter() - t0) / len(calls) / uavs * 1e6


def _law(ctrl: HierarchicalController, call: tuple[Any, Any]) -> object:
    return ctrl.control(*call)


def _many(batched: BatchedController, active: Any, obs: Any) -> object:
    return batched(obs, active)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--num-uavs", type=int, nargs="+", default=[5, 20])
    ap.add_argument("--batched", type=int, default=64)
    args = ap.parse_args(argv)
    print("| N | policy µs/UAV | law µs/UAV | batched B·N rows | batched µs/UAV |")
    print("|---|---|---|---|---|")
    worst = 0.0
    for n in args.num_uavs:
        ctrl, seen = _record(n, args.steps)
        arrays = [np.stack([o[a] for a in sorted(o, key=lambda a: int(a[4:]))]) for o in seen]
        index = [np.asarray(sorted(int(a[4:]) for a in o), dtype=np.int64) for o in seen]
        full = [(x, i) for x, i in zip(arrays, index, strict=True) if len(i) == n]
        batched = BatchedController(ctrl, args.batched)
        active = np.ones((args.batched, n), dtype=bool)
        law = functools.partial(_law, ctrl)
        many = functools.partial(_many, batched, active)
        stacks = [np.broadcast_to(x, (args.batched, *x.shape)).copy() for x, _ in full[:100]]
        pol, raw, bat = [], [], []
        for _ in range(args.repeats):
            ctrl.reset()
            pol.append(_time(ctrl, seen, n))
            raw.append(_time(law, full, n))
            bat.append(_time(many, stacks, args.batched * n))
        p, r, b = (statistics.median(v) for v in (pol, raw, bat))
        worst = max(worst, p)
        print(f"| {n} | {p:.1f} | {r:.1f} | {args.batched * n} | {b:.1f} |")
    print(
        f"\nmedians over {args.repeats} passes of {args.steps} recorded paper_urban steps; "
        f"target: the policy step ≤ 50 µs per UAV ({'met' if worst <= 50 else 'missed'})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(run_script(main))
