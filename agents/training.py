"""Training PPO and residual PPO on :class:`agents.vec_env.FormationVecEnv`.

* :class:`MaskedPPO` — SB3's PPO whose rollout buffer (:class:`MaskedRolloutBuffer`) keeps
  only the rows that were flying when they acted (the vector env's
  :attr:`~agents.vec_env.FormationVecEnv.acted_mask`): a finished UAV's row and the spare
  rows of a smaller team never enter a gradient.
* :class:`TrainSettings` — what a training is (SB3's names where they exist).
* :func:`train` — one shared policy for every UAV, ``"ppo"`` (from scratch) or
  ``"residual"`` (a bounded correction of the hierarchical controller's action whose output
  layer starts at zero, so the untrained policy flies exactly the controller), over a fixed
  scenario or a :class:`agents.curriculum.Curriculum`; checkpoints, ``resume``, the
  learning curve.

Reproducibility: the same settings and seed give the same weights on one machine
(Python, NumPy and torch seeded, torch on ``torch_threads`` threads, the vector env's team
episodes drawn from its own seeded generator, lanes stepped in a fixed order).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import CSVOutputFormat, Logger, configure
from stable_baselines3.common.utils import set_random_seed

from agents.vec_env import EnvMaker, FormationVecEnv, ScenarioSource

#: the policy kinds :func:`train` trains
KINDS = ("ppo", "residual")
MODEL_FILE = "model.zip"
META_FILE = "training.yaml"
PROGRESS_FILE = "progress.csv"
#: the progress.csv column of the flying samples a row was logged at
SAMPLES_COLUMN = "time/flying_samples"
CONFIG_FILE = "config.yaml"
CHECKPOINTS = "checkpoints"
STATE_FILE = "state.json"


# --------------------------------------------------------------------------------------------
# PPO on the flying rows only
# --------------------------------------------------------------------------------------------


class MaskedRolloutBuffer(RolloutBuffer):
    """SB3's rollout buffer that samples only the rows :attr:`mask_source` marks active.

    ``mask_source`` returns the (n_envs,) bool mask of the rows whose actions the step just
    taken used (every row when unset). Returns and advantages are computed over all rows as
    usual (inactive rows are separate episodes of one step each, so they touch no active
    row's advantage); :meth:`get` yields minibatches of active samples only.
    """

    mask_source: Callable[[], np.ndarray] | None = None

    def reset(self) -> None:
        super().reset()
        self.masks: np.ndarray = np.ones((self.buffer_size, self.n_envs), dtype=bool)

    def add(self, *args: Any, **kwargs: Any) -> None:
        if self.mask_source is not None:
            self.masks[self.pos] = self.mask_source()
        super().add(*args, **kwargs)

    def get(self, batch_size: int | None = None) -> Any:
        assert self.full, ""
        if not self.generator_ready:
            self.masks = self.swap_and_flatten(self.masks[..., None]).ravel()
        active = np.flatnonzero(self.masks)
        # SB3's own buffer draws its minibatches from NumPy's global generator (seeded by
        # set_random_seed): the same draw, over the active samples only
        indices = active[np.random.permutation(len(active))]  # noqa: NPY002
        if not self.generator_ready:
            for name in ("observations", "actions", "values", "log_probs", "advantages", "returns"):
                self.__dict__[name] = self.swap_and_flatten(self.__dict__[name])
            self.generator_ready = True
        size = batch_size if batch_size is not None else len(indices)
        for start in range(0, len(indices), size):
            yield self._get_samples(indices[start : start + size])


class MaskedPPO(PPO):
    """PPO learning from the flying rows of a :class:`FormationVecEnv` only."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("rollout_buffer_class", MaskedRolloutBuffer)
        super().__init__(*args, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        buffer = self.rollout_buffer
        if isinstance(buffer, MaskedRolloutBuffer):
            buffer.mask_source = self._acted_mask

    def _acted_mask(self) -> np.ndarray:
        venv = self.env.unwrapped if self.env is not None else None
        mask = getattr(venv, "acted_mask", None)
        return np.ones(self.n_envs, dtype=bool) if mask is None else np.asarray(mask)


# --------------------------------------------------------------------------------------------
# settings
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TrainSettings:
    """What a training run is (SB3's names; units in the comments).

    Attributes:
        total_timesteps: flying samples to train on (one per UAV per env step; the spare
            rows of the vector env are not counted).
        lanes: teams flown at once (the vector env's B).
        processes: worker processes stepping the lanes (0: in this process).
        n_steps: env steps per rollout and row (a rollout holds up to
            ``n_steps × lanes × capacity`` samples).
        batch_size: samples per gradient step.
        n_epochs: passes over each rollout.
        learning_rate: Adam step size.
        gamma: discount per env step (Δt = 0.05 s: 0.99 looks ≈ 5 s ahead).
        gae_lambda: GAE λ.
        clip_range: PPO's ratio clip ε.
        ent_coef: entropy bonus weight.
        log_std_init: the initial log standard deviation of the Gaussian actions.
        net_arch: hidden layer widths of the policy and value networks.
        residual_scale: the residual's bound, in units of u_max (``residual`` only).
        checkpoint_every: flying samples between checkpoints (0: none).
        seed: seeds Python, NumPy, torch and the vector env.
        torch_threads: torch's intra-op threads.
    """

    total_timesteps: int = 1_000_000
    lanes: int = 4
    processes: int = 0
    n_steps: int = 256
    batch_size: int = 1024
    n_epochs: int = 5
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    log_std_init: float = -0.5
    net_arch: tuple[int, ...] = (128, 128)
    residual_scale: float = 0.3
    checkpoint_every: int = 250_000
    seed: int = 0
    torch_threads: int = 1

    def __post_init__(self) -> None:
        ints = ("total_timesteps", "lanes", "n_steps", "batch_size", "n_epochs", "torch_threads")
        for name in ints:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"TrainSettings.{name}: expected an integer ≥ 1, got {v!r}")
        for name in ("processes", "checkpoint_every", "seed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"TrainSettings.{name}: expected an integer ≥ 0, got {v!r}")
        for name, lo, hi in (
            ("learning_rate", 0.0, math.inf), ("gamma", 0.0, 1.0), ("gae_lambda", 0.0, 1.0),
            ("clip_range", 0.0, math.inf), ("residual_scale", 0.0, 2.0),
        ):  # fmt: skip
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not lo < float(v) <= hi:
                raise ValueError(
                    f"TrainSettings.{name}: expected a number in ({lo}, {hi}], got {v!r}"
                )
        for name in ("ent_coef",):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not 0.0 <= v < math.inf:
                raise ValueError(f"TrainSettings.{name}: expected a number ≥ 0, got {v!r}")
        v = self.log_std_init
        if isinstance(v, bool) or not isinstance(v, int | float) or not -5.0 <= v <= 1.0:
            raise ValueError(f"TrainSettings.log_std_init: expected a number in [-5, 1], got {v!r}")
        arch = self.net_arch
        if not arch or not all(
            isinstance(w, int) and not isinstance(w, bool) and w >= 1 for w in arch
        ):
            raise ValueError(f"TrainSettings.net_arch: expected widths ≥ 1, got {arch!r}")

    @classmethod
    def from_items(cls, items: Mapping[str, Any]) -> TrainSettings:
        """Settings from ``{field: value}`` (e.g. parsed ``--set ppo.FIELD=VALUE`` items).

        Raises:
            ValueError: an unknown field (named, with the known ones) or a bad value.
        """
        known = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(items) - set(known))
        if unknown:
            raise ValueError(
                f"ppo: unknown setting(s) {', '.join(unknown)} (known: {', '.join(known)})"
            )
        values = dict(items)
        if "net_arch" in values:
            arch = values["net_arch"]
            values["net_arch"] = tuple(arch) if isinstance(arch, list | tuple) else (arch,)
        return dataclasses.replace(cls(), **values)


# --------------------------------------------------------------------------------------------
# training
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Progress:
    """What a progress callback sees after every rollout.

    Attributes:
        samples: flying samples so far. total: the budget. success_rate: success rate of
        the last ≤ 100 team episodes (NaN before the first). team_episodes: finished team
        episodes. stage: the curriculum stage (0 without one). wall_time_s: s.
    """

    samples: int
    total: int
    success_rate: float
    team_episodes: int
    stage: int
    wall_time_s: float


@dataclass(frozen=True)
class TrainResult:
    """The result of :func:`train`.

    Attributes:
        model: the trained :class:`MaskedPPO`. out_dir: its folder (``None``: nothing
        written). samples: flying samples trained on. wall_time_s: s (this run only).
        success_rate: of the last ≤ 100 team episodes. team_episodes: finished ones.
    """

    model: MaskedPPO
    out_dir: Path | None
    samples: int
    wall_time_s: float
    success_rate: float
    team_episodes: int


class _Monitor(BaseCallback):
    """Counts flying samples, logs team-episode success and the curriculum stage per
    rollout, checkpoints, reports progress and stops at the sample budget."""

    def __init__(
        self,
        venv: FormationVecEnv,
        total: int,
        samples: int,
        checkpoint_every: int,
        out: Path | None,
        progress: Callable[[Progress], None] | None,
        save_state: Callable[[Path], None],
        started: float,
    ) -> None:
        super().__init__()
        self.venv = venv
        self.total = total
        self.samples = samples
        self.every = checkpoint_every
        self.out = out
        self.progress = progress
        self.save_state = save_state
        self.started = started
        self._next_checkpoint = (
            (samples // checkpoint_every + 1) * checkpoint_every if (checkpoint_every) else 0
        )
        self._seen = venv.team_episodes

    def _on_step(self) -> bool:
        self.samples += int(self.venv.acted_mask.sum())
        return self.samples < self.total

    def _on_rollout_end(self) -> None:
        venv = self.venv
        rate = _success_rate(venv)
        stage = getattr(venv.scenarios, "stage", 0)
        self.logger.record("rollout/team_success_rate", rate)
        self.logger.record("rollout/crash_rate", _crash_rate(venv))
        self.logger.record("rollout/team_episodes", venv.team_episodes)
        self.logger.record("rollout/stage", stage)
        self.logger.record(SAMPLES_COLUMN, self.samples)
        fresh = min(venv.team_episodes - self._seen, len(venv.team_ends))
        if fresh > 0:
            new = list(venv.team_ends)[-fresh:]
            self.logger.record("rollout/team_ep_len_mean", float(np.mean([e.steps for e in new])))
        self._seen = venv.team_episodes
        if self.every and self.out is not None and self.samples >= self._next_checkpoint:
            folder = self.out / CHECKPOINTS / f"{self.samples:012d}"
            folder.mkdir(parents=True, exist_ok=True)
            self.model.save(folder / MODEL_FILE)
            self.save_state(folder)
            self._next_checkpoint += self.every
        if self.progress is not None:
            self.progress(
                Progress(
                    self.samples, self.total, rate, venv.team_episodes, stage,
                    time.perf_counter() - self.started,
                )
            )  # fmt: skip


def train(
    kind: str,
    maker: EnvMaker,
    scenarios: ScenarioSource,
    settings: TrainSettings | None = None,
    out_dir: str | Path | None = None,
    *,
    capacity: int | None = None,
    resume: str | Path | None = None,
    progress: Callable[[Progress], None] | None = None,
    describe: Mapping[str, Any] | None = None,
    callbacks: Sequence[BaseCallback] = (),
) -> TrainResult:
    """Train one policy shared by every UAV.

    Args:
        kind: ``"ppo"`` (actions are the env's) or ``"residual"`` (actions are corrections
            of the hierarchical controller's, bounded by ``settings.residual_scale``; the
            output layer starts at zero).
        maker: builds each team's env (configuration, version, episode limit).
        scenarios: the scenario source (a fixed scenario or a curriculum).
        settings: the run (default :class:`TrainSettings`); sets torch's thread count.
        out_dir: where ``model.zip``, ``training.yaml``, ``config.yaml``, ``progress.csv``,
            ``checkpoints/`` and ``training.png`` go (``None`` writes nothing).
        capacity: rows per lane (default: the N of the first team; a curriculum needs its
            largest N).
        resume: a checkpoint folder (or a finished run's folder) to continue from: its
            weights, optimiser state, sample count and curriculum stage.
        progress: called after every rollout.
        describe: more to record in ``training.yaml`` (scenario, command line).
        callbacks: more SB3 callbacks for ``learn()`` (after the one that counts samples).

    Returns:
        The :class:`TrainResult`.

    Raises:
        ValueError: an unknown ``kind``, or a ``resume`` folder that is not a checkpoint
            of this kind of training.
    """
    if kind not in KINDS:
        raise ValueError(f"kind: {kind!r} is not one of {', '.join(KINDS)}")
    s = settings if settings is not None else TrainSettings()
    out = Path(out_dir) if out_dir is not None else None
    torch.set_num_threads(s.torch_threads)
    set_random_seed(s.seed)
    scale = s.residual_scale if kind == "residual" else 0.0
    venv = FormationVecEnv(
        maker, s.lanes, scenarios, capacity=capacity, processes=s.processes,
        residual_scale=scale, seed=s.seed,
    )  # fmt: skip
    samples = 0
    state: dict[str, Any] = {}
    try:
        if resume is not None:
            state = read_state(resume, kind)
            model = MaskedPPO.load(Path(resume) / MODEL_FILE, env=venv, device="cpu")
            samples = int(state["samples"])
            curriculum_state = state.get("curriculum")
            if curriculum_state is not None and hasattr(scenarios, "load_state_dict"):
                scenarios.load_state_dict(curriculum_state)
            venv.seed(s.seed + samples)  # a resumed run draws new team episodes
        else:
            model = MaskedPPO(
                "MlpPolicy", venv, n_steps=s.n_steps, batch_size=s.batch_size,
                n_epochs=s.n_epochs, learning_rate=s.learning_rate, gamma=s.gamma,
                gae_lambda=s.gae_lambda, clip_range=s.clip_range, ent_coef=s.ent_coef,
                policy_kwargs={"net_arch": list(s.net_arch), "log_std_init": s.log_std_init},
                seed=s.seed, device="cpu", verbose=0,
            )  # fmt: skip
            if kind == "residual":
                zero_output_layer(model)
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            if resume is not None and (out / PROGRESS_FILE).is_file():
                csv_out = ContinuedCSV(out / PROGRESS_FILE, samples)
                model.set_logger(Logger(str(out), [csv_out]))
            else:
                model.set_logger(configure(str(out), ["csv"]))
        else:
            model.set_logger(Logger(None, []))
        started = time.perf_counter()
        earlier_wall = float(state.get("wall_time_s", 0.0))
        from uav_env.config import save_config

        def save_state(folder: Path) -> None:
            """The model's record in ``folder`` (a checkpoint or the run's own): state.json
            (what a resume continues from), training.yaml and config.yaml (what flying it
            needs), so that ``--policy KIND:folder`` flies a checkpoint too."""
            wall = earlier_wall + time.perf_counter() - started
            record: dict[str, Any] = {"kind": kind, "samples": monitor.samples,
                                      "wall_time_s": round(wall, 3)}  # fmt: skip
            if hasattr(scenarios, "state_dict"):
                record["curriculum"] = scenarios.state_dict()
            (folder / STATE_FILE).write_text(json.dumps(record))
            save_config(maker.config, folder / CONFIG_FILE)
            meta = {
                "kind": kind,
                "version": maker.version,
                "settings": dataclasses.asdict(s),
                "capacity": venv.capacity,
                "observation_shape": list(venv.observation_space.shape or ()),
                "env_observation_size": venv.obs_size,
                "action_shape": [3],
                "max_cycles": maker.max_cycles,
                "samples": monitor.samples,
                "wall_time_s": round(wall, 3),
                "team_episodes": venv.team_episodes,
                "success_rate_last_100": _success_rate(venv),
                **dict(describe or {}),
            }
            if hasattr(scenarios, "history"):
                meta["curriculum_history"] = [list(h) for h in scenarios.history]
            _write_yaml(folder / META_FILE, meta)

        monitor = _Monitor(
            venv, s.total_timesteps, samples, s.checkpoint_every, out, progress, save_state,
            started,
        )  # fmt: skip
        if samples < s.total_timesteps:
            # learn() counts every row; the monitor stops it at the flying-sample budget
            model.learn(
                total_timesteps=10 * s.total_timesteps,
                callback=CallbackList([monitor, *callbacks]),
                reset_num_timesteps=resume is None,
            )  # fmt: skip
        wall = time.perf_counter() - started
        result = TrainResult(
            model, out, monitor.samples, wall, _success_rate(venv), venv.team_episodes
        )
        if out is not None:
            model.save(out / MODEL_FILE)
            save_state(out)
            try:
                from agents.plots import plot_training

                plot_training(out, dt=maker.config.dynamics.dt)
            except ValueError:  # no rollout finished an episode: no curve to draw
                pass
    finally:
        venv.close()
    return result


class ContinuedCSV(CSVOutputFormat):
    """SB3's CSV log continuing a resumed run's ``progress.csv`` (SB3's own writer truncates
    the file): the rows logged at or before the checkpoint's ``samples`` are kept, the later
    ones (the run after the checkpoint, which the resumed run flies again) dropped, and new
    rows appended under the same header (a new column widens the earlier rows, as SB3 does).

    Raises:
        ValueError: the file is not a progress log of ``uav-formation train`` (named).
    """

    def __init__(self, path: Path, samples: int) -> None:
        try:
            with path.open(encoding="utf-8", newline="") as f:
                rows = list(csv.reader(f))
        except (OSError, UnicodeDecodeError) as exc:
            raise ValueError(f"{path}: unreadable ({exc})") from None
        header = rows[0] if rows else []
        if SAMPLES_COLUMN not in header:
            raise ValueError(
                f"{path}: no {SAMPLES_COLUMN} column: not a log of uav-formation train"
            )
        col = header.index(SAMPLES_COLUMN)
        kept = [r for r in rows[1:] if len(r) == len(header) and _samples_at(r[col]) <= samples]
        tmp = path.with_name(path.name + ".tmp")
        with tmp.open("w", encoding="utf-8", newline="") as f:
            csv.writer(f, lineterminator="\n").writerows([header, *kept])
        tmp.replace(path)
        self.file = path.open("r+", encoding="utf-8")
        self.file.seek(0, 2)
        self.keys = header
        self.separator = ","
        self.quotechar = '"'


def _samples_at(cell: str) -> float:
    """A row's flying-sample count (an unreadable cell sorts after every checkpoint)."""
    try:
        return float(cell)
    except ValueError:
        return math.inf


def _success_rate(venv: FormationVecEnv, last: int = 100) -> float:
    """Success rate of the last ``last`` finished team episodes (NaN before the first)."""
    ends = list(venv.team_ends)[-last:]
    return float(np.mean([e.success for e in ends])) if ends else float("nan")


def _crash_rate(venv: FormationVecEnv, last: int = 100) -> float:
    """Share of the UAVs of the last ``last`` finished team episodes that collided or left
    the map (NaN before the first)."""
    ends = list(venv.team_ends)[-last:]
    return float(np.concatenate([e.crashed for e in ends]).mean()) if ends else float("nan")


def zero_output_layer(model: PPO) -> None:
    """Zero the weights and bias of the policy's action head, so that the mean action is 0
    for every observation (the residual then flies exactly the controller)."""
    head = model.policy.action_net
    assert isinstance(head, torch.nn.Linear)
    with torch.no_grad():
        head.weight.zero_()
        head.bias.zero_()


def read_state(folder: str | Path, kind: str) -> dict[str, Any]:
    """The ``state.json`` of a checkpoint or a finished run of ``kind``.

    Raises:
        ValueError: no ``model.zip`` or ``state.json`` there (named), or another kind's.
    """
    d = Path(folder)
    for name in (MODEL_FILE, STATE_FILE):
        if not (d / name).is_file():
            raise ValueError(f"--resume {d}: not a checkpoint of uav-formation train (no {name})")
    try:
        state = json.loads((d / STATE_FILE).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"--resume {d}: {STATE_FILE} unreadable ({exc})") from None
    if not isinstance(state, dict) or "samples" not in state or "kind" not in state:
        raise ValueError(f"--resume {d}: {STATE_FILE} is not a training state")
    if state["kind"] != kind:
        raise ValueError(f"--resume {d}: a {state['kind']} checkpoint, this training is {kind}")
    return state


def _write_yaml(path: Path, data: Mapping[str, Any]) -> None:
    import yaml

    path.write_text(yaml.safe_dump(_plain(data), sort_keys=False))


def _plain(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and math.isnan(x):
        return None
    return x


__all__ = [
    "CHECKPOINTS",
    "KINDS",
    "MaskedPPO",
    "MaskedRolloutBuffer",
    "Progress",
    "TrainResult",
    "TrainSettings",
    "read_state",
    "train",
    "zero_output_layer",
]
