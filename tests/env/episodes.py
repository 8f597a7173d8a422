"""Recorded episodes of the parallel env: what the simulation core must keep reproducing.

:func:`record` flies a few seeded episode streams (random actions and the hierarchical
controller; fixed and random-city scenes; v1 and v2) and returns every step's state, rewards,
ends and an observation digest. ``data/episodes_v1.npz`` holds what it returned at commit
271b5f7, before ``UAVFormationEnv.step`` became a shell over :mod:`uav_env.core`;
``tests/env/test_core.py`` compares today's :func:`record` with it. Regenerate only for a
deliberate change of the episodes: ``python -m tests.env.episodes``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

DATA = Path(__file__).with_name("data") / "episodes_v1.npz"

#: (name, factory kwargs, actions, seed, steps); actions: "random" (uniform each step),
#: "drift" (one random full-thrust direction per UAV and episode: UAVs crash and leave the
#: map) or "controller" (the hierarchical controller)
STREAMS: tuple[tuple[str, dict[str, Any], str, int, int], ...] = (
    ("v1_urban_random", {"scenario": "paper_urban", "num_uavs": 5, "max_cycles": 90},
     "random", 3, 200),
    ("v1_urban_drift", {"scenario": "paper_urban", "num_uavs": 5, "max_cycles": 150},
     "drift", 4, 300),
    ("v1_urban_controller", {"scenario": "paper_urban", "num_uavs": 5}, "controller", 0, 300),
    ("v1_city_drift", {"scenario": "random_city", "num_uavs": 4, "max_cycles": 120},
     "drift", 11, 300),
    ("v1_city_controller", {"scenario": "random_city:7", "num_uavs": 3}, "controller", 2, 200),
    ("v2_urban_drift", {"scenario": "paper_urban", "num_uavs": 3, "version": 2,
                        "max_cycles": 100}, "drift", 5, 250),
)  # fmt: skip


def _make(kwargs: dict[str, Any]) -> Any:
    kw = dict(kwargs)
    if kw.pop("version", 1) == 2:
        from uav_env import urban_formation_v2

        return urban_formation_v2.parallel_env(**kw)
    from uav_env import urban_formation_v1

    return urban_formation_v1.parallel_env(**kw)


def record_stream(kwargs: dict[str, Any], actions: str, seed: int, steps: int) -> dict[str, Any]:
    """Per step: positions (N, 3), velocities, alive, leader position, rewards (N,) (0 for
    finished UAVs), terminations and truncations (N,), and the observations' row sums (N,);
    resets (with seed None) when every UAV is done."""
    from baselines.hierarchical import HierarchicalController

    env = _make(kwargs)
    n = env.num_uavs
    rng = np.random.default_rng(seed + 1000)
    policy = HierarchicalController.for_env(env)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    drift = rng.uniform(-1.0, 1.0, (n, 3)).astype(np.float32)
    out: dict[str, list[Any]] = {k: [] for k in ("p", "v", "alive", "leader", "reward",
                                                  "term", "trunc", "obs_sum", "reset")}  # fmt: skip
    for _ in range(steps):
        if actions == "random":
            act = {a: rng.uniform(-1.0, 1.0, 3).astype(np.float32) for a in env.agents}
        elif actions == "drift":
            act = {a: drift[i] for i, a in enumerate(env.possible_agents) if a in env.agents}
        else:
            act = policy(obs)
        obs, rew, term, trunc, _ = env.step(act)
        row = {a: i for i, a in enumerate(env.possible_agents)}
        r, te, tr, s = np.zeros(n), np.zeros(n, bool), np.zeros(n, bool), np.zeros(n)
        for a, i in row.items():
            if a in rew:
                r[i], te[i], tr[i] = rew[a], term[a], trunc[a]
                s[i] = float(np.asarray(obs[a], dtype=np.float64).sum())
        out["p"].append(env.positions)
        out["v"].append(env.velocities)
        out["alive"].append(env.alive)
        out["leader"].append(env.leader.p)
        out["reward"].append(r)
        out["term"].append(te)
        out["trunc"].append(tr)
        out["obs_sum"].append(s)
        done = not env.agents
        out["reset"].append(done)
        if done:
            obs, _ = env.reset()
            policy.reset()
            drift = rng.uniform(-1.0, 1.0, (n, 3)).astype(np.float32)
    env.close()
    return {k: np.asarray(v) for k, v in out.items()}


def record() -> dict[str, np.ndarray]:
    """Every stream of :data:`STREAMS`, keys ``"<stream>/<field>"``."""
    arrays: dict[str, np.ndarray] = {}
    for name, kwargs, actions, seed, steps in STREAMS:
        for key, value in record_stream(kwargs, actions, seed, steps).items():
            arrays[f"{name}/{key}"] = value
    return arrays


if __name__ == "__main__":
    np.savez_compressed(DATA, **record())
