"""One evaluation harness for any policy of ``urban_formation_v1``.

A *policy* is anything with ``reset(seed)`` and ``__call__(observations) -> actions``
(:class:`Policy`); one that also has ``diagnostics()`` returning per-call arrays with a
``"mode"`` entry (the scripted controllers of :mod:`baselines` do) gets the mode-switch and
recovery metrics too. The harness owns the episode summary: the env's trajectory plus the
policy's modes and the mission's lost box (the map box enlarged by ``env.lost_margin``, so
that the UAVs that left the map are counted), summarised by
:func:`uav_env.task.metrics.formation_summary` with the run's configuration, and the timings.

* :func:`run_episode` flies one episode of an env with a policy and returns an
  :class:`EpisodeResult` (summary, trajectory, diagnostics).
* :func:`evaluate_policies` flies many episodes — scenarios × seeds — with one or more
  policies, each episode by every policy, in worker processes through the experiment runner
  (:mod:`uav_env.experiments.runner`): every finished episode is one row of ``episodes.csv``
  at once (its ``policy`` column names who flew it), a run resumes, Ctrl-C stops cleanly, a
  crashing episode is a failed row. :func:`evaluate` is the same for one policy.
  :func:`write_evaluation_report` derives ``summary.md`` from the rows: per label a table
  with a column per policy — the success rate with its Wilson 95 % interval, the episodes
  with a UAV lost, and the mean [95 % interval] of every metric.

The harness imports no policy: the caller gives a *policy factory*, a picklable callable
``env -> policy`` (e.g. ``HierarchicalController.for_env``), so :mod:`uav_env` stays free of
:mod:`baselines` and :mod:`agents`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from uav_env.config import Config, save_config, to_dict
from uav_env.env import UAVFormationEnv
from uav_env.experiments.runner import ProgressCallback, run_tasks
from uav_env.experiments.stats import summarize, wilson_interval
from uav_env.experiments.store import RecordTable, Row, start_run
from uav_env.task.metrics import Trajectory, formation_summary, lost_box_of, summary_kwargs

ObsArray = npt.NDArray[np.float32]


@runtime_checkable
class Policy(Protocol):
    """What the harness flies: a map from every live agent's observation to its action."""

    def reset(self, seed: int | None = None) -> None:
        """Start an episode (seeded, if the policy draws anything)."""
        ...

    def __call__(self, observations: Mapping[str, ObsArray]) -> Mapping[str, Any]:
        """Actions (the env's action space) of the agents in ``observations``."""
        ...


PolicyFactory = Callable[[UAVFormationEnv], Policy]

#: the summary metrics every episode row has, in column order
METRICS = (
    "success",
    "target_reached",
    "collisions",
    "lost",
    "obstacle_collisions",
    "uav_collisions",
    "min_uav_distance",
    "min_obstacle_distance",
    "mean_formation_error",
    "max_oscillation",
    "recovery_time",
    "mode_switches",
    "uav_mode_switches",
    "trapped",
    "order_parameter",
    "flight_time",
)
#: timings of an episode row, s
TIMINGS = ("sim_time_s", "plan_time_s", "wall_time_s")
#: metrics bounded above (their intervals are clipped there; every metric is ≥ 0)
UPPER_BOUNDS = {"order_parameter": 1.0}


@dataclass(frozen=True)
class EpisodeResult:
    """One flown episode.

    Attributes:
        summary: every metric of :func:`formation_summary` (modes from the policy's
            diagnostics when it has them; ``lost`` counted against the mission's lost box)
            plus ``sim_time_s`` (simulated seconds),
            ``plan_time_s`` (the reset, global planning included, s) and ``wall_time_s``
            (reset and flight, s).
        trajectory: the recorded episode, with the policy's modes and the lost box (the
            scene's map box enlarged by ``env.lost_margin``).
        diagnostics: the policy's per-step arrays, each (T, N) (empty without
            ``diagnostics()``), aligned with the trajectory's T steps.
    """

    summary: dict[str, Any]
    trajectory: Trajectory
    diagnostics: dict[str, npt.NDArray[np.float64]] = field(default_factory=dict)


def _aligned(diag: Mapping[str, npt.ArrayLike], steps: int) -> dict[str, npt.NDArray[Any]]:
    """The policy's per-call rows aligned with the trajectory's ``steps`` recorded states:
    row k is what the policy decided at state k; the final state (no call) repeats the last
    row."""
    out: dict[str, npt.NDArray[Any]] = {}
    for name, rows in diag.items():
        a = np.asarray(rows)
        if a.ndim != 2 or a.shape[0] == 0:
            continue
        if a.shape[0] < steps:
            a = np.concatenate([a, np.repeat(a[-1:], steps - a.shape[0], axis=0)])
        out[name] = a[:steps]
    return out


def run_episode(
    env: UAVFormationEnv,
    policy: Policy,
    seed: int | None = None,
    *,
    options: dict[str, Any] | None = None,
    on_step: Callable[[UAVFormationEnv], None] | None = None,
) -> EpisodeResult:
    """Fly one episode of ``env`` with ``policy`` from ``reset(seed)`` to its end.

    Args:
        env: the environment (not reset yet, or between episodes).
        policy: the policy; reset with ``seed``.
        seed: the episode's seed (the env's and the policy's).
        options: the env's reset options (``positions``, ``city``).
        on_step: called after the reset and after every step (e.g. to capture frames).

    Returns:
        The :class:`EpisodeResult`.

    Raises:
        ValueError: the policy gave an invalid action (NaN, wrong shape; the env names the
            agent), or anything the env's reset rejects.
    """
    t0 = time.perf_counter()
    obs, _ = env.reset(seed=seed, options=options)
    policy.reset(seed)
    plan_time = time.perf_counter() - t0
    if on_step is not None:
        on_step(env)
    while env.agents:
        obs, *_ = env.step(dict(policy(obs)))
        if on_step is not None:
            on_step(env)
    wall = time.perf_counter() - t0
    diagnostics = getattr(policy, "diagnostics", None)
    raw = diagnostics() if callable(diagnostics) else {}
    steps = len(env.trajectory().t)
    diag = _aligned(raw, steps)
    modes = diag.get("mode")
    traj = env.trajectory(modes=None if modes is None else modes.astype(np.int64))
    if traj.lost_box is None:  # the env's box: its sensing's lost flags, on the same positions
        scene = env.mission.scene
        box = lost_box_of(scene.bounds_min, scene.bounds_max, env.config.env.lost_margin)
        traj = dataclasses.replace(traj, lost_box=box)
    summary = formation_summary(traj, **summary_kwargs(env.config))
    summary.update(
        sim_time_s=float(traj.t[-1] - traj.t[0]), plan_time_s=plan_time, wall_time_s=wall
    )
    return EpisodeResult(summary, traj, {k: v.astype(np.float64) for k, v in diag.items()})


# ------------------------------------------------------------------------------------ evaluate


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode of an evaluation: which scenario, which seed, how many UAVs.

    Attributes:
        scenario: a scenario name as the env takes it (shipped name, scene file,
            ``random_city:SEED``).
        seed: the episode's seed (env reset and policy).
        num_uavs: follower UAVs.
        formation: the formation shape (``None``: the scene's).
        label: a name of the episode's group (e.g. a Table 8 group), for the tables.
        options: the env's reset options as a tuple of items (e.g. disturbed start
            positions), hashable.
        plan_seed: the planner seed of this episode's global path (``None``: the config's
            ``mission.plan_seed``, one path for every seed of a scenario).
    """

    scenario: str
    seed: int
    num_uavs: int = 5
    formation: str | None = None
    label: str = ""
    options: tuple[tuple[str, Any], ...] = ()
    plan_seed: int | None = None


@dataclass(frozen=True)
class _EvalTask:
    """What a worker needs for one episode (picklable)."""

    policy: str
    factory: PolicyFactory
    config: Config
    episode: EpisodeSpec
    scene: Any = None  # a Scene replacing the scenario name (e.g. with scaled obstacles)


COLUMNS = (
    "label",
    "scenario",
    "seed",
    "plan_seed",
    "num_uavs",
    "policy",
    *METRICS,
    *TIMINGS,
    "steps",
    "failure",
)
KEY = ("label", "scenario", "seed", "num_uavs", "policy")
OUTPUTS = ("episodes.csv", "run.yaml", "summary.md", "config.yaml")


def _episode_row(task: _EvalTask) -> Row:
    """Worker: build the env and the policy, fly the episode, one row."""
    ep = task.episode
    config = task.config
    if ep.plan_seed is not None:
        config = dataclasses.replace(
            config, mission=dataclasses.replace(config.mission, plan_seed=ep.plan_seed)
        )
    env = UAVFormationEnv(
        task.scene if task.scene is not None else ep.scenario,
        ep.num_uavs,
        formation=ep.formation,
        config=config,
    )
    try:
        policy = task.factory(env)
        result = run_episode(env, policy, ep.seed, options=dict(ep.options) or None)
    finally:
        env.close()
    values: dict[str, Any] = {
        "label": ep.label,
        "scenario": ep.scenario,
        "seed": ep.seed,
        "plan_seed": config.mission.plan_seed,
        "num_uavs": ep.num_uavs,
        "policy": task.policy,
        "steps": len(result.trajectory.t) - 1,
        "failure": "",
    }
    for name in (*METRICS, *TIMINGS):
        v = result.summary.get(name)
        values[name] = "" if v is None else v
    return Row(values)


def _task_key(task: _EvalTask) -> tuple[str, ...]:
    ep = task.episode
    return (ep.label, ep.scenario, str(ep.seed), str(ep.num_uavs), task.policy)


def _failed_row(task: _EvalTask, reason: str) -> Row:
    ep = task.episode
    values: dict[str, Any] = dict.fromkeys(COLUMNS, "")
    values.update(
        label=ep.label, scenario=ep.scenario, seed=ep.seed,
        plan_seed=task.config.mission.plan_seed if ep.plan_seed is None else ep.plan_seed,
        num_uavs=ep.num_uavs, policy=task.policy, failure=reason,
    )  # fmt: skip
    return Row(values)


def evaluate(
    policy: str,
    factory: PolicyFactory,
    episodes: Sequence[EpisodeSpec],
    **kwargs: Any,
) -> list[dict[str, str]]:
    """:func:`evaluate_policies` with one policy: ``{policy: factory}``.

    Args:
        policy: the policy's name (the ``policy`` column of the rows).
        factory: picklable ``env -> policy``.
        episodes: the episodes.
        **kwargs: the keyword arguments of :func:`evaluate_policies`.
    """
    return evaluate_policies({policy: factory}, episodes, **kwargs)


def evaluate_policies(
    policies: Mapping[str, PolicyFactory],
    episodes: Sequence[EpisodeSpec],
    *,
    config: Config | None = None,
    policy_configs: Mapping[str, Config] | None = None,
    scenes: Mapping[str, Any] | None = None,
    processes: int = 2,
    out_dir: str | Path | None = None,
    resume: bool = False,
    run_timeout: float | None = None,
    progress: ProgressCallback | None = None,
    definition: Mapping[str, Any] | None = None,
) -> list[dict[str, str]]:
    """Fly every episode with every policy, in worker processes; one row per episode and
    policy.

    The episodes are flown in order, each by every policy in turn (a stopped run holds the
    same episodes of each policy, give or take one), with the same seed, start and global
    path for every policy.

    Args:
        policies: name → picklable ``env -> policy`` (spawned workers import it by name),
            in the order of the report's columns; the name is the rows' ``policy`` column.
        episodes: the episodes, distinct (label, scenario, seed, num_uavs).
        config: the run's configuration (default: the defaults).
        policy_configs: policy name → the configuration its episodes fly with instead of
            ``config`` (a policy that needs env settings, e.g. ``hierarchical_passage``'s
            ``passage.enabled``; ``uav_env.cli.common.policy_config``).
        scenes: optional scenario name → :class:`~uav_env.scenario.scene.Scene` to fly
            instead of loading the name (e.g. a scene with scaled obstacle speeds).
        processes: worker processes (≤ 1: in this process).
        out_dir: where ``episodes.csv`` (streamed), ``run.yaml``, ``config.yaml`` and
            ``summary.md`` go (nothing is written when ``None``).
        resume: keep the episodes already in ``out_dir``'s ``episodes.csv``; the stored
            policies (their names, in order) must be these, as the rest of the definition.
        run_timeout: an episode's wall-time limit, s (over it: a failed row).
        progress: ``progress(done, total)`` after every episode.
        definition: more of what decides the results, stored for resume checks.

    Returns:
        The rows (values as strings), in episode order, the policies of an episode in the
        order of ``policies``.

    Raises:
        ValueError: no policy, no episodes, repeated ones, a resume with another definition
            (another list of policies included: the message names the stored and the given
            one).
        RuntimeError: an episode raised (the finished ones are kept).
        Interrupted: Ctrl-C (the finished episodes are kept).
    """
    if not policies:
        raise ValueError("policies: give at least one policy")
    if not episodes:
        raise ValueError("episodes: give at least one episode")
    cfg = config if config is not None else Config()
    cfgs = {name: (policy_configs or {}).get(name, cfg) for name in policies}
    scenes = dict(scenes or {})
    tasks = [
        _EvalTask(name, factory, cfgs[name], ep, scenes.get(ep.scenario))
        for ep in episodes
        for name, factory in policies.items()
    ]
    table = None
    if out_dir is not None:
        out = Path(out_dir)
        spec = {
            "kind": "evaluate",
            "policies": list(policies),
            "episodes": [
                [ep.label, ep.scenario, ep.seed, ep.plan_seed, ep.num_uavs, ep.formation]
                for ep in episodes
            ],
            "config": to_dict(cfg),
            "policy_configs": {n: to_dict(c) for n, c in cfgs.items() if c != cfg},
            **dict(definition or {}),
        }
        start_run(out, spec, resume=resume, outputs=OUTPUTS)
        save_config(cfg, out / "config.yaml")
        table = RecordTable(out / "episodes.csv", COLUMNS, KEY)
    rows = run_tasks(
        tasks,
        _episode_row,
        key=_task_key,
        failed=_failed_row,
        describe=lambda t: f"{t.policy} on {t.episode.scenario} seed {t.episode.seed}",
        table=table,
        processes=processes,
        run_timeout=run_timeout,
        progress=progress,
    )
    values = [{k: str(v) for k, v in r.values.items()} for r in rows]
    if out_dir is not None:
        write_evaluation_report(values, Path(out_dir) / "summary.md")
    return values


# ------------------------------------------------------------------------------------ report


def _number(text: str) -> float:
    """A row's value as a number (``True``/``False`` as 1/0; empty or unreadable: NaN)."""
    if text in ("True", "False"):
        return 1.0 if text == "True" else 0.0
    try:
        return float(text)
    except ValueError:
        return math.nan


def _fmt(x: float) -> str:
    if not math.isfinite(x):
        return "–"
    return f"{x:.3g}" if abs(x) < 1000 else f"{x:.0f}"


def by_policy(rows: Sequence[Mapping[str, str]]) -> dict[str, list[Mapping[str, str]]]:
    """The rows of each policy (its ``policy`` column; ``""`` without one), in the order the
    policies first appear."""
    out: dict[str, list[Mapping[str, str]]] = {}
    for r in rows:
        out.setdefault(r.get("policy", ""), []).append(r)
    return out


def lost_episodes(rows: Sequence[Mapping[str, str]]) -> int:
    """How many of the episode rows lost a UAV (their ``lost`` count > 0)."""
    return sum(_number(r.get("lost", "")) > 0 for r in rows)


def success_cell(rows: Sequence[Mapping[str, str]]) -> str:
    """``**k/n** = p % (Wilson 95 % [lo, hi] %)`` of the rows that ran (failed runs apart)."""
    ran = [r for r in rows if not r.get("failure")]
    wins = sum(r.get("success") == "True" for r in ran)
    lo, hi = wilson_interval(wins, len(ran))
    return (
        f"**{wins}/{len(ran)}** = {_fmt(100 * wins / max(len(ran), 1))} % "
        f"(Wilson 95 % [{_fmt(100 * lo)}, {_fmt(100 * hi)}] %)"
    )


def metric_cell(rows: Sequence[Mapping[str, str]], metric: str) -> str:
    """``mean [95 % interval]`` of ``metric`` over the rows that ran (a t interval, clipped
    at 0 and at the metric's upper bound); ``(n = k)`` when only k of them define it; the
    mean alone below two values; ``–`` with none."""
    ran = [r for r in rows if not r.get("failure")]
    s = summarize(
        (_number(r.get(metric, "")) for r in ran), lower=0.0, upper=UPPER_BOUNDS.get(metric)
    )
    if s.n == 0:
        return "–"
    text = f"{_fmt(s.mean)} [{_fmt(s.ci_low)}, {_fmt(s.ci_high)}]" if s.n >= 2 else _fmt(s.mean)
    return text + (f" (n = {s.n})" if s.n != len(ran) else "")


def _episodes_cell(ran: int, total: int) -> str:
    """``ran`` episodes, and the failed runs among ``total`` when there are any."""
    failed = total - ran
    return f"{ran}" + (f" (+ {failed} failed run{'s' * (failed != 1)})" if failed else "")


def evaluation_table(rows: Sequence[Mapping[str, str]], by: str = "label") -> str:
    """The markdown summary of episode rows: one block per ``by`` value, in it one column per
    policy (the ``policy`` column, in the order the policies first appear).

    Each column: the episodes and the failed runs (a crash or a timeout, counted apart), the
    success rate with its Wilson 95 % interval, the episodes that lost a UAV (left the map),
    and the mean [95 % interval] of every metric over the episodes that ran (a t interval;
    ``(n = k)`` when only k episodes define the metric, e.g. no recovery without a switch).
    """
    groups: dict[str, list[Mapping[str, str]]] = {}
    for r in rows:
        groups.setdefault(r.get(by, ""), []).append(r)
    lines = []
    for name, group in groups.items():
        policies = by_policy(group)
        ran = {p: [r for r in g if not r.get("failure")] for p, g in policies.items()}
        head = ["metric", *(p or "policy" for p in policies)]
        body = [
            ["episodes", *(_episodes_cell(len(ran[p]), len(g)) for p, g in policies.items())],
            ["success", *(success_cell(g) for g in policies.values())],
            ["episodes with a UAV lost", *(f"{lost_episodes(r)}/{len(r)}" for r in ran.values())],
        ]
        for metric in (*METRICS[1:], *TIMINGS):
            body.append([metric, *(metric_cell(g, metric) for g in policies.values())])
        lines += [
            f"### {name or 'all episodes'}",
            "",
            "| " + " | ".join(head) + " |",
            "|" + "---|" * len(head),
            *("| " + " | ".join(row) + " |" for row in body),
            "",
        ]
    return "\n".join(lines)


def write_evaluation_report(rows: Sequence[Mapping[str, str]], path: str | Path) -> Path:
    """Write :func:`evaluation_table` of ``rows`` to ``path`` (markdown)."""
    path = Path(path)
    note = (
        "Per policy: the success rate with its Wilson 95 % interval (failed runs apart), the "
        "episodes in which a UAV left the map (`lost`), and the mean [95 % interval] of every "
        "metric over the episodes that ran.\n\n"
    )
    path.write_text("# Evaluation\n\n" + note + evaluation_table(rows), encoding="utf-8")
    return path


__all__ = [
    "COLUMNS",
    "METRICS",
    "EpisodeResult",
    "EpisodeSpec",
    "Policy",
    "PolicyFactory",
    "by_policy",
    "evaluate",
    "evaluate_policies",
    "evaluation_table",
    "lost_episodes",
    "metric_cell",
    "run_episode",
    "success_cell",
    "write_evaluation_report",
]
