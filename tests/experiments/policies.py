"""Scripted test policies for the evaluation harness (importable by spawned workers)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from uav_env.env import UAVFormationEnv


class Hover:
    """Zero acceleration for every agent; no diagnostics."""

    def reset(self, seed: int | None = None) -> None:
        self.seed = seed

    def __call__(self, observations: Mapping[str, Any]) -> dict[str, np.ndarray]:
        return {a: np.zeros(3, dtype=np.float32) for a in observations}

    @classmethod
    def for_env(cls, env: UAVFormationEnv) -> Hover:
        return cls()


class ScriptedModes(Hover):
    """Hovers and reports Mode 2 for every agent on its first ``emergency`` calls, then 1."""

    def __init__(self, n: int, emergency: int = 5) -> None:
        self.n, self.emergency = n, emergency
        self.calls: list[np.ndarray] = []

    def reset(self, seed: int | None = None) -> None:
        self.calls = []

    def __call__(self, observations: Mapping[str, Any]) -> dict[str, np.ndarray]:
        mode = 2 if len(self.calls) < self.emergency else 1
        self.calls.append(np.full(self.n, float(mode)))
        return super().__call__(observations)

    def diagnostics(self) -> dict[str, np.ndarray]:
        return {"mode": np.stack(self.calls)}

    @classmethod
    def for_env(cls, env: UAVFormationEnv) -> ScriptedModes:
        return cls(env.num_uavs)


class NaNPolicy(Hover):
    """An invalid action for the first agent."""

    def __call__(self, observations: Mapping[str, Any]) -> dict[str, np.ndarray]:
        out = super().__call__(observations)
        out[next(iter(out))] = np.full(3, np.nan, dtype=np.float32)
        return out

    @classmethod
    def for_env(cls, env: UAVFormationEnv) -> NaNPolicy:
        return cls()


class Climb(Hover):
    """Full upward acceleration for ``uav_2`` (off the top of the map), the others hover."""

    def __call__(self, observations: Mapping[str, Any]) -> dict[str, np.ndarray]:
        out = super().__call__(observations)
        if "uav_2" in out:
            out["uav_2"] = np.array([0.0, 0.0, 1.0], dtype=np.float32)
        return out

    @classmethod
    def for_env(cls, env: UAVFormationEnv) -> Climb:
        return cls()
