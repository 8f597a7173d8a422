"""Pictures of a formation flight, after the paper's Figs. 17–25.

Every function builds its own figure (no pyplot state), saves it to the given path and
returns it: trajectories over the scene (top and 3D), the environmental complexity η with
the mode switches, the adaptive weights, the minimum inter-UAV and obstacle distances with
their safety lines, the formation error of every UAV, and the speeds with the order
parameter Φ. :func:`plot_flight` draws them all into a folder.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from uav_env.config import Config
from uav_env.experiments.plots import COLOURS, _aspect_size, _figure, _save
from uav_env.scenario.plot import draw_scene_3d, draw_scene_top
from uav_env.scenario.scene import Scene
from uav_env.task.metrics import Trajectory

FloatArray = npt.NDArray[np.float64]


def _label(i: int) -> str:
    return f"U{i + 1}"


def _flying(traj: Trajectory, values: FloatArray) -> FloatArray:
    """``values`` (T, N) with NaN where a UAV no longer flies (lines end at a crash)."""
    return np.where(traj.alive, values, np.nan)


def plot_trajectories_top(
    scene: Scene, traj: Trajectory, path: FloatArray, out: str | Path
) -> Path:
    """Top view: the scene, the global path, the virtual leader and every UAV's track."""
    fig = _figure(*_aspect_size(scene, 12.0))
    ax = fig.add_subplot()
    draw_scene_top(ax, scene, t=float(traj.t[-1]))
    ax.plot(path[:, 0], path[:, 1], "k--", lw=0.8, label="global path")
    ax.plot(traj.leader_p[:, 0], traj.leader_p[:, 1], "k-", lw=1.4, label="virtual leader")
    for i in range(traj.num_uavs):
        fly = traj.alive[:, i]
        c = COLOURS[i % len(COLOURS)]
        ax.plot(traj.p[fly, i, 0], traj.p[fly, i, 1], color=c, lw=1.0, label=_label(i))
        if not fly[-1]:
            last = np.flatnonzero(fly)[-1]
            ax.plot(*traj.p[last, i, :2], "x", color=c, ms=9, mew=2)
    ax.set(xlabel="x (m)", ylabel="y (m)", title="Trajectories, top view")
    ax.legend(loc="upper left", fontsize=7, ncols=2)
    return _save(fig, out)


def plot_trajectories_3d(scene: Scene, traj: Trajectory, path: FloatArray, out: str | Path) -> Path:
    """3D view of the scene with the leader's and every UAV's track."""
    fig = _figure(11.0, 6.0)
    ax = fig.add_subplot(projection="3d")
    draw_scene_3d(ax, scene, t=float(traj.t[-1]))
    ax.plot(path[:, 0], path[:, 1], path[:, 2], "k--", lw=0.8)
    ax.plot(traj.leader_p[:, 0], traj.leader_p[:, 1], traj.leader_p[:, 2], "k-", lw=1.2)
    for i in range(traj.num_uavs):
        fly = traj.alive[:, i]
        ax.plot(*(traj.p[fly, i, k] for k in range(3)), color=COLOURS[i % len(COLOURS)], lw=1)
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)", title="Trajectories")
    return _save(fig, out)


def _shade_emergency(ax: Any, t: FloatArray, modes: FloatArray) -> None:
    """Shade the spans in which any UAV is in Mode 2."""
    swarm = np.any(modes == 2, axis=1)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], swarm.astype(int), [0]])))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color="#d62728", alpha=0.12, lw=0)


def plot_complexity_and_modes(
    traj: Trajectory, diag: Mapping[str, FloatArray], eta1: float, out: str | Path
) -> Path:
    """η of every UAV over time with the threshold η1, and each UAV's mode; shaded: the
    spans in which some UAV is in emergency mode (Fig. 20/21 of the paper)."""
    fig = _figure(10.0, 5.5)
    ax, axm = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    t = traj.t
    for i in range(traj.num_uavs):
        c = COLOURS[i % len(COLOURS)]
        ax.plot(t, _flying(traj, diag["eta"])[:, i], color=c, lw=0.9, label=_label(i))
        axm.step(t, _flying(traj, diag["mode"])[:, i] + 0.04 * i, color=c, lw=0.9, where="post")
    ax.axhline(eta1, color="k", ls="--", lw=0.8, label="η1")
    _shade_emergency(ax, t, diag["mode"])
    _shade_emergency(axm, t, diag["mode"])
    ax.set(ylabel="η (1/m)", title="Environmental complexity and mode switching")
    axm.set(
        xlabel="t (s)", ylabel="mode", yticks=[1, 2], yticklabels=["1 formation", "2 emergency"]
    )
    ax.legend(fontsize=7, ncols=3)
    return _save(fig, out)


def plot_weights(traj: Trajectory, diag: Mapping[str, FloatArray], out: str | Path) -> Path:
    """The adaptive weights k_u1, k_u2, k_u3 of every UAV over time (Fig. 22)."""
    fig = _figure(10.0, 6.5)
    axes = fig.subplots(3, 1, sharex=True)
    for ax, name in zip(axes, ("k_u1", "k_u2", "k_u3"), strict=True):
        for i in range(traj.num_uavs):
            ax.plot(
                traj.t, _flying(traj, diag[name])[:, i], color=COLOURS[i % len(COLOURS)], lw=0.9
            )
        ax.set(ylabel=name)
        _shade_emergency(ax, traj.t, diag["mode"])
    axes[2].set_yscale("log")
    axes[0].set_title("Adaptive weights")
    axes[-1].set_xlabel("t (s)")
    return _save(fig, out)


def plot_safety_distances(traj: Trajectory, config: Config, out: str | Path) -> Path:
    """The minimum inter-UAV distance and every UAV's obstacle distance over time, with
    the safety distances r_s and δ_safe (Fig. 23)."""
    fig = _figure(10.0, 5.5)
    ax_u, ax_o = fig.subplots(2, 1, sharex=True)
    p = traj.p
    d = np.linalg.norm(p[:, :, None, :] - p[:, None, :, :], axis=3)
    both = traj.alive[:, :, None] & traj.alive[:, None, :]
    n = traj.num_uavs
    d = np.where(both & ~np.eye(n, dtype=bool), d, np.inf)
    min_uav = d.reshape(len(traj.t), -1).min(axis=1)
    ax_u.plot(traj.t, np.where(np.isfinite(min_uav), min_uav, np.nan), "k-", lw=1)
    ax_u.axhline(config.safety.r_s, color="#d62728", ls="--", lw=1, label="r_s")
    ax_u.set(ylabel="min UAV distance (m)", title="Safety distances")
    ax_u.legend(fontsize=8)
    obs = _flying(traj, traj.min_obs_dist)
    for i in range(n):
        ax_o.plot(traj.t, obs[:, i], color=COLOURS[i % len(COLOURS)], lw=0.9, label=_label(i))
    ax_o.axhline(config.safety.delta_safe, color="#d62728", ls="--", lw=1, label="δ_safe")
    ax_o.set(xlabel="t (s)", ylabel="obstacle distance (m)")
    ax_o.legend(fontsize=7, ncols=3)
    return _save(fig, out)


def plot_formation_error(traj: Trajectory, out: str | Path) -> Path:
    """‖e_i^p‖ of every UAV over time and their mean (Fig. 24)."""
    fig = _figure(10.0, 4.0)
    ax = fig.add_subplot()
    err = _flying(traj, np.linalg.norm(traj.e_p, axis=2))
    for i in range(traj.num_uavs):
        ax.plot(traj.t, err[:, i], color=COLOURS[i % len(COLOURS)], lw=0.9, label=_label(i))
    ax.plot(traj.t, np.nanmean(err, axis=1), "k-", lw=1.4, label="mean")
    ax.set(xlabel="t (s)", ylabel="formation error (m)", title="Formation error")
    ax.legend(fontsize=7, ncols=3)
    return _save(fig, out)


def plot_speeds_and_order(traj: Trajectory, out: str | Path) -> Path:
    """Every UAV's speed and the order parameter Φ = ‖Σ v_i‖ / Σ ‖v_i‖ over time (Fig. 25)."""
    fig = _figure(10.0, 5.5)
    ax_v, ax_phi = fig.subplots(2, 1, sharex=True)
    v = np.where(traj.alive[..., None], traj.v, 0.0)
    speed = _flying(traj, np.linalg.norm(traj.v, axis=2))
    for i in range(traj.num_uavs):
        ax_v.plot(traj.t, speed[:, i], color=COLOURS[i % len(COLOURS)], lw=0.9, label=_label(i))
    total = np.linalg.norm(v, axis=2).sum(axis=1)
    phi = np.divide(
        np.linalg.norm(v.sum(axis=1), axis=1), total, out=np.full(len(total), np.nan),
        where=total > 0,
    )  # fmt: skip
    ax_phi.plot(traj.t, phi, "k-", lw=1)
    ax_v.set(ylabel="speed (m/s)", title="Speeds and order parameter")
    ax_v.legend(fontsize=7, ncols=3)
    ax_phi.set(xlabel="t (s)", ylabel="Φ", ylim=(0, 1.05))
    return _save(fig, out)


def plot_flight(
    scene: Scene,
    traj: Trajectory,
    path: FloatArray,
    diag: Mapping[str, FloatArray],
    config: Config,
    folder: str | Path,
) -> list[Path]:
    """Every picture of a flight into ``folder``; those of η, modes and weights only when
    the policy's diagnostics have them."""
    out = Path(folder)
    made = [
        plot_trajectories_top(scene, traj, path, out / "trajectories_top.png"),
        plot_trajectories_3d(scene, traj, path, out / "trajectories_3d.png"),
        plot_safety_distances(traj, config, out / "safety_distances.png"),
        plot_formation_error(traj, out / "formation_error.png"),
        plot_speeds_and_order(traj, out / "speeds_order.png"),
    ]
    if {"eta", "mode"} <= set(diag):
        made.append(
            plot_complexity_and_modes(traj, diag, config.controller.eta1, out / "modes.png")
        )
    if {"k_u1", "k_u2", "k_u3", "mode"} <= set(diag):
        made.append(plot_weights(traj, diag, out / "weights.png"))
    return made


__all__ = [
    "plot_complexity_and_modes",
    "plot_flight",
    "plot_formation_error",
    "plot_safety_distances",
    "plot_speeds_and_order",
    "plot_trajectories_3d",
    "plot_trajectories_top",
    "plot_weights",
]
