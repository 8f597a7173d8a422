"""Benchmark SB3 ``learn()`` throughput on the native vector env: flying UAV-steps per second.

For each policy kind (``ppo``, ``residual``) and each lane layout (in-process, worker
processes) one training of ``--samples`` flying samples runs on the shipped ``paper_urban``
(5 UAVs, DASRRT* path, ``urban_formation_v2``), and its learn() wall time is split into
collecting rollouts (env steps, the controller for the residual, the policy's forward passes)
and the gradient updates. Medians over ``--repeats`` runs; the path is planned before the
clock starts. Target (issue #19): ≥ 10,000 UAV-steps/s on 2 cores.

    python scripts/bench_learn.py [--samples 20000] [--repeats 3] [--lanes 4]
        [--processes 0 2] [--kinds ppo residual] [--batched B ...]

``--batched B`` adds rows of PPO (the same ``TrainSettings`` hyperparameters, one process) on
the batched vector env of B missions (``agents.batched.BatchedVecEnv`` over
``uav_env.make_vector_env(version=2)``: ``urban_formation_v2``, the task the lanes train on),
with ``env.sensing`` = ``--sensing``.
"""

from __future__ import annotations

import argparse
import statistics
import time

from uav_env.cli.checks import HelpFormatter, run_script


def _one(kind: str, lanes: int, processes: int, samples: int, seed: int) -> dict[str, float]:
    """One timed training: flying samples/s of the whole learn(), and the share of it spent
    collecting rollouts."""
    from stable_baselines3.common.callbacks import BaseCallback

    from agents.training import TrainSettings, train
    from agents.vec_env import EnvMaker, FixedScenario
    from uav_env.config import Config

    class Clock(BaseCallback):
        """Times the gradient updates: from a rollout's end to the next one's start."""

        def __init__(self) -> None:
            super().__init__()
            self.update = 0.0
            self._end: float | None = None

        def _on_rollout_start(self) -> None:
            if self._end is not None:
                self.update += time.perf_counter() - self._end

        def _on_rollout_end(self) -> None:
            self._end = time.perf_counter()

        def _on_step(self) -> bool:
            return True

    settings = TrainSettings(
        total_timesteps=samples, lanes=lanes, processes=processes, checkpoint_every=0, seed=seed
    )
    clock = Clock()
    run = train(
        kind, EnvMaker(Config()), FixedScenario("paper_urban", 5), settings, callbacks=[clock]
    )
    return {
        "rate": run.samples / run.wall_time_s,
        "collect_share": 1.0 - clock.update / run.wall_time_s,
    }


def _batched(b: int, samples: int, seed: int, sensing: str) -> float:
    """Flying UAV-steps/s of one PPO learn() of ``samples`` row-steps on B batched missions
    (the rows of finished UAVs, masked out of the buffer, are not counted)."""
    import torch

    from agents.batched import BatchedVecEnv
    from agents.training import MaskedPPO, TrainSettings
    from uav_env import make_vector_env

    s = TrainSettings()
    torch.set_num_threads(1)
    env = make_vector_env(
        num_envs=b, scenario="paper_urban", num_uavs=5, version=2,
        config={"env": {"sensing": sensing}},
    )  # fmt: skip
    venv = BatchedVecEnv(env, seed)
    model = MaskedPPO(
        "MlpPolicy", venv, n_steps=s.n_steps, batch_size=s.batch_size, n_epochs=s.n_epochs,
        learning_rate=s.learning_rate, gamma=s.gamma, gae_lambda=s.gae_lambda,
        clip_range=s.clip_range, ent_coef=s.ent_coef,
        policy_kwargs={"net_arch": list(s.net_arch), "log_std_init": s.log_std_init},
        seed=seed, device="cpu", verbose=0,
    )  # fmt: skip
    from stable_baselines3.common.callbacks import BaseCallback

    class Flying(BaseCallback):
        """Counts the flying samples (rows that acted), as the lanes' trainings do."""

        def __init__(self) -> None:
            super().__init__()
            self.samples = 0

        def _on_step(self) -> bool:
            self.samples += int(venv.acted_mask.sum())
            return True

    flying = Flying()
    t0 = time.perf_counter()
    model.learn(total_timesteps=samples, callback=flying)
    rate = flying.samples / (time.perf_counter() - t0)
    venv.close()
    return rate


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=HelpFormatter)
    ap.add_argument("--samples", type=int, default=20_000, help="flying samples per training")
    ap.add_argument("--repeats", type=int, default=3, help="trainings per row; median reported")
    ap.add_argument("--lanes", type=int, default=4, help="teams flown at once")
    ap.add_argument("--processes", type=int, nargs="+", default=[0, 2], help="worker processes")
    ap.add_argument("--kinds", nargs="+", default=["ppo", "residual"], help="policy kinds")
    ap.add_argument(
        "--batched", type=int, nargs="*", default=[], help="B of PPO rows on the batched env"
    )
    ap.add_argument(
        "--sensing", default="bullet", choices=("bullet", "analytic"), help="the batched env's"
    )
    args = ap.parse_args(argv)
    for flag, value in (("--samples", args.samples), ("--repeats", args.repeats),
                        ("--lanes", args.lanes)):  # fmt: skip
        if value < 1:
            ap.error(f"{flag}: must be ≥ 1, got {value}")
    if any(b < 1 for b in args.batched):
        ap.error("--batched: must be ≥ 1")
    if any(p < 0 for p in args.processes):
        ap.error("--processes: must be ≥ 0")
    bad = sorted(set(args.kinds) - {"ppo", "residual"})
    if bad:
        ap.error(f"--kinds: unknown {', '.join(bad)} (known: ppo, residual)")
    from uav_env import urban_formation_v2

    warm = urban_formation_v2.parallel_env(scenario="paper_urban", num_uavs=5)
    warm.reset(seed=0)  # plans (or reads the cached) global path before any clock
    warm.close()
    print(
        f"paper_urban, 5 UAVs, {args.lanes} lanes, {args.samples} flying samples a training, "
        f"median of {args.repeats}"
    )
    head = f"{'kind':>8} | {'workers':>7} | {'UAV-steps/s':>11} | {'collecting %':>12}"
    print(head)
    print("-" * len(head))
    for kind in args.kinds:
        for processes in args.processes:
            runs = [_one(kind, args.lanes, processes, args.samples, r) for r in range(args.repeats)]
            rate = statistics.median(r["rate"] for r in runs)
            share = statistics.median(r["collect_share"] for r in runs)
            print(f"{kind:>8} | {processes:>7} | {rate:>11.0f} | {100 * share:>12.0f}", flush=True)
    for b in args.batched:
        rate = statistics.median(
            _batched(b, args.samples, r, args.sensing) for r in range(args.repeats)
        )
        print(
            f"batched PPO, B={b} missions (v2 task, sensing {args.sensing}, one process): "
            f"{rate:.0f} UAV-steps/s"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(run_script(main))
