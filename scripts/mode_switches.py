"""Why the controller switches modes about 190 times a mission where the paper reports 4.

Flies ``paper_urban`` with the hierarchical controller (planner seed = episode seed, as Table 8
does) for each hysteresis band ``controller.eta_hyst`` asked and decomposes the switches
(docs/results/mode_switches.md):

* ``swarm``: the swarm's mode changes, the Table 8 count (the swarm is in Mode 2 while any UAV
  is); ``uav``: every UAV's own changes, summed;
* ``by η``: the UAV changes where η crossed its threshold (the others: ``‖e_p‖`` crossed δ_f);
* ``≤ 1 step``, ``≤ 0.5 s``: the share of Mode 2 stints (a UAV's runs of Mode 2) that short:
  chattering of η about η1;
* ``swarm @ 1 s``: the swarm count with the modes sampled once a second (as a coarser
  simulation step or a plot would see them);
* ``U1 only``: the changes of U1 alone (a count of the formation by its lead UAV).

With ``--out`` it also draws ``mode_switches.png``: η of the UAV that switches most against
η1 and the band, its mode, and the stint-length histogram of every band.

    python scripts/mode_switches.py --seeds 5 6 7 8 9 --hyst 0 0.05 0.1 0.2 --out docs/results
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from baselines import HierarchicalController
from uav_env.config import Config, override
from uav_env.env import UAVFormationEnv
from uav_env.experiments.evaluation import run_episode

IntArray = npt.NDArray[np.int64]


def stints(modes: IntArray, alive: npt.NDArray[np.bool_]) -> list[int]:
    """Lengths (steps) of every UAV's runs of Mode 2 while it flies, over (T, N) modes."""
    out: list[int] = []
    for i in range(modes.shape[1]):
        m2 = (modes[:, i] == 2) & alive[:, i]
        edges = np.flatnonzero(np.diff(np.concatenate([[0], m2.astype(np.int8), [0]])))
        out.extend((edges[1::2] - edges[::2]).tolist())
    return out


def decompose(diag: dict[str, Any], alive: npt.NDArray[np.bool_], cfg: Config) -> dict[str, Any]:
    """The switch counts of one episode (module doc) from the controller's (T, N) diagnostics."""
    modes = diag["mode"].astype(np.int64)
    eta = diag["eta"]
    dt = cfg.dynamics.dt
    both = alive[1:] & alive[:-1]
    change = (modes[1:] != modes[:-1]) & both  # (T−1, N)
    # η's side of its threshold before and after: the band edge of the previous mode
    h = cfg.controller.eta_hyst
    thr = np.where(modes[:-1] == 1, cfg.controller.eta1 * (1 + h), cfg.controller.eta1 * (1 - h))
    by_eta = change & ((eta[1:] > thr) != (eta[:-1] > thr))
    swarm = ((modes == 2) & alive).any(axis=1)
    every = max(1, round(1.0 / dt))
    coarse = swarm[::every]
    lengths = np.asarray(stints(modes, alive))
    return {
        "swarm": int((swarm[1:] != swarm[:-1]).sum()),
        "uav": int(change.sum()),
        "by_eta": int(by_eta.sum()),
        "one_step": float((lengths <= 1).mean()) if lengths.size else float("nan"),
        "half_second": float((lengths * dt <= 0.5).mean()) if lengths.size else float("nan"),
        "coarse": int((coarse[1:] != coarse[:-1]).sum()),
        "u1": int(change[:, 0].sum()),
        "lengths": lengths,
    }


def fly(seed: int, hyst: float) -> tuple[dict[str, Any], dict[str, Any], Config]:
    """One Table 8 group-A episode with the band ``hyst``: (summary, diagnostics, config)."""
    cfg = override(Config(), {"controller": {"eta_hyst": hyst}, "mission": {"plan_seed": seed}})
    env = UAVFormationEnv("paper_urban", 5, config=cfg)
    try:
        result = run_episode(env, HierarchicalController.for_env(env), seed)
        return result.summary, {**result.diagnostics, "alive": result.trajectory.alive}, cfg
    finally:
        env.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[5, 6, 7, 8, 9])
    ap.add_argument("--hyst", type=float, nargs="+", default=[0.0, 0.05, 0.1, 0.2])
    ap.add_argument("--out", type=Path, default=None, help="folder of mode_switches.png")
    args = ap.parse_args(argv)
    head = (
        "| η band h | success | swarm | uav | by η | ≤ 1 step | ≤ 0.5 s | swarm @ 1 s | U1 only "
        "| flight time s |"
    )
    print(head)
    print("|" + "---|" * 10)
    shown: dict[float, Any] = {}
    for h in args.hyst:
        rows = []
        for seed in args.seeds:
            summary, diag, cfg = fly(seed, h)
            rows.append({**decompose(diag, diag["alive"], cfg), "summary": summary})
            if seed == args.seeds[0]:
                shown[h] = (diag, cfg)
        ok = sum(bool(r["summary"]["success"]) for r in rows)
        med = {k: float(np.median([r[k] for r in rows])) for k in rows[0] if k not in
               ("lengths", "summary")}  # fmt: skip
        ft = float(np.median([r["summary"]["flight_time"] for r in rows]))
        print(
            f"| {h:g} | {ok}/{len(rows)} | {med['swarm']:.0f} | {med['uav']:.0f} | "
            f"{med['by_eta']:.0f} | {med['one_step']:.0%} | {med['half_second']:.0%} | "
            f"{med['coarse']:.0f} | {med['u1']:.0f} | {ft:.1f} |"
        )
        shown[h] = (*shown[h], np.concatenate([r["lengths"] for r in rows]))
    print(f"\nmedians over paper_urban seeds {args.seeds} (planner seed = episode seed)")
    if args.out is not None:
        path = draw(shown, args.out / "mode_switches.png")
        print(f"wrote {path}")
    return 0


def draw(shown: dict[float, Any], path: Path) -> Path:
    """η of the most-switching UAV with η1 and its band, its modes, and the Mode 2 stint
    lengths of every band (one figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(11, 8.5), constrained_layout=True)
    bands = sorted(shown)
    for ax, h in zip(axes[:2], (bands[0], bands[-1]), strict=True):
        diag, cfg, _ = shown[h]
        modes = diag["mode"]
        i = int(np.argmax((np.diff(modes, axis=0) != 0).sum(axis=0)))
        t = np.arange(len(modes)) * cfg.dynamics.dt
        eta1 = cfg.controller.eta1
        ax.plot(t, diag["eta"][:, i], lw=0.7, color="C0", label=f"η of U{i + 1}")
        ax.axhline(eta1, color="k", lw=0.8, label="η1")
        if h > 0:
            ax.axhspan(eta1 * (1 - h), eta1 * (1 + h), color="k", alpha=0.1, label=f"band h={h:g}")
        ax.fill_between(t, 0, 1, where=modes[:, i] == 2, transform=ax.get_xaxis_transform(),
                        color="C3", alpha=0.15, lw=0, label="Mode 2")  # fmt: skip
        n_sw = int((np.diff(modes[:, i]) != 0).sum())
        ax.set_title(f"h = {h:g}: U{i + 1} switches {n_sw} times (first seed)")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("η (1/m)")
        ax.legend(loc="upper right", fontsize=8, ncol=4)
    ax = axes[2]
    for h in bands:
        dt = shown[h][1].dynamics.dt
        lengths = shown[h][2] * dt
        ax.hist(lengths, bins=np.logspace(np.log10(dt), 2, 30), histtype="step",
                label=f"h = {h:g} ({len(lengths)} stints)")  # fmt: skip
    ax.set_xscale("log")
    ax.set_xlabel("length of a Mode 2 stint (s)")
    ax.set_ylabel("stints (all seeds)")
    ax.legend(fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


if __name__ == "__main__":
    sys.exit(main())
