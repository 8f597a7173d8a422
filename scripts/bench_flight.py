"""Benchmark the full mission: plan ``paper_urban`` with DASRRT* and fly its formation with a
policy, on one core, and print how much faster than real time it runs.

    python scripts/bench_flight.py [--policy hierarchical] [--repeats 3] [--num-uavs 5]

Each repeat builds a fresh env in a fresh process-level path cache (so the plan is timed),
resets it and flies to the episode's end; planning, flight and the total are reported as
medians over the repeats, with the simulated time and the real-time factor
(simulated seconds per wall second). Target (issue 10): ≥ 100× real time, planning included.
"""

from __future__ import annotations

import argparse
import statistics
import time

from uav_env.cli.checks import run_script


def _one(policy_name: str, num_uavs: int, seed: int) -> tuple[float, float, float, int, bool]:
    from baselines import POLICIES
    from uav_env.env import UAVFormationEnv
    from uav_env.guidance.mission import path_cache

    path_cache().clear()
    # the on-disk cache off too: a hit there would time a lookup, not the plan
    env = UAVFormationEnv("paper_urban", num_uavs, config={"mission": {"cache_dir": ""}})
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", default="hierarchical", help="a baselines.POLICIES name")
    ap.add_argument("--num-uavs", type=int, default=5, help="follower UAVs")
    ap.add_argument("--repeats", type=int, default=3, help="runs; medians reported")
    ap.add_argument("--seed", type=int, default=0, help="episode seed")
    args = ap.parse_args(argv)
    if args.repeats < 1 or args.num_uavs < 1:
        ap.error("--repeats and --num-uavs must be ≥ 1")
    runs = [_one(args.policy, args.num_uavs, args.seed) for _ in range(args.repeats)]
    plan = statistics.median(r[0] for r in runs)
    fly = statistics.median(r[1] for r in runs)
    total = statistics.median(r[0] + r[1] for r in runs)
    sim, steps, ok = runs[0][2], runs[0][3], runs[0][4]
    print(f"paper_urban, {args.num_uavs} UAVs, {args.policy}, median of {args.repeats} runs")
    print("| plan s | flight s | total s | simulated s | steps | µs/step (flight) | × real time |")
    print("|---|---|---|---|---|---|---|")
    print(
        f"| {plan:.2f} | {fly:.2f} | {total:.2f} | {sim:.1f} | {steps} | "
        f"{1e6 * fly / max(steps, 1):.0f} | {sim / total:.1f} |"
    )
    print(f"mission {'succeeded' if ok else 'failed'}; target: ≥ 100× real time")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_script(main))
