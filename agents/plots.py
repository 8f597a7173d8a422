"""The learning curve of a training run, drawn from its ``progress.csv``."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

#: progress.csv columns the curve draws: (column, axis label)
CURVES = (
    ("rollout/ep_rew_mean", "mean UAV return"),
    ("rollout/team_success_rate", "team success rate"),
    ("rollout/crash_rate", "UAVs crashed or lost"),
    ("rollout/ep_len_mean", "mean UAV episode, s"),
)


def read_progress(model_dir: str | Path) -> dict[str, np.ndarray]:
    """The columns of a run's ``progress.csv`` as float arrays (NaN where a rollout left a
    cell empty), keyed by column name.

    Raises:
        ValueError: no readable ``progress.csv``.
    """
    path = Path(model_dir) / "progress.csv"
    try:
        with path.open(encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except OSError as exc:
        raise ValueError(f"{path}: unreadable ({exc})") from None
    if not rows:
        raise ValueError(f"{path}: no rollout logged")
    keys = list(rows[0])
    return {
        k: np.array([float(r[k]) if r.get(k) not in (None, "") else math.nan for r in rows])
        for k in keys
    }


def plot_training(
    model_dir: str | Path,
    out: str | Path | None = None,
    *,
    dt: float = 0.05,
    reference_episode_s: float | None = None,
) -> Path:
    """Draw the mean UAV return, the team success rate, the share of UAVs that crashed or
    left the map and the mean UAV episode length (s) against the flying samples, from
    ``model_dir/progress.csv`` (a run logged before the crash share leaves its axis empty).

    Args:
        model_dir: a training run's folder.
        out: the PNG (default ``model_dir/training.png``).
        dt: the env's step, s (episode lengths are logged in steps).
        reference_episode_s: a zero-action policy's mean UAV episode, s, drawn as a line
            (the crash-early check: a policy that learns to end early falls below it).

    Returns:
        The PNG's path.

    Raises:
        ValueError: no ``progress.csv``, or no rollout in it finished an episode.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = Path(model_dir)
    cols = read_progress(d)
    x_key = "time/flying_samples" if "time/flying_samples" in cols else "time/total_timesteps"
    if "rollout/ep_rew_mean" not in cols or np.all(np.isnan(cols["rollout/ep_rew_mean"])):
        raise ValueError(f"{d / 'progress.csv'}: no rollout finished an episode")
    x = cols[x_key]
    fig, axes = plt.subplots(len(CURVES), 1, figsize=(7, 8.5), sharex=True)
    for ax, (key, label) in zip(axes, CURVES, strict=True):
        y = cols.get(key, np.full_like(x, math.nan))
        if key == "rollout/ep_len_mean":
            y = y * dt
            if reference_episode_s is not None:
                ax.axhline(reference_episode_s, color="grey", ls="--", label="zero action")
                ax.legend(loc="best")
        ax.plot(x, y)
        ax.set_ylabel(label)
    stages = cols.get("rollout/stage", np.zeros_like(x))
    advances = np.flatnonzero(np.diff(stages) > 0)
    for k in advances:
        for ax in axes:
            ax.axvline(x[k + 1], color="tab:orange", lw=0.8, alpha=0.7)
    axes[-1].set_xlabel("flying samples (UAV steps)")
    note = " (orange: the curriculum's stage advances)" if len(advances) else ""
    fig.suptitle(f"training {d.name}{note}")
    fig.tight_layout()
    png = Path(out) if out is not None else d / "training.png"
    fig.savefig(png, dpi=100)
    plt.close(fig)
    return png


__all__ = ["CURVES", "plot_training", "read_progress"]
