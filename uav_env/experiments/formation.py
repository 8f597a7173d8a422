"""The formation experiments of the paper: Table 7 (traditional vs improved APF), Table 8
(groups A–H) and a generalisation run over generated cities.

Each suite is a list of :class:`~uav_env.experiments.evaluation.EpisodeSpec` flown by
:func:`~uav_env.experiments.evaluation.evaluate_policies` with one or more policies, each
episode by every policy (streamed to one ``episodes.csv`` with a ``policy`` column,
resumable), then summarised with the policies side by side and beside the paper's printed
numbers:

* :func:`table7` — ``paper_urban``, 5 UAVs, the traditional APF against the improved
  controller, and any other policy beside them (``table7.md``: a column per policy);
* :func:`table8` — ``paper_urban`` groups A standard, B/C initial y +5 / −5 m, D/E obstacle
  speed ×0.7 / ×1.3, F/G/H 3 / 7 / 9 UAVs (``table8.md``: a row per group and policy);
* :func:`generalisation` — ``random_city:A-B`` cities, success rate with its Wilson interval
  per policy, the failures classified (``generalisation.md``).

Every table counts the UAVs that left the map (``lost``) beside the collisions, and a
mission with a UAV lost is never a success.

Policies come as factories from the caller (the CLI passes :mod:`baselines`' ones and the
learned ones), so this module imports no policy.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uav_env.config import Config
from uav_env.experiments.evaluation import (
    UPPER_BOUNDS,
    EpisodeSpec,
    PolicyFactory,
    _fmt,
    _number,
    by_policy,
    evaluate_policies,
    lost_episodes,
    success_cell,
)
from uav_env.experiments.runner import ProgressCallback
from uav_env.experiments.stats import summarize
from uav_env.scenario.io import get_scene
from uav_env.scenario.scene import Scene

#: paper Table 7 (traditional APF, improved APF): the metrics it prints (no collision for
#: either; the traditional APF trapped)
PAPER_TABLE7 = {
    "target_reached": (False, True),
    "collisions": (0, 0),
    "min_obstacle_distance": (0.1187, 1.9698),
    "mean_formation_error": (6.9879, 4.1844),
    "trapped": (True, False),
    "max_oscillation": (0.0069, 0.0329),
}
#: paper Table 8: group -> (what, min UAV distance m, min obstacle distance m, average
#: formation error m, average recovery time s, mode switches); zero collisions everywhere.
#: Read from the extracted print, whose cells run together: F's recovery time is not
#: legible (None).
PAPER_TABLE8: dict[str, tuple[str, float, float, float, float | None, int]] = {
    "A": ("standard", 0.5976, 1.8961, 4.15, 3.3, 4),
    "B": ("initial y +5 m", 0.4223, 1.6595, 3.5799, 1.6, 4),
    "C": ("initial y −5 m", 0.5271, 1.4794, 3.703, 0.9, 4),
    "D": ("obstacle speed ×0.7", 0.6162, 1.8961, 3.4912, 0.5667, 18),
    "E": ("obstacle speed ×1.3", 0.6162, 1.8961, 3.3274, 0.6, 4),
    "F": ("3 UAVs", 0.8257, 2.1074, 3.6752, None, 4),
    "G": ("7 UAVs", 0.3811, 1.0905, 3.5428, 0.8, 8),
    "H": ("9 UAVs", 0.4169, 1.3338, 3.5908, 0.75, 4),
}
#: the policies Table 7 always flies: the paper's two columns (others go beside them)
TABLE7_POLICIES = ("traditional_apf", "hierarchical")
#: the shapes of the Table 8 groups with other formation sizes. The paper does not name them;
#: the 7- and 9-UAV V puts its last slots 8.5 and 11.3 m from the leader, beyond δ_f
#: (6.5 m), and failed every tuning flight; the wedge's farthest slots are 6.1 and 6.7 m
#: away (docs/results/formation.md)
GROUP_SHAPES = {3: "v", 7: "wedge", 9: "wedge"}

TABLE7_METRICS = (
    "success",
    "target_reached",
    "collisions",
    "lost",
    "min_obstacle_distance",
    "mean_formation_error",
    "trapped",
    "max_oscillation",
    "flight_time",
)
TABLE8_METRICS = (
    "success",
    "collisions",
    "lost",
    "min_uav_distance",
    "min_obstacle_distance",
    "mean_formation_error",
    "recovery_time",
    "mode_switches",
    "flight_time",
    "order_parameter",
)


def scaled_obstacle_speed(scene: Scene, factor: float) -> Scene:
    """``scene`` with every dynamic obstacle's velocity multiplied by ``factor`` (and a name
    that says so)."""
    dynamic = tuple(
        dataclasses.replace(
            d, velocity=(factor * d.velocity[0], factor * d.velocity[1], factor * d.velocity[2])
        )
        for d in scene.dynamic
    )
    return dataclasses.replace(scene, name=f"{scene.name}×{factor:g}", dynamic=dynamic)


def shifted_start(scene: Scene, num_uavs: int, dy: float) -> tuple[tuple[str, Any], ...]:
    """The reset option placing the scene's formation start positions ``dy`` m off in y."""
    if scene.formation.num_uavs != num_uavs:
        raise ValueError(
            f"shifted_start: the scene's formation has {scene.formation.num_uavs} UAVs, "
            f"not {num_uavs}"
        )
    p = np.asarray(scene.formation.positions, dtype=np.float64) + np.array([0.0, dy, 0.0])
    return (("positions", p.tolist()),)


def table8_episodes(
    seeds: Sequence[int], scene_name: str = "paper_urban"
) -> tuple[list[EpisodeSpec], dict[str, Scene]]:
    """The episodes of Table 8's groups A–H (one per seed of ``seeds`` each) and the scenes
    they fly. Seed ``s`` resets the env with ``s`` and plans the global path with planner
    seed ``s``, so the seeds of a group fly different DASRRT* paths."""
    scene = get_scene(scene_name)
    n0 = scene.formation.num_uavs
    slow, fast = scaled_obstacle_speed(scene, 0.7), scaled_obstacle_speed(scene, 1.3)
    scenes = {slow.name: slow, fast.name: fast}
    eps: list[EpisodeSpec] = []
    for s in seeds:
        ep = functools.partial(EpisodeSpec, seed=s, plan_seed=s)
        eps += [
            ep(scene_name, num_uavs=n0, label="A"),
            ep(scene_name, num_uavs=n0, label="B", options=shifted_start(scene, n0, 5.0)),
            ep(scene_name, num_uavs=n0, label="C", options=shifted_start(scene, n0, -5.0)),
            ep(slow.name, num_uavs=n0, label="D"),
            ep(fast.name, num_uavs=n0, label="E"),
            ep(scene_name, num_uavs=3, formation=GROUP_SHAPES[3], label="F"),
            ep(scene_name, num_uavs=7, formation=GROUP_SHAPES[7], label="G"),
            ep(scene_name, num_uavs=9, formation=GROUP_SHAPES[9], label="H"),
        ]
    return eps, scenes


def _cell(values: Sequence[str], metric: str) -> str:
    """Mean [95 % interval, clipped at 0: every metric is non-negative; and at the upper
    bound of one that has it] of a metric over episodes; booleans as counts."""
    if metric in ("success", "target_reached", "trapped"):
        yes = sum(v == "True" for v in values)
        return f"{yes}/{len(values)}"
    s = summarize((_number(v) for v in values), lower=0.0, upper=UPPER_BOUNDS.get(metric))
    if s.n == 0:
        return "–"
    if s.n == 1 or not math.isfinite(s.ci_high):
        return f"{s.mean:.3g}"
    return f"{s.mean:.3g} [{s.ci_low:.3g}, {s.ci_high:.3g}]"


def _paper(value: Any) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return f"{value:g}"


def table7_markdown(rows: Mapping[str, Sequence[Mapping[str, str]]]) -> str:
    """Table 7: each policy's episodes (mean [95 % interval]; counts of yes) beside
    the paper's traditional / improved APF; ``lost`` (UAVs that left the map) beside the
    collisions."""
    names = list(rows)
    head = ["metric", *names, "paper: traditional APF", "paper: improved APF"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for m in TABLE7_METRICS:
        cells = [_cell([r.get(m, "") for r in rows[n] if not r.get("failure")], m) for n in names]
        paper = PAPER_TABLE7.get(m, (None, None))
        lines.append(f"| {m} | " + " | ".join([*cells, _paper(paper[0]), _paper(paper[1])]) + " |")
    failed = [str(sum(1 for r in rows[n] if r.get("failure"))) for n in names]
    lines.append("| failed runs | " + " | ".join([*failed, "–", "–"]) + " |")
    return "\n".join(lines) + "\n"


def table8_markdown(rows: Sequence[Mapping[str, str]]) -> str:
    """Table 8: one row per group and policy (mean [95 % interval] over its episodes; counts
    of successes; ``lost``, the UAVs that left the map, beside the collisions), the paper's
    figures below."""
    policies = list(by_policy(rows))
    head = ["group", "what", "policy", *TABLE8_METRICS, "failed runs"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g, (what, *_paper_vals) in PAPER_TABLE8.items():
        for policy in policies:
            mine = [r for r in rows if r["label"] == g and r.get("policy", "") == policy]
            ran = [r for r in mine if not r.get("failure")]
            cells = [_cell([r.get(m, "") for r in ran], m) for m in TABLE8_METRICS]
            lines.append(
                f"| {g} | {what} | {policy or '–'} | "
                + " | ".join(cells)
                + f" | {len(mine) - len(ran)} |"
            )
    paper_head = ["group", "min UAV distance m", "min obstacle distance m",
                  "average formation error m", "recovery time s", "mode switches"]  # fmt: skip
    lines += ["", "The paper's Table 8 (zero collisions in every group):", "",
              "| " + " | ".join(paper_head) + " |", "|" + "---|" * len(paper_head)]  # fmt: skip
    for g, (_, *vals) in PAPER_TABLE8.items():
        lines.append(f"| {g} | " + " | ".join(_paper(v) for v in vals) + " |")
    return "\n".join(lines) + "\n"


def classify_failure(row: Mapping[str, str]) -> str:
    """Why an episode did not succeed, from its row: a crash of the run; else every one of a
    collision between UAVs, a collision with an obstacle and UAVs lost (left the map) that
    happened (joined by "; "); else a trapped formation, or the time limit."""
    if row.get("failure"):
        return f"run failed: {row['failure']}"
    if row.get("success") == "True":
        return "success"
    causes = []
    if _number(row.get("uav_collisions", "")) > 0:
        causes.append("collision between UAVs")
    if _number(row.get("obstacle_collisions", "")) > 0:
        causes.append("collision with an obstacle")
    lost = _number(row.get("lost", ""))
    if lost > 0:
        causes.append(f"{lost:g} UAV{'s' * (lost != 1)} lost (left the map)")
    if causes:
        return "; ".join(causes)
    if row.get("trapped") == "True":
        return "trapped (no progress toward the goal)"
    if row.get("target_reached") == "True":
        return "reached with a collision"
    return "time limit (not at the goal in max_cycles)"


def generalisation_markdown(
    rows: Sequence[Mapping[str, str]],
    pictures: Mapping[tuple[str, str, str], Path] | None = None,
) -> str:
    """Per policy the success rate over the cities with its Wilson 95 % interval and the
    episodes that lost a UAV, then every failure classified (with its picture, when drawn;
    ``pictures`` maps (policy, scenario, seed) to it)."""
    pictures = pictures or {}
    lines = []
    for policy, mine in by_policy(rows).items():
        ran = [r for r in mine if not r.get("failure")]
        who = f" of {policy}" if policy else ""
        lines.append(
            f"- success{who}: {success_cell(mine)}; a UAV lost in {lost_episodes(ran)}/"
            f"{len(ran)} episodes; {len(mine) - len(ran)} runs failed (crash or timeout)"
        )
    lines += [
        "",
        "| policy | scenario | seed | why | collisions | lost | min obstacle distance m "
        "| flight time s | picture |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r.get("success") == "True":
            continue
        policy = r.get("policy", "")
        pic = pictures.get((policy, r["scenario"], r["seed"]))
        link = f"[top view](failures/{pic.name})" if pic is not None else "–"
        lines.append(
            f"| {policy or '–'} | {r['scenario']} | {r['seed']} | {classify_failure(r)} "
            f"| {r.get('collisions', '')} | {r.get('lost', '')} "
            f"| {_fmt(_number(r.get('min_obstacle_distance', '')))} "
            f"| {_fmt(_number(r.get('flight_time', '')))} | {link} |"
        )
    return "\n".join(lines) + "\n"


def table7(
    policies: Mapping[str, PolicyFactory],
    seeds: Sequence[int],
    out_dir: str | Path,
    *,
    config: Config | None = None,
    policy_configs: Mapping[str, Config] | None = None,
    processes: int = 2,
    resume: bool = False,
    run_timeout: float | None = None,
    progress: ProgressCallback | None = None,
    scene_name: str = "paper_urban",
) -> dict[str, list[dict[str, str]]]:
    """Table 7: every policy on ``scene_name`` with its formation, one episode per seed each
    (env and planner seed ``s``, as in :func:`table8_episodes`), into ``out_dir``
    (``episodes.csv`` with a ``policy`` column, ``summary.md``, ``table7.md``).

    Returns:
        policy → its rows, in the order of ``policies``.
    """
    out = Path(out_dir)
    n0 = get_scene(scene_name).formation.num_uavs
    eps = [EpisodeSpec(scene_name, s, n0, label=scene_name, plan_seed=s) for s in seeds]
    rows = evaluate_policies(
        policies, eps, config=config, policy_configs=policy_configs, processes=processes,
        out_dir=out, resume=resume, run_timeout=run_timeout, progress=progress,
        definition={"suite": "table7"},
    )  # fmt: skip
    grouped = {name: [r for r in rows if r["policy"] == name] for name in policies}
    (out / "table7.md").write_text(table7_markdown(grouped), encoding="utf-8")
    return grouped


def table8(
    policies: Mapping[str, PolicyFactory],
    seeds: Sequence[int],
    out_dir: str | Path,
    *,
    config: Config | None = None,
    policy_configs: Mapping[str, Config] | None = None,
    processes: int = 2,
    resume: bool = False,
    run_timeout: float | None = None,
    progress: ProgressCallback | None = None,
) -> list[dict[str, str]]:
    """Table 8's groups A–H with every policy, one episode per seed of ``seeds`` each;
    ``table8.md``."""
    eps, scenes = table8_episodes(seeds)
    rows = evaluate_policies(
        policies, eps, config=config, policy_configs=policy_configs, scenes=scenes,
        processes=processes, out_dir=out_dir, resume=resume, run_timeout=run_timeout,
        progress=progress, definition={"suite": "table8", "shapes": GROUP_SHAPES},
    )  # fmt: skip
    (Path(out_dir) / "table8.md").write_text(table8_markdown(rows), encoding="utf-8")
    return rows


def generalisation(
    policies: Mapping[str, PolicyFactory],
    cities: Sequence[int],
    out_dir: str | Path,
    *,
    num_uavs: int = 5,
    config: Config | None = None,
    policy_configs: Mapping[str, Config] | None = None,
    processes: int = 2,
    resume: bool = False,
    run_timeout: float | None = None,
    progress: ProgressCallback | None = None,
) -> list[dict[str, str]]:
    """Every policy on ``random_city:k`` for every k of ``cities`` (seed k), one episode each;
    ``generalisation.md``, and the top view of every failure in ``failures/``."""
    eps = [EpisodeSpec(f"random_city:{k}", k, num_uavs, label="random_city") for k in cities]
    rows = evaluate_policies(
        policies, eps, config=config, policy_configs=policy_configs, processes=processes,
        out_dir=out_dir, resume=resume, run_timeout=run_timeout, progress=progress,
        definition={"suite": "generalisation"},
    )  # fmt: skip
    out = Path(out_dir)
    folder = out / "failures"
    drawn = draw_failures(
        rows, policies, folder, num_uavs=num_uavs, config=config, policy_configs=policy_configs
    )
    (out / "generalisation.md").write_text(generalisation_markdown(rows, drawn), encoding="utf-8")
    return rows


def picture_name(policy: str, scenario: str, seed: str) -> str:
    """The file name of a failure's top view: the policy, scenario and seed with every
    character but letters, digits, ``-`` and ``.`` as ``_`` (``ppo:runs/a`` →
    ``ppo_runs_a``)."""
    safe = "".join(c if c.isalnum() or c in "-." else "_" for c in f"{policy}_{scenario}")
    return f"{safe}_seed{seed}.png"


def draw_failures(
    rows: Sequence[Mapping[str, str]],
    policies: Mapping[str, PolicyFactory],
    folder: Path,
    *,
    num_uavs: int = 5,
    config: Config | None = None,
    policy_configs: Mapping[str, Config] | None = None,
) -> dict[tuple[str, str, str], Path]:
    """Fly every episode that did not succeed again with its policy and its configuration
    (``policy_configs``, else ``config``, as :func:`evaluate_policies` flew it; episodes are
    deterministic) and draw its top view into ``folder`` (:func:`picture_name`); (policy,
    scenario, seed) → picture. Runs that crashed their worker are not flown again.

    Raises:
        KeyError: a row's policy is not in ``policies``.
    """
    from uav_env.env import UAVFormationEnv
    from uav_env.experiments.evaluation import run_episode
    from uav_env.experiments.formation_plots import plot_trajectories_top

    drawn: dict[tuple[str, str, str], Path] = {}
    for r in rows:
        if r.get("success") == "True" or r.get("failure"):
            continue
        factory = policies[r["policy"]]
        cfg = (policy_configs or {}).get(r["policy"], config)
        env = UAVFormationEnv(r["scenario"], num_uavs, config=cfg)
        try:
            result = run_episode(env, factory(env), int(r["seed"]))
            name = picture_name(r["policy"], r["scenario"], r["seed"])
            drawn[(r["policy"], r["scenario"], r["seed"])] = plot_trajectories_top(
                env.mission.scene, result.trajectory, np.asarray(env.mission.path), folder / name
            )
        finally:
            env.close()
    return drawn


__all__ = [
    "GROUP_SHAPES",
    "PAPER_TABLE7",
    "PAPER_TABLE8",
    "TABLE7_POLICIES",
    "classify_failure",
    "draw_failures",
    "generalisation",
    "generalisation_markdown",
    "picture_name",
    "scaled_obstacle_speed",
    "shifted_start",
    "table7",
    "table7_markdown",
    "table8",
    "table8_episodes",
    "table8_markdown",
]
