"""Re-run the controller tuning comparison of docs/results/controller_tuning.md and print tables.

The hierarchical controller (``baselines.HierarchicalController``) flies complete missions
with 5 UAVs: ``paper_urban`` with the global path of each plan seed, and random cities
(``random_city(seed)``, each with its own DASRRT* path). Every candidate is a set of
configuration overrides on top of the defaults. ``final`` is the tuned gains with the
hysteresis band 0.1 they were tuned with; ``final,eta_hyst=0`` is the defaults themselves
(the reproductions run the paper's switching rule, without a band).

Default (the tuning comparison, on the tuning seeds: paper_urban plan seeds 0–4, random
cities 1000–1029)::

    python scripts/tune_controller.py [--candidates first_gains final ...] [--processes 2]

``--shapes`` compares the 7- and 9-UAV shapes (V and wedge) with the ``final`` gains on
paper_urban plan seeds 0–4.
The results on seeds the tuning did not use come from the formation experiments
(``uav-formation experiment formation table7|table8|generalisation``,
docs/results/formation.md).

Set ``--cache-dir`` to keep the planned paths on disk between runs (planning is a few seconds
per scene). A flight takes 4–9 s of CPU; ``--processes`` flights run at once.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from uav_env.cli.checks import run_script

#: the gains of commit abc1593 (the first hand-picked ones), as overrides of the defaults
FIRST_GAINS: dict[str, dict[str, Any]] = {
    "controller": {
        "k2o": 2.0, "k4o": 0.3, "n": 0.3, "k1f": 1.0, "k2f": 1.5, "drag_ff": 0.0, "eta1": 0.5,
        "eta_hyst": 0.0, "delta_f": 6.0, "k1min": 0.2, "k3_0": 1.0, "k_att1": 1.0, "k_att2": 3.0,
    },
    "leader": {"gamma1": 1.2, "k_rep": 4.0, "k_form0": 0.6},
}  # fmt: skip


def _with(base: dict[str, dict[str, Any]], **groups: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """``base`` with the fields of ``groups`` replaced (a new nested dict)."""
    out = {g: dict(v) for g, v in base.items()}
    for g, v in groups.items():
        out.setdefault(g, {}).update(v)
    return out


#: the tuned gains as the search chose them: the defaults with the hysteresis band 0.1
FINAL: dict[str, dict[str, Any]] = {"controller": {"eta_hyst": 0.1}}

#: candidate name -> overrides of the defaults, in the order of the tuning table
CANDIDATES: dict[str, dict[str, dict[str, Any]]] = {
    # the first hand-picked gains, and the same with the drag feed-forward alone
    "first_gains": FIRST_GAINS,
    "first_gains+drag_ff": _with(FIRST_GAINS, controller={"drag_ff": 1.0}),
    # the best of the first random search (a faster leader: γ1 = 1.4, cruise 2.3 m/s)
    "search1_best": {
        "controller": {
            "k1f": 1.5, "k2f": 2.0, "k1min": 0.38, "k2o": 4.52, "n": 0.3, "k3_0": 0.84,
            "k4o": 0.32, "eta1": 0.47, "delta_f": 6.67, "k_att1": 0.92, "k_att2": 2.85,
            "eta_hyst": 0.1,
        },
        "leader": {"gamma1": 1.4, "k_form0": 0.57, "k_rep": 9.0},
    },
    # the final gains with one of their choices undone; without the band they are the defaults
    "final,drag_ff=0": _with(FINAL, controller={"drag_ff": 0.0}),
    "final,eta_hyst=0": {},
    "final,k_att2=2.85": _with(FINAL, controller={"k_att2": 2.85}),
    "final,n=0.3,k2o=4.5": _with(FINAL, controller={"n": 0.3, "k2o": 4.5}),
    "final,k_rep=9": _with(FINAL, leader={"k_rep": 9.0}),
    "final": FINAL,
}  # fmt: skip


@dataclasses.dataclass(frozen=True)
class Flight:
    """One flight to run: the scene (``paper_urban`` plan seed or random city), the UAVs, the
    policy and the configuration overrides."""

    label: str
    overrides: dict[str, dict[str, Any]]
    plan_seed: int = 0
    city: int | None = None
    num_uavs: int = 5
    formation: str | None = None
    policy: str = "hierarchical"
    cache_dir: str = ""


def _env(f: Flight) -> Any:
    """The env of a flight."""
    from uav_env import urban_formation_v1
    from uav_env.scenario.random_city import random_city

    cfg = _with(f.overrides, mission={"plan_seed": f.plan_seed, "cache_dir": f.cache_dir})
    if f.city is not None:
        scene = random_city(f.city)
        return urban_formation_v1.parallel_env(scenario=scene, num_uavs=f.num_uavs, config=cfg)
    env = urban_formation_v1.parallel_env(
        scenario="paper_urban", num_uavs=f.num_uavs, formation=f.formation, config=cfg
    )
    return env


def fly(f: Flight) -> dict[str, Any]:
    """Fly one mission; its episode summary (with the controller's modes) and extra figures."""
    from baselines import POLICIES
    from uav_env.task.metrics import formation_summary, summary_kwargs

    env = _env(f)
    policy = POLICIES[f.policy].for_env(env)
    t0 = time.perf_counter()
    obs, _ = env.reset(seed=0)
    policy.reset(0)
    dt = env.config.dynamics.dt
    waiting = 0.0
    while env.agents:
        obs, *_ = env.step(policy(obs))
        rep = env.leader.last_forces.get("rep")
        if rep is not None and float(np.linalg.norm(rep)) > 0.5:  # a moving obstacle holds it
            waiting += dt
    traj = env.trajectory()
    modes = policy.diagnostics()["mode"]  # (T - 1, N), one row per step
    modes = np.vstack([np.ones((1, modes.shape[1])), modes])[: traj.t.size]
    modes = np.where(modes == 0, 1, modes).astype(np.int64)  # finished UAVs: no mode
    s = formation_summary(dataclasses.replace(traj, modes=modes), **summary_kwargs(env.config))
    env.close()
    return {
        "label": f.label, "plan_seed": f.plan_seed, "city": f.city, "policy": f.policy,
        "success": bool(s["success"]), "target_reached": bool(s["target_reached"]),
        "collisions": int(s["collisions"]), "trapped": bool(s["trapped"]),
        "min_obstacle_distance": float(s["min_obstacle_distance"]),
        "min_uav_distance": float(s["min_uav_distance"]),
        "mean_formation_error": float(s["mean_formation_error"]),
        "max_oscillation": float(s["max_oscillation"]),
        "flight_time": float(s["flight_time"]), "mode_switches": int(s["mode_switches"]),
        "recovery_time": float(s["recovery_time"]), "waiting": waiting,
        "seconds": time.perf_counter() - t0,
    }  # fmt: skip


def _run(flights: Sequence[Flight], processes: int) -> list[dict[str, Any]]:
    with ProcessPoolExecutor(processes) as ex:
        return list(ex.map(fly, flights))


def _mean(xs: Sequence[float]) -> float:
    xs = [x for x in xs if math.isfinite(x)]
    return statistics.fmean(xs) if xs else math.nan


def _f(x: float, digits: int) -> str:
    """``x`` to ``digits`` decimals, or ``–`` when there is none (e.g. no successful flight)."""
    return f"{x:.{digits}f}" if math.isfinite(x) else "–"


def _row(rows: Sequence[dict[str, Any]]) -> dict[str, str]:
    """Aggregate figures of some flights (means over the flights; time over the successes)."""
    ok = [r for r in rows if r["success"]]
    return {
        "success": f"{len(ok)}/{len(rows)}",
        "collisions": str(sum(r["collisions"] for r in rows)),
        "trapped": str(sum(r["trapped"] for r in rows)),
        "mean err (m)": _f(_mean([r["mean_formation_error"] for r in rows]), 2),
        "worst err (m)": f"{max(r['mean_formation_error'] for r in rows):.2f}",
        "time (s)": _f(_mean([r["flight_time"] for r in ok]), 0),
        "min obs (m)": f"{min(r['min_obstacle_distance'] for r in rows):.2f}",
        "min UAV (m)": f"{min(r['min_uav_distance'] for r in rows):.2f}",
        "switches": _f(_mean([r["mode_switches"] for r in rows]), 0),
        "recovery (s)": _f(_mean([r["recovery_time"] for r in rows]), 1),
        "max osc (m)": _f(_mean([r["max_oscillation"] for r in rows]), 3),
        "waiting (s)": _f(_mean([r["waiting"] for r in rows]), 1),
    }


def _table(
    title: str, named: Sequence[tuple[str, Sequence[dict[str, Any]]]], cols: Sequence[str]
) -> None:
    print(f"\n{title}\n")
    head = ["", *cols]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for name, rows in named:
        agg = _row(rows)
        print("| " + " | ".join([name, *(agg[c] for c in cols)]) + " |", flush=True)


def _details(rows: Sequence[dict[str, Any]]) -> None:
    for r in rows:
        scene = f"city {r['city']}" if r["city"] is not None else f"plan seed {r['plan_seed']}"
        print(
            f"  {r['label']:<26} {r['policy']:<15} {scene:<14} success={r['success']!s:<5} "
            f"collisions={r['collisions']} err={r['mean_formation_error']:.2f} "
            f"time={r['flight_time']:.1f} min_obs={r['min_obstacle_distance']:.2f} "
            f"min_uav={r['min_uav_distance']:.2f} switches={r['mode_switches']} "
            f"waiting={r['waiting']:.1f}"
        )


PAPER_COLS = ("success", "collisions", "mean err (m)", "worst err (m)", "time (s)", "min obs (m)",
              "min UAV (m)", "switches", "waiting (s)")  # fmt: skip
CITY_COLS = ("success", "collisions", "trapped", "mean err (m)", "time (s)", "min obs (m)",
             "min UAV (m)")  # fmt: skip


def tuning(args: argparse.Namespace) -> None:
    names = args.candidates or list(CANDIDATES)
    flights = [
        Flight(n, CANDIDATES[n], plan_seed=s, cache_dir=args.cache_dir)
        for n in names
        for s in args.plan_seeds
    ] + [
        Flight(n, CANDIDATES[n], city=c, cache_dir=args.cache_dir)
        for n in names
        for c in args.cities
    ]
    rows = _run(flights, args.processes)
    seeds = " ".join(map(str, args.plan_seeds))
    _table(
        f"paper_urban, 5 UAVs, plan seeds {seeds}",
        [(n, [r for r in rows if r["label"] == n and r["city"] is None]) for n in names],
        PAPER_COLS,
    )
    _table(
        f"random cities {args.cities[0]}–{args.cities[-1]} ({len(args.cities)}), 5 UAVs",
        [(n, [r for r in rows if r["label"] == n and r["city"] is not None]) for n in names],
        CITY_COLS,
    )
    if args.verbose:
        _details(rows)


def shapes(args: argparse.Namespace) -> None:
    flights = [
        Flight(f"{n} UAVs {shape}", FINAL, plan_seed=s, num_uavs=n, formation=shape,
               cache_dir=args.cache_dir)
        for n in (7, 9)
        for shape in ("v", "wedge")
        for s in args.plan_seeds
    ]  # fmt: skip
    rows = _run(flights, args.processes)
    labels = list(dict.fromkeys(f.label for f in flights))
    seeds = " ".join(map(str, args.plan_seeds))
    _table(
        f"paper_urban, 7 and 9 UAVs, plan seeds {seeds}",
        [(n, [r for r in rows if r["label"] == n]) for n in labels],
        PAPER_COLS,
    )
    if args.verbose:
        _details(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shapes", action="store_true", help="7/9-UAV shapes on the tuning seeds")
    ap.add_argument("--candidates", nargs="+", choices=list(CANDIDATES), help="subset to fly")
    ap.add_argument("--plan-seeds", type=int, nargs="+", default=None,
                    help="paper_urban plan seeds (default 0–4)")  # fmt: skip
    ap.add_argument("--cities", type=int, nargs="+", default=None,
                    help="random-city seeds (default 1000–1029)")  # fmt: skip
    ap.add_argument("--processes", type=int, default=2, help="flights at once")
    ap.add_argument("--cache-dir", default="", help="on-disk path cache (mission.cache_dir)")
    ap.add_argument("--verbose", action="store_true", help="print every flight")
    args = ap.parse_args(argv)
    args.plan_seeds = args.plan_seeds or list(range(5))
    args.cities = args.cities or list(range(1000, 1030))
    t0 = time.perf_counter()
    if args.shapes:
        shapes(args)
    else:
        tuning(args)
    print(f"\n{time.perf_counter() - t0:.0f} s with {args.processes} processes")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_script(main))
