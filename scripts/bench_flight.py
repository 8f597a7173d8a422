"""Benchmark the full mission: plan ``paper_urban`` with DASRRT* and fly its formation with a
policy, on one core, and print how much faster than real time it runs.

    python scripts/bench_flight.py [--policy hierarchical] [--repeats 3] [--num-uavs 5]
        [--steps S] [--sensing bullet|analytic] [--batched B]

Each repeat builds a fresh env in a fresh process-level path cache (so the plan is timed),
resets it and flies to the episode's end (or ``--steps`` steps); planning, flight and the
total are reported as medians over the repeats, with the simulated time and the real-time
factor (simulated seconds per wall second). Target (issue 20): ≥ 200× real time, planning
included; 1,000 UAVs (``--num-uavs 1000 --steps 200``) ≥ 2×.

``--batched B`` flies B missions at once instead (``uav_env.make_vector_env`` flown by
``baselines.BatchedController``; mission b reset with ``seed + b``) until each has ended its
first episode, and reports the *aggregate* factor: the simulated seconds of those B episodes
per wall second, planning included.
"""

from __future__ import annotations

import argparse
import statistics
import time

from uav_env.cli.checks import run_script


def _config(sensing: str) -> dict[str, dict[str, object]]:
    # the on-disk cache off: a hit there would time a lookup, not the plan
    return {"mission": {"cache_dir": ""}, "env": {"sensing": sensing}}


def _one(
    policy_name: str, num_uavs: int, seed: int, max_steps: int, sensing: str
) -> tuple[float, float, float, int, bool]:
    from baselines import POLICIES
    from uav_env.env import UAVFormationEnv
    from uav_env.guidance.mission import path_cache

    path_cache().clear()
    env = UAVFormationEnv(
        "paper_urban", num_uavs, config=_config(sensing), max_cycles=max_steps or None
    )
    policy = POLICIES[policy_name].for_env(env)
    t0 = time.perf_counter()
    obs, _ = env.reset(seed=seed)
    policy.reset(seed)
    t_plan = time.perf_counter() - t0
    steps = 0
    while env.agents:
        obs, *_ = env.step(policy(obs))
        steps += 1
    t_total = time.perf_counter() - t0
    summary = env.episode_summary or {}
    env.close()
    sim = steps * env.config.dynamics.dt
    return t_plan, t_total - t_plan, sim, steps, bool(summary.get("success"))


def _batched(
    policy_name: str, num_uavs: int, seed: int, max_steps: int, sensing: str, b: int
) -> tuple[float, float, float, int, bool]:
    """:func:`_one` for B missions at once: (plan s, flight s, simulated s of the B first
    episodes, env steps, every mission succeeded)."""
    import numpy as np

    from baselines import POLICIES, BatchedController
    from uav_env import make_vector_env
    from uav_env.guidance.mission import path_cache

    path_cache().clear()
    t0 = time.perf_counter()
    venv = make_vector_env(
        b, "paper_urban", num_uavs=num_uavs, config=_config(sensing), max_cycles=max_steps or None
    )
    ctrl = BatchedController.for_vector_env(venv, POLICIES[policy_name])
    obs, infos = venv.reset(seed=seed)
    t_plan = time.perf_counter() - t0
    length = np.zeros(b, dtype=np.int64)  # each mission's first episode, in steps
    success = np.zeros(b, dtype=bool)
    steps = 0
    while not length.all():
        obs, _, _, _, infos = venv.step(ctrl(obs, infos["active"]))
        steps += 1
        first = infos["mission_done"] & (length == 0)
        length[first] = steps
        success[first] = infos["success"][first]
        ctrl.reset(infos["mission_done"])
    t_total = time.perf_counter() - t0
    venv.close()
    sim = float(length.sum()) * venv.config.dynamics.dt
    return t_plan, t_total - t_plan, sim, steps, bool(success.all())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", default="hierarchical", help="a baselines.POLICIES name")
    ap.add_argument("--num-uavs", type=int, default=5, help="follower UAVs")
    ap.add_argument("--repeats", type=int, default=3, help="runs; medians reported")
    ap.add_argument("--seed", type=int, default=0, help="episode seed")
    ap.add_argument("--steps", type=int, default=0, help="episode step limit (0: the env's)")
    ap.add_argument(
        "--sensing", default="bullet", choices=("bullet", "analytic"), help="env.sensing"
    )
    ap.add_argument("--batched", type=int, default=0, help="B missions at once (0: one env)")
    args = ap.parse_args(argv)
    if args.repeats < 1 or args.num_uavs < 1:
        ap.error("--repeats and --num-uavs must be ≥ 1")
    if args.steps < 0 or args.batched < 0:
        ap.error("--steps and --batched must be ≥ 0")
    common = (args.policy, args.num_uavs, args.seed, args.steps, args.sensing)
    if args.batched:
        runs = [_batched(*common, args.batched) for _ in range(args.repeats)]
    else:
        runs = [_one(*common) for _ in range(args.repeats)]
    plan = statistics.median(r[0] for r in runs)
    fly = statistics.median(r[1] for r in runs)
    total = statistics.median(r[0] + r[1] for r in runs)
    sim, steps, ok = runs[0][2], runs[0][3], runs[0][4]
    what = f"{args.batched} missions at once" if args.batched else "one mission"
    print(
        f"paper_urban, {args.num_uavs} UAVs, {args.policy}, {what}, sensing {args.sensing}, "
        f"median of {args.repeats} runs"
    )
    print("| plan s | flight s | total s | simulated s | steps | µs/step (flight) | × real time |")
    print("|---|---|---|---|---|---|---|")
    print(
        f"| {plan:.2f} | {fly:.2f} | {total:.2f} | {sim:.1f} | {steps} | "
        f"{1e6 * fly / max(steps, 1):.0f} | {sim / total:.1f} |"
    )
    outcome = "every mission succeeded" if ok else "not every mission succeeded"
    print(f"{outcome}; target: ≥ 200× real time (aggregate when batched)")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_script(main))
