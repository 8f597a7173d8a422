"""A trained model (:func:`agents.training.train`) as a policy of the evaluation harness.

:class:`LearnedPolicy` flies a ``ppo`` model (its actions are the env's) or a ``residual``
model (its actions are bounded corrections of the hierarchical controller's: the policy
runs the controller on the same observations and adds ``residual_scale`` times the
model's action). Greedy (the Gaussian's mean) by default, every UAV in one batched forward
pass, so ``uav-formation fly|evaluate|experiment formation --policy ppo:DIR`` or
``--policy residual:DIR`` and the paper's formation metrics apply to it unchanged.

Needs the ``clients`` extra (SB3, torch); importing this module without it raises
``ImportError`` naming the install command.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from uav_env.env import UAVFormationEnv

INSTALL = ".venv/bin/pip install -c constraints.txt -e '.[clients]'"
try:
    import torch

    from agents.training import KINDS, META_FILE, MODEL_FILE, MaskedPPO
except ImportError as exc:  # pragma: no cover - the clients extra is installed in CI
    raise ImportError(f"agents.ppo needs the 'clients' extra: {INSTALL} ({exc})") from exc

FloatArray = npt.NDArray[np.float64]


def read_training(model_dir: str | Path, kind: str | None = None) -> dict[str, Any]:
    """``training.yaml`` of a trained model's folder.

    Args:
        model_dir: a folder :func:`agents.training.train` wrote.
        kind: the policy kind it must hold (``ppo`` or ``residual``), or any.

    Raises:
        ValueError: the folder, its ``model.zip`` or its ``training.yaml`` is missing or
            unreadable, or it holds another kind of model (named).
    """
    import yaml

    d = Path(model_dir)
    for name in (MODEL_FILE, META_FILE):
        if not (d / name).is_file():
            raise ValueError(f"{d}: not a trained model folder (no {name})")
    try:
        meta = yaml.safe_load((d / META_FILE).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"{d / META_FILE}: unreadable ({exc})") from None
    if not isinstance(meta, dict) or meta.get("kind") not in KINDS:
        raise ValueError(f"{d / META_FILE}: no policy kind: not written by uav-formation train")
    if kind is not None and meta["kind"] != kind:
        raise ValueError(f"{d}: a {meta['kind']} model, not {kind} (fly it as {meta['kind']}:{d})")
    return meta


class LearnedPolicy:
    """A trained model as a policy (a ``ppo`` or a ``residual`` one).

    Args:
        model: the trained :class:`~agents.training.MaskedPPO`.
        kind: ``ppo`` or ``residual``.
        residual_scale: the residual's bound, units of u_max (``residual`` only).
        controller: the hierarchical controller of the env (``residual`` only).
        deterministic: the Gaussian's mean (True) or a sample of it.
    """

    def __init__(
        self,
        model: Any,
        kind: str = "ppo",
        *,
        residual_scale: float = 0.0,
        controller: Any = None,
        deterministic: bool = True,
    ) -> None:
        if kind not in KINDS:
            raise ValueError(f"kind: {kind!r} is not one of {', '.join(KINDS)}")
        if kind == "residual" and controller is None:
            raise ValueError("controller: a residual policy needs the controller it corrects")
        self.model = model
        self.kind = kind
        self.name = kind
        self.residual_scale = float(residual_scale)
        self.controller = controller
        self.deterministic = deterministic

    @classmethod
    def for_env(
        cls, env: UAVFormationEnv, model_dir: str | Path, kind: str | None = None
    ) -> LearnedPolicy:
        """The model of ``model_dir``, checked against ``env``'s observation (sets torch to
        one thread in this process).

        Raises:
            ValueError: not a trained model folder (or not of ``kind``), or its observation
                size differs from ``env``'s (both named: the size depends on the env's
                sensing settings, not on the number of UAVs), or a residual model on an env
                the controller cannot read.
        """
        meta = read_training(model_dir, kind)
        size = int(env.layout.size)
        trained = int(meta["env_observation_size"])
        if trained != size:
            raise ValueError(
                f"{model_dir}: trained on observations of {trained} numbers per UAV, the env "
                f"has {size} (fly it with its own config: --config {model_dir}/config.yaml)"
            )
        # a batch of N rows is too small to share out: more threads only spin (20 ms a call
        # instead of 1.6 ms on a loaded 2-core machine)
        torch.set_num_threads(1)
        model = MaskedPPO.load(Path(model_dir) / MODEL_FILE, device="cpu")
        if meta["kind"] == "ppo":
            return cls(model, "ppo")
        from baselines import HierarchicalController

        try:
            controller = HierarchicalController.for_env(env)
        except ValueError as exc:
            raise ValueError(f"{model_dir}: a residual model, but {exc}") from None
        return cls(
            model, "residual", residual_scale=float(meta["settings"]["residual_scale"]),
            controller=controller,
        )  # fmt: skip

    def reset(self, seed: int | None = None) -> None:
        """Reset the controller (residual); with ``deterministic=False`` seed torch's
        sampling."""
        if self.controller is not None:
            self.controller.reset(seed=seed)
        if seed is not None and not self.deterministic:
            torch.manual_seed(seed)

    def __call__(self, observations: Mapping[str, npt.ArrayLike]) -> dict[str, FloatArray]:
        """Actions of every UAV in ``observations`` ((D,) each), one batched forward pass."""
        agents: Sequence[str] = list(observations)
        if not agents:
            if self.controller is not None:
                self.controller({})
            return {}
        batch = np.stack([np.asarray(observations[a], dtype=np.float32) for a in agents])
        if self.controller is None:
            actions, _ = self.model.predict(batch, deterministic=self.deterministic)
            return {a: np.asarray(actions[i], dtype=np.float64) for i, a in enumerate(agents)}
        base_d = self.controller(observations)
        base = np.stack([np.asarray(base_d[a], dtype=np.float32) for a in agents])
        delta, _ = self.model.predict(
            np.concatenate([batch, base], axis=1), deterministic=self.deterministic
        )
        act = np.clip(base + self.residual_scale * np.clip(delta, -1.0, 1.0), -1.0, 1.0)
        return {a: np.asarray(act[i], dtype=np.float64) for i, a in enumerate(agents)}

    def diagnostics(self) -> dict[str, FloatArray]:
        """The controller's diagnostics (residual; modes and weights per step and UAV), else
        none."""
        return self.controller.diagnostics() if self.controller is not None else {}


#: the name the harness and earlier code use for a ``ppo`` model
PPOPolicy = LearnedPolicy


class LearnedFactory:
    """Picklable ``env -> LearnedPolicy`` for :func:`uav_env.experiments.evaluation.evaluate`
    (spawned workers load the model themselves)."""

    def __init__(self, model_dir: str | Path, kind: str | None = None) -> None:
        self.model_dir = str(model_dir)
        self.kind = kind

    def __call__(self, env: UAVFormationEnv) -> LearnedPolicy:
        return LearnedPolicy.for_env(env, self.model_dir, self.kind)


PPOFactory = LearnedFactory

__all__ = [
    "INSTALL",
    "LearnedFactory",
    "LearnedPolicy",
    "PPOFactory",
    "PPOPolicy",
    "read_training",
]
