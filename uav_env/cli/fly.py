"""Fly one mission with a policy and write everything about it.

    uav-formation fly --scenario paper_urban --num-uavs 5 --policy hierarchical --out runs/fly
    uav-formation fly --scenario random_city:7 --policy traditional_apf --set env.init_noise=0.3

Writes to ``--out``: ``summary.json`` (every metric of the episode, ``success``, ``lost``
(the UAVs that left the map by more than ``env.lost_margin``; a mission with one lost is
never a success), ``sim_time_s``, ``plan_time_s`` and ``wall_time_s`` = planning + flight
without the pictures), ``summary.md`` (the table of the paper's Table 8 columns, the lost
UAVs beside the collisions), ``trajectory.csv`` / ``trajectory.npz``, ``diagnostics.npz``
(the policy's mode, η and weights per step and UAV), ``path.csv``, the pictures of
:mod:`uav_env.experiments.formation_plots`, ``flight.gif`` (and ``flight.mp4`` with the
``video`` extra) and the resolved ``config.yaml``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from uav_env.cli.checks import HelpFormatter
from uav_env.cli.common import (
    add_budget_arguments,
    add_config_arguments,
    add_policy_argument,
    number,
    policy_config,
    policy_factory,
    resolve_mission_config,
)
from uav_env.config import Config, save_config
from uav_env.env import UAVFormationEnv
from uav_env.experiments.evaluation import EpisodeResult, run_episode
from uav_env.experiments.store import prepare_output_dir
from uav_env.guidance.mission import parse_random_city
from uav_env.task.recording import save_trajectory_csv, save_trajectory_npz, write_video

#: every file :func:`fly_mission` writes (an earlier run's are removed first)
OUTPUTS = (
    "summary.json", "summary.md", "trajectory.csv", "trajectory.npz", "diagnostics.npz",
    "path.csv", "flight.gif", "flight.mp4", "config.yaml", "trajectories_top.png",
    "trajectories_3d.png", "safety_distances.png", "formation_error.png", "speeds_order.png",
    "modes.png", "weights.png",
)  # fmt: skip

#: metrics of the printed table: (summary key, heading, unit)
TABLE = (
    ("success", "success", ""),
    ("collisions", "collisions", ""),
    ("lost", "UAVs lost (left the map)", ""),
    ("min_uav_distance", "min UAV distance", "m"),
    ("min_obstacle_distance", "min obstacle distance", "m"),
    ("mean_formation_error", "average formation error", "m"),
    ("max_oscillation", "max oscillation", "m"),
    ("recovery_time", "average recovery time", "s"),
    ("mode_switches", "mode switches", ""),
    ("trapped", "trapped", ""),
    ("order_parameter", "order parameter Φ", ""),
    ("flight_time", "flight time", "s"),
    ("wall_time_s", "wall time (plan + flight)", "s"),
)


def check_scenario(name: str) -> None:
    """A usage check of a scenario name before anything runs.

    Raises:
        ValueError: a bad ``random_city:`` name, or a file name that does not exist.
    """
    if parse_random_city(name) is not None or name == "random_city":
        return
    from uav_env.scenario.io import list_scenes

    if name not in list_scenes() and not Path(name).is_file():
        raise ValueError(
            f"--scenario {name!r}: not a shipped scene ({', '.join(list_scenes())}), a scene "
            "file, random_city, random_city:SEED or random_city:A-B"
        )


def _fmt(value: Any, unit: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.2f} {unit}".strip() if math.isfinite(value) else "∞"
    return f"{value} {unit}".strip()


def _trapped(summary: dict[str, Any]) -> str:
    """``no``, or when and where the mission was found trapped (docs/model.md §6.1)."""
    if not summary.get("trapped"):
        return "no"
    at = summary.get("trapped_at") or []
    where = ", ".join(f"{x:.1f}" for x in at)
    return f"yes: at {summary.get('trapped_time', math.nan):.1f} s, the leader at ({where}) m"


def metric_table(summary: dict[str, Any]) -> str:
    """The episode's metrics as a markdown table (the paper's Table 8 columns)."""
    lines = ["| metric | value |", "|---|---|"]
    lines += [
        f"| {head} | {_trapped(summary) if k == 'trapped' else _fmt(summary.get(k), unit)} |"
        for k, head, unit in TABLE
    ]
    return "\n".join(lines)


def _plain(summary: dict[str, Any]) -> dict[str, Any]:
    """JSON-friendly: NaN → None, inf → a string."""
    out: dict[str, Any] = {}
    for k, v in summary.items():
        if isinstance(v, float) and math.isnan(v):
            v = None
        elif isinstance(v, float) and math.isinf(v):
            v = "inf" if v > 0 else "-inf"
        out[k] = v
    return out


def fly_mission(
    scenario: str,
    num_uavs: int,
    policy_name: str,
    config: Config,
    out: Path,
    *,
    seed: int = 0,
    formation: str | None = None,
    gif_every: int = 10,
) -> EpisodeResult:
    """Fly one episode with the named policy and write its files into ``out``.

    Args:
        scenario: a scenario name (shipped scene, file, ``random_city:SEED``).
        num_uavs: follower UAVs.
        policy_name: a key of :data:`baselines.POLICIES`, or ``ppo:DIR``
            (:func:`uav_env.cli.common.policy_factory`).
        config: the run's configuration.
        out: the output folder.
        seed: the episode's seed.
        formation: the formation shape (``None``: the scene's).
        gif_every: a GIF frame every this many steps (0: no GIF).

    Returns:
        The episode's result (its summary's ``wall_time_s`` excludes the frame captures).

    Raises:
        RuntimeError: no global path was found for the scenario (nothing but the config is
            written then, and an earlier run's files are gone).
    """
    from uav_env.experiments.formation_plots import plot_flight

    prepare_output_dir(out, OUTPUTS)
    save_config(config, out / "config.yaml")
    env = UAVFormationEnv(
        scenario, num_uavs, formation=formation, config=config,
        render_mode="rgb_array" if gif_every > 0 else None,
    )  # fmt: skip
    frames: list[np.ndarray] = []
    capture_s = 0.0
    calls = 0  # run_episode calls capture after the reset and after every step

    def capture(e: UAVFormationEnv) -> None:
        # a frame after the reset and then every gif_every steps; counted here, not from
        # e.trajectory(), which builds the whole recording (quadratic over an episode: 13 s
        # of a 3,000-step demo)
        nonlocal capture_s, calls
        if gif_every and calls % gif_every == 0:
            t0 = time.perf_counter()
            frame = e.render()
            if frame is not None:
                frames.append(frame)
            capture_s += time.perf_counter() - t0
        calls += 1

    try:
        policy = policy_factory(policy_name)(env)
        result = run_episode(env, policy, seed, on_step=capture if gif_every else None)
        result.summary["wall_time_s"] -= capture_s
        mission = env.mission
        path = np.asarray(mission.path)
        scene = mission.scene
        cfg = env.config
    finally:
        env.close()
    summary = {
        "scenario": scenario,
        "num_uavs": num_uavs,
        "policy": policy_name,
        "seed": seed,
        **_plain(result.summary),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    (out / "summary.md").write_text(metric_table(result.summary) + "\n", encoding="utf-8")
    save_trajectory_csv(result.trajectory, out / "trajectory.csv")
    save_trajectory_npz(result.trajectory, out / "trajectory.npz")
    np.savetxt(out / "path.csv", path, delimiter=",", header="x,y,z", comments="")
    if result.diagnostics:
        np.savez_compressed(out / "diagnostics.npz", **result.diagnostics)  # type: ignore[arg-type]
    plot_flight(scene, result.trajectory, path, result.diagnostics, cfg, out)
    if frames:
        fps = 20.0
        write_video(frames, out / "flight.gif", fps=fps)
        if importlib.util.find_spec("imageio_ffmpeg") is not None:
            write_video(frames, out / "flight.mp4", fps=fps)
    return result


def main(argv: list[str] | None = None) -> int:
    from baselines import POLICIES

    ap = argparse.ArgumentParser(
        prog="uav-formation fly", description=__doc__.splitlines()[0], formatter_class=HelpFormatter
    )
    ap.add_argument("--scenario", default="paper_urban", help="shipped scene, scene file, "
                    "random_city:SEED")  # fmt: skip
    ap.add_argument("--num-uavs", type=number(int, 1), default=5, help="follower UAVs (default 5)")
    ap.add_argument("--formation", default=None, help="v, line, wedge or diamond")
    add_policy_argument(ap, POLICIES, learned=True)
    ap.add_argument("--seed", type=number(int, 0), default=0, help="the episode's seed")
    ap.add_argument(
        "--gif-every", type=number(int, 0), default=10, help="a GIF frame every N steps (0: none)"
    )
    ap.add_argument("--out", default="runs/fly", help="output folder")
    add_budget_arguments(ap)
    add_config_arguments(ap)
    args = ap.parse_args(argv)
    try:
        check_scenario(args.scenario)
        cfg = policy_config(args.policy, resolve_mission_config(args))
        policy_factory(args.policy, cfg)  # a learned policy: the extra, its folder, its size
        if args.formation is not None:
            from uav_env.control.formation import formation_offsets

            formation_offsets(args.num_uavs, args.formation)
    except ValueError as exc:
        ap.error(str(exc))
    out = Path(args.out)
    try:
        result = fly_mission(
            args.scenario, args.num_uavs, args.policy, cfg, out, seed=args.seed,
            formation=args.formation, gif_every=args.gif_every,
        )  # fmt: skip
    except RuntimeError as exc:  # no global path
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(f"{args.policy} on {args.scenario}, {args.num_uavs} UAVs, seed {args.seed}")
    print(metric_table(result.summary))
    print(f"wrote {out}/")
    return 0 if result.summary.get("success") else 1


if __name__ == "__main__":
    sys.exit(main())
