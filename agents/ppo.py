"""PPO (stable-baselines3) on ``urban_formation_v1``: training, and the trained model as a policy.

One network for every UAV (parameter sharing): PettingZoo's ``BlackDeathParallelV4`` keeps
each UAV in its slot until the episode ends, SuperSuit turns the slots into one SB3 vector
env, and SB3's ``PPO`` learns on it — the recipe the README's "Training with RL libraries"
shows, here with its settings, seeds and files fixed:

* :class:`PPOSettings` — SB3's hyperparameters (its names and defaults where they suit) and
  the training budget.
* :func:`train_ppo` — train on an env instance, write ``model.zip``, ``training.yaml``
  (what was trained on what: settings, number of UAVs, spaces, budget), ``config.yaml``
  (the env's whole configuration, as ``uav-formation --config`` reads it) and
  ``progress.csv`` (SB3's per-rollout log: ``rollout/ep_rew_mean`` and the losses) and
  ``training.png`` (:func:`plot_training`, the learning curve).
* :class:`PPOPolicy` — a trained model as a :class:`uav_env.experiments.evaluation.Policy`
  (greedy actions, every UAV in one batch), so the evaluation harness, ``uav-formation
  evaluate --policy ppo:DIR`` and the paper's formation metrics apply to it unchanged.

Reproducibility: :func:`train_ppo` seeds Python, NumPy and torch (SB3's
``set_random_seed``) and the env's reset generator with ``settings.seed``, and runs torch on
``settings.torch_threads`` threads; on one machine the same seed gives the same weights.

Needs the ``clients`` extra (SB3, torch, SuperSuit); importing this module without it raises
``ImportError`` naming the install command.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from uav_env.config import save_config, to_dict
from uav_env.env import UAVFormationEnv

INSTALL = ".venv/bin/pip install -c constraints.txt -e '.[clients]'"
try:
    import supersuit as ss
    import torch
    from pettingzoo.utils.wrappers import BlackDeathParallelV4
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger, configure
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecEnv, VecMonitor
except ImportError as exc:  # pragma: no cover - the clients extra is installed in CI
    raise ImportError(f"agents.ppo needs the 'clients' extra: {INSTALL} ({exc})") from exc

FloatArray = npt.NDArray[np.float64]

MODEL_FILE = "model.zip"
META_FILE = "training.yaml"
PROGRESS_FILE = "progress.csv"
CONFIG_FILE = "config.yaml"


@dataclass(frozen=True)
class PPOSettings:
    """What a PPO training run is (SB3's names; per-field units in the comments).

    Attributes:
        total_timesteps: samples to train on (one per UAV per env step).
        n_steps: env steps per rollout and vector slot (a rollout holds
            ``n_steps × num_uavs`` samples).
        batch_size: samples per gradient step.
        n_epochs: passes over each rollout.
        learning_rate: Adam step size.
        gamma: discount per env step (dt = 0.05 s: 0.99 looks ≈ 5 s ahead).
        gae_lambda: GAE λ.
        clip_range: PPO's ratio clip ε.
        ent_coef: entropy bonus weight.
        net_arch: hidden layer widths of the policy and the value networks.
        seed: seeds Python, NumPy, torch and the env's resets.
        torch_threads: torch's intra-op threads (1: reproducible, and the env is on the
            other core).
    """

    total_timesteps: int = 1_000_000
    n_steps: int = 512
    batch_size: int = 512
    n_epochs: int = 5
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    net_arch: tuple[int, ...] = (128, 128)
    seed: int = 0
    torch_threads: int = 1

    def __post_init__(self) -> None:
        ints = ("total_timesteps", "n_steps", "batch_size", "n_epochs", "torch_threads")
        for name in ints:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"PPOSettings.{name}: expected an integer ≥ 1, got {v!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"PPOSettings.seed: expected an integer ≥ 0, got {self.seed!r}")
        for name, lo, hi in (
            ("learning_rate", 0.0, np.inf), ("gamma", 0.0, 1.0), ("gae_lambda", 0.0, 1.0),
            ("clip_range", 0.0, np.inf),
        ):  # fmt: skip
            v = getattr(self, name)
            if not isinstance(v, int | float) or not lo < float(v) <= hi:
                raise ValueError(
                    f"PPOSettings.{name}: expected a number in ({lo}, {hi}], got {v!r}"
                )
        if not isinstance(self.ent_coef, int | float) or not 0.0 <= float(self.ent_coef) < np.inf:
            raise ValueError(f"PPOSettings.ent_coef: expected a number ≥ 0, got {self.ent_coef!r}")
        arch = self.net_arch
        if not arch or not all(
            isinstance(w, int) and not isinstance(w, bool) and w >= 1 for w in arch
        ):
            raise ValueError(f"PPOSettings.net_arch: expected widths ≥ 1, got {arch!r}")

    @classmethod
    def from_items(cls, items: Mapping[str, Any]) -> PPOSettings:
        """Settings from ``{field: value}`` (e.g. parsed ``--ppo KEY=VALUE`` items).

        Raises:
            ValueError: an unknown field (named, with the known ones) or a bad value.
        """
        known = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(items) - set(known))
        if unknown:
            raise ValueError(
                f"PPOSettings: unknown field(s) {', '.join(unknown)} (known: {', '.join(known)})"
            )
        values = dict(items)
        if "net_arch" in values:
            values["net_arch"] = tuple(values["net_arch"])
        return dataclasses.replace(cls(), **values)


@dataclass(frozen=True)
class PPOTraining:
    """The result of :func:`train_ppo`.

    Attributes:
        model: the trained SB3 ``PPO`` model.
        out_dir: where its files are (``None``: nothing written).
        timesteps: samples trained on.
        wall_time_s: training wall time, s.
        last_mean_return: mean return of the last ≤ 100 finished slot-episodes (NaN if none).
    """

    model: Any
    out_dir: Path | None
    timesteps: int
    wall_time_s: float
    last_mean_return: float


def vector_env(env: UAVFormationEnv) -> VecEnv:
    """The SB3 vector env of ``env``: one slot per UAV (black death), with SB3's episode
    records (``VecMonitor``). SuperSuit steps ``env`` itself."""
    venv = ss.pettingzoo_env_to_vec_env_v1(BlackDeathParallelV4(env))
    venv = ss.concat_vec_envs_v1(venv, 1, num_cpus=0, base_class="stable_baselines3")
    with warnings.catch_warnings():  # SuperSuit's vector env has no render_mode: None is right
        warnings.filterwarnings("ignore", message="The `render_mode` attribute is not defined")
        return VecMonitor(venv)


def _spaces(env: UAVFormationEnv) -> dict[str, list[int]]:
    agent = env.possible_agents[0]
    return {
        "observation_shape": list(env.observation_space(agent).shape),
        "action_shape": list(env.action_space(agent).shape),
    }


def train_ppo(
    env: UAVFormationEnv,
    settings: PPOSettings | None = None,
    out_dir: str | Path | None = None,
    *,
    describe: Mapping[str, Any] | None = None,
) -> PPOTraining:
    """Train one shared PPO policy for every UAV of ``env``.

    Args:
        env: the env to train on (its configuration, scenario and number of UAVs are the
            task); it is reset with ``settings.seed`` first, then stepped by SuperSuit, and
            closed at the end (by the vector env).
        settings: the run (default :class:`PPOSettings`); sets torch's thread count for
            this process to ``settings.torch_threads``.
        out_dir: where ``model.zip``, ``training.yaml``, ``config.yaml``, ``progress.csv``
            and ``training.png`` go (created; ``None`` writes nothing).
        describe: more to record in ``training.yaml`` (e.g. the scenario's name and the
            command line).

    Returns:
        The :class:`PPOTraining`.
    """
    s = settings if settings is not None else PPOSettings()
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(s.torch_threads)
    set_random_seed(s.seed)  # Python, NumPy, torch
    env.reset(seed=s.seed)  # later resets continue this generator
    venv = vector_env(env)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=s.n_steps,
        batch_size=s.batch_size,
        n_epochs=s.n_epochs,
        learning_rate=s.learning_rate,
        gamma=s.gamma,
        gae_lambda=s.gae_lambda,
        clip_range=s.clip_range,
        ent_coef=s.ent_coef,
        policy_kwargs={"net_arch": list(s.net_arch)},
        device="cpu",
        verbose=0,
    )
    # progress.csv in the run folder; without one no logger output at all (SB3's configure
    # would make a folder in the temporary directory)
    model.set_logger(configure(str(out), ["csv"]) if out is not None else Logger(None, []))
    t0 = time.perf_counter()
    model.learn(total_timesteps=s.total_timesteps)
    wall = time.perf_counter() - t0
    returns = [float(ep["r"]) for ep in (model.ep_info_buffer or ())]
    result = PPOTraining(
        model=model,
        out_dir=out,
        timesteps=int(model.num_timesteps),
        wall_time_s=wall,
        last_mean_return=float(np.mean(returns)) if returns else float("nan"),
    )
    if out is not None:
        model.save(out / MODEL_FILE)
        save_config(env.config, out / CONFIG_FILE)
        meta = {
            "settings": to_dict(s),
            "num_uavs": env.num_uavs,
            "max_cycles": env.max_cycles,
            **_spaces(env),
            "timesteps": result.timesteps,
            "wall_time_s": round(wall, 3),
            "last_mean_return": result.last_mean_return,
            **dict(describe or {}),
        }
        _write_yaml(out / META_FILE, meta)
        if returns:  # a learning curve needs finished episodes
            plot_training(out)
    venv.close()
    return result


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
    return x


def read_training(model_dir: str | Path) -> dict[str, Any]:
    """``training.yaml`` of a trained model's folder.

    Raises:
        ValueError: the folder, its ``model.zip`` or its ``training.yaml`` is missing or
            unreadable (named).
    """
    import yaml

    d = Path(model_dir)
    for name in (MODEL_FILE, META_FILE):
        if not (d / name).is_file():
            raise ValueError(f"{d}: not a trained PPO model folder (no {name})")
    try:
        meta = yaml.safe_load((d / META_FILE).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"{d / META_FILE}: unreadable ({exc})") from None
    if not isinstance(meta, dict) or "observation_shape" not in meta:
        raise ValueError(f"{d / META_FILE}: no observation_shape: not written by train_ppo")
    return meta


def plot_training(model_dir: str | Path, out: str | Path | None = None) -> Path:
    """Draw a run's learning curve from its ``progress.csv``: the mean return and the
    mean episode length of the last ≤ 100 finished slot-episodes, per rollout.

    Args:
        model_dir: a :func:`train_ppo` folder.
        out: the PNG (default ``model_dir/training.png``).

    Returns:
        The PNG's path.

    Raises:
        ValueError: no ``progress.csv``, or no rollout in it finished an episode.
    """
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = Path(model_dir)
    rows: list[tuple[float, float, float]] = []
    try:
        with (d / PROGRESS_FILE).open(encoding="utf-8") as f:
            for r in csv.DictReader(f):
                if r.get("rollout/ep_rew_mean"):
                    rows.append(
                        (
                            float(r["time/total_timesteps"]),
                            float(r["rollout/ep_rew_mean"]),
                            float(r["rollout/ep_len_mean"]),
                        )
                    )
    except OSError as exc:
        raise ValueError(f"{d / PROGRESS_FILE}: unreadable ({exc})") from None
    if not rows:
        raise ValueError(f"{d / PROGRESS_FILE}: no rollout finished an episode")
    t, ret, length = (np.array(c) for c in zip(*rows, strict=True))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    a1.plot(t, ret)
    a1.set_ylabel("mean return")
    a2.plot(t, length * float(_dt_of(d)))
    a2.set_ylabel("mean episode length, s")
    a2.set_xlabel("samples (UAV steps)")
    fig.suptitle(f"PPO training, {d.name}")
    fig.tight_layout()
    png = Path(out) if out is not None else d / "training.png"
    fig.savefig(png, dpi=100)
    plt.close(fig)
    return png


def _dt_of(model_dir: Path) -> float:
    from uav_env.config import load_config

    return float(load_config(model_dir / CONFIG_FILE).dynamics.dt)


class PPOPolicy:
    """A trained PPO model as a policy: greedy (deterministic) actions, all UAVs at once.

    Args:
        model: an SB3 ``PPO`` model whose observation and action spaces are the env's.
        deterministic: the mean action (True) or a sample of the policy's distribution.
    """

    name = "ppo"

    def __init__(self, model: Any, *, deterministic: bool = True) -> None:
        self.model = model
        self.deterministic = deterministic

    @classmethod
    def load(cls, model_dir: str | Path) -> PPOPolicy:
        """The model of a :func:`train_ppo` folder (on the CPU).

        Raises:
            ValueError: not a trained model folder (see :func:`read_training`).
        """
        read_training(model_dir)
        return cls(PPO.load(Path(model_dir) / MODEL_FILE, device="cpu"))

    @classmethod
    def for_env(cls, env: UAVFormationEnv, model_dir: str | Path) -> PPOPolicy:
        """:meth:`load`, after checking that the model was trained on ``env``'s spaces.

        Raises:
            ValueError: the folder is not a trained model, or its observation or action
                shape differs from ``env``'s (both named: the observation size depends on
                the env's sensing settings, not on the number of UAVs).
        """
        meta = read_training(model_dir)
        have = _spaces(env)
        for key in ("observation_shape", "action_shape"):
            if list(meta[key]) != have[key]:
                raise ValueError(
                    f"{model_dir}: trained with {key} {meta[key]}, the env has {have[key]}"
                )
        return cls.load(model_dir)

    def reset(self, seed: int | None = None) -> None:
        """Nothing to reset (the greedy policy is a function of the observation); with
        ``deterministic=False`` the sampling generator is torch's, seeded here."""
        if seed is not None and not self.deterministic:
            torch.manual_seed(seed)

    def __call__(self, observations: Mapping[str, npt.ArrayLike]) -> dict[str, FloatArray]:
        """Actions of every UAV in ``observations`` ((D,) each), one batched forward pass."""
        agents: Sequence[str] = list(observations)
        if not agents:
            return {}
        batch = np.stack([np.asarray(observations[a], dtype=np.float32) for a in agents])
        actions, _ = self.model.predict(batch, deterministic=self.deterministic)
        return {a: np.asarray(actions[i], dtype=np.float64) for i, a in enumerate(agents)}


class PPOFactory:
    """Picklable ``env -> PPOPolicy`` for :func:`uav_env.experiments.evaluation.evaluate`
    (spawned workers load the model themselves)."""

    def __init__(self, model_dir: str | Path) -> None:
        self.model_dir = str(model_dir)

    def __call__(self, env: UAVFormationEnv) -> PPOPolicy:
        return PPOPolicy.for_env(env, self.model_dir)


__all__ = [
    "INSTALL",
    "PPOFactory",
    "PPOPolicy",
    "PPOSettings",
    "PPOTraining",
    "plot_training",
    "read_training",
    "train_ppo",
    "vector_env",
]
