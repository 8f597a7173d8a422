"""``FormationVectorEnv``: B ``urban_formation`` missions in one process, as arrays.

A Gymnasium-vector-style env over the simulation core (:mod:`uav_env.core`): every call
steps all B missions of N UAVs at once and answers arrays with a mission axis and a UAV axis::

    from uav_env import make_vector_env

    venv = make_vector_env(num_envs=32, scenario="paper_urban", num_uavs=5)
    obs, infos = venv.reset(seed=0)                      # (32, 5, 119) float32
    obs, rewards, terminated, truncated, infos = venv.step(actions)   # actions (32, 5, 3)

Mission ``b`` flies exactly the episodes of a parallel env ``urban_formation_v1.parallel_env(
**env_kwargs)`` (``version=2``: ``urban_formation_v2``'s, the task a learner can win) reset
with ``seed + b`` and then reset without a seed after each episode: the same generator per
mission, the same core, the same task functions (tests/env/test_vector.py, to 1e-9).

* **A UAV's end is its row's.** ``terminated[b, i]`` / ``truncated[b, i]`` mark the step
  UAV i of mission b ends in. While its team flies on, its row is *inactive*: zero
  observation, reward 0, no end flag, ``infos["active"][b, i]`` False (a training loop masks
  such rows; :class:`agents.batched.BatchedVecEnv` does).
* **Auto-reset per mission, in the same step.** When every UAV of a mission has ended
  (collided or lost, arrived, trapped or the step limit), the mission starts its next
  episode at once: the observation returned is the new episode's first, the last one is in
  ``infos["final_observation"]`` (rows ``infos["final"]``), and ``infos["mission_done"][b]``
  is True with ``infos["success"][b]`` telling whether it arrived (docs/model.md §6.1) and
  ``infos["trapped"][b]`` whether it was found trapped.
* **Missions share their scene.** All missions draw from one mission source (one PyBullet
  world per scene, each mission on its own clock), so memory grows with the scenes, not
  with B.

Actions are checked once at the boundary: an array of shape (B, N, 3), real numbers, finite;
an error names the mission and the UAV. A mission whose reset fails (a start that cannot be
placed, a path that cannot be planned with this draw) is redrawn from its generator, and the
failure kept in :attr:`FormationVectorEnv.reset_failures` with the mission and its seed; after
:data:`RESET_ATTEMPTS` failed draws in a row the reset raises, naming them.
"""

from __future__ import annotations

import os
from collections import deque
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from uav_env.config import Config
from uav_env.env import UAVFormationEnv, observe_missions, task_v1
from uav_env.env_v2 import UAVFormationEnvV2, reset_arcs, task_v2
from uav_env.scenario.scene import Scene
from uav_env.sim.dynamics import saturate_norm
from uav_env.sim.sensing import as_batch

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
ObsArray = npt.NDArray[np.float32]

#: failed reset draws of one mission in a row before :meth:`FormationVectorEnv.reset` raises
RESET_ATTEMPTS = 20
#: the failed resets :attr:`FormationVectorEnv.reset_failures` keeps (the most recent)
FAILURES_KEPT = 1000


class FormationVectorEnv:
    """B missions of ``urban_formation_v1`` (or ``_v2``) stepped together (module docstring).

    Args:
        num_envs: B ≥ 1, the missions flown at once.
        version: 1 (``urban_formation_v1``'s rewards and ends) or 2 (``urban_formation_v2``'s,
            :class:`~uav_env.env_v2.UAVFormationEnvV2`).
        env_kwargs: keyword arguments of :class:`~uav_env.env.UAVFormationEnv` (``scenario``,
            ``num_uavs``, ``formation``, ``spacing``, ``max_cycles``, ``dt``, ``config``,
            ``path``, ``planner``; no ``render_mode``).

    Attributes:
        num_envs: B.
        num_agents: N, the UAVs of each mission.
        single_observation_space: one UAV's observation space (the parallel env's).
        single_action_space: one UAV's action space, ``Box(-1, 1, (3,))``.
        observation_space: ``Box`` of shape (B, N, size).
        action_space: ``Box(-1, 1, (B, N, 3))``.
        config: the resolved configuration tree.
        reset_failures: ``(mission, seed, reason)`` of the last :data:`FAILURES_KEPT`
            failed reset draws (the mission was redrawn).
        episodes: finished mission episodes so far.

    Raises:
        ValueError: ``num_envs`` not an integer ≥ 1, a version other than 1 or 2, or a bad
            env argument (as the parallel env's).
    """

    metadata: dict[str, Any] = {"name": "urban_formation_v1", "autoreset_mode": "same-step"}  # noqa: RUF012

    def __init__(self, num_envs: int, *, version: int = 1, **env_kwargs: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer):
            raise ValueError(f"num_envs: expected an integer, got {num_envs!r}")
        if num_envs < 1:
            raise ValueError(f"num_envs: must be ≥ 1, got {num_envs}")
        if version not in (1, 2) or isinstance(version, bool):
            raise ValueError(f"version: expected 1 or 2, got {version!r}")
        if "render_mode" in env_kwargs:
            raise TypeError("render_mode: the vector env does not render; use the parallel env")
        # the parallel env resolves and validates every argument, builds the mission source
        # and the spaces; its source then serves every mission
        self.version = int(version)
        self._template = (UAVFormationEnv if version == 1 else UAVFormationEnvV2)(**env_kwargs)
        self.metadata = {**self.metadata, "name": f"urban_formation_v{self.version}"}
        t = self._template
        self.num_envs = int(num_envs)
        self.num_agents = t.num_uavs
        self.config: Config = t.config
        self.layout = t.layout
        self.observation_scale = t.observation_scale
        self.possible_agents = list(t.possible_agents)
        self.single_observation_space = t.observation_space(t.possible_agents[0])
        self.single_action_space = t.action_space(t.possible_agents[0])
        b, n = self.num_envs, self.num_agents
        size = self.layout.size
        low = np.broadcast_to(self.single_observation_space.low, (b, n, size))
        high = np.broadcast_to(self.single_observation_space.high, (b, n, size))
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(b, n, 3), dtype=np.float32)
        self._core = t.core.widened(b)
        self._rngs: list[np.random.Generator] = []
        self._seeds: list[int | None] = [None] * b
        self._obs = np.zeros((b, n, size), dtype=np.float32)
        #: (B, N) v2: each UAV's path position, m
        self._s = np.zeros((b, n))
        self._started = False
        self._closed = False
        self.reset_failures: deque[tuple[int, int | None, str]] = deque(maxlen=FAILURES_KEPT)
        self.episodes = 0

    # ------------------------------------------------------------------------------ API

    def reset(
        self, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[ObsArray, dict[str, Any]]:
        """Start every mission: mission b's generator is seeded with ``seed + b``.

        Args:
            seed: a non-negative integer, or ``None`` (each mission seeded from entropy).
            options: not supported (``None``); the parallel env takes per-episode options.

        Returns:
            ``(obs, infos)``: (B, N, size) observations and ``infos["active"]`` (B, N).

        Raises:
            ValueError: a bad seed or options.
            RuntimeError: a mission none of :data:`RESET_ATTEMPTS` draws could start.
        """
        if seed is not None and (
            isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0
        ):
            raise ValueError(f"seed: expected a non-negative integer or None, got {seed!r}")
        if options:
            raise ValueError("options: the vector env takes no reset options")
        self._core.sources[0].reopen()
        self._closed = False
        b = self.num_envs
        self._seeds = [None if seed is None else int(seed) + k for k in range(b)]
        self._rngs = [np.random.default_rng(s) for s in self._seeds]
        for k in range(b):
            self._obs[k] = self._start(k)
        self._started = True
        return self._obs.copy(), {"active": self._core.alive.copy()}

    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[ObsArray, FloatArray, BoolArray, BoolArray, dict[str, Any]]:
        """Step every mission with ``actions`` ((B, N, 3) in [-1, 1], as the parallel env's).

        Returns:
            ``(obs, rewards, terminated, truncated, infos)``: (B, N, size) float32, (B, N)
            float64, (B, N) bool, (B, N) bool, and infos of arrays: ``active`` (B, N) rows
            whose observation is a flying UAV's; ``acted`` (B, N) rows that flew this step;
            ``final`` (B, N) rows whose UAV's episode ended this step, with
            ``final_observation`` (B, N, size) their last observations; ``mission_done``,
            ``success`` and ``trapped`` (B,); ``positions`` (B, N, 3) the UAV positions this
            step reached (before a mission's auto-reset), m; ``formation_error``,
            ``min_obstacle_distance``, ``collision``, ``lost`` (B, N) of this step.

        Raises:
            RuntimeError: before :meth:`reset` or after :meth:`close`.
            ValueError: a wrong shape, a non-numeric dtype or a NaN/inf action (names the
                mission and the UAV); nothing has changed then.
        """
        if not self._started:
            raise RuntimeError("step() called before reset()")
        if self._closed:
            raise RuntimeError("step() called after close(); call reset() to fly again")
        a = self._checked_actions(actions)
        u_max = self.config.dynamics.u_max
        u = saturate_norm(a.clip(-1.0, 1.0) * u_max, u_max, check=False)
        core = self._core
        acted = core.alive.copy()
        out = core.step(u)
        sensed = out.sensing
        obs = observe_missions(
            core, out.rows, sensed, out.e_p, out.path_points, self.layout,
            self.observation_scale,
        )  # fmt: skip
        if self.version == 1:
            _, reward, dies = task_v1(self.config, out.e_norm, out.progress, sensed, u, out.arrived)
        else:
            self._s, _, reward, dies = task_v2(
                self.config, core, out.rows, self._s, out.e_norm, sensed, u, out.arrived
            )
        dies &= acted
        terminated = (dies | out.arrived[:, None]) & acted
        truncated = acted & out.truncated[:, None] & ~terminated
        rewards = np.where(acted, reward, 0.0)
        core.retire(dies)
        ended = terminated | truncated
        mission_done = out.arrived | out.truncated | ~core.alive.any(axis=1)
        obs[~acted] = 0.0
        final_obs = np.where(ended[..., None], obs, np.float32(0.0))
        obs[ended] = 0.0
        reached = core.p.copy()
        for k in np.flatnonzero(mission_done).tolist():
            self.episodes += 1
            obs[k] = self._start(k)
        self._obs = obs
        infos = {
            "active": core.alive.copy(),
            "acted": acted,
            "final": ended,
            "final_observation": final_obs,
            "mission_done": mission_done,
            "positions": reached,
            "success": out.arrived.copy(),
            "trapped": out.trapped.copy(),
            "formation_error": np.where(acted, out.e_norm, 0.0),
            "min_obstacle_distance": sensed.min_obstacle,
            "collision": sensed.collided,
            "lost": sensed.lost,
        }
        return obs.copy(), rewards, terminated, truncated, infos

    def close(self) -> None:
        """Disconnect every PyBullet client (idempotent; :meth:`reset` opens them again)."""
        self._closed = True
        self._template.close()

    # --------------------------------------------------------------------------- state

    @property
    def positions(self) -> FloatArray:
        """(B, N, 3) UAV positions, m (a copy)."""
        return self._core.p.copy()

    @property
    def velocities(self) -> FloatArray:
        """(B, N, 3) UAV velocities, m/s (a copy)."""
        return self._core.v.copy()

    @property
    def alive(self) -> BoolArray:
        """(B, N) which UAVs fly (a copy)."""
        return self._core.alive.copy()

    @property
    def leader_positions(self) -> FloatArray:
        """(B, 3) the virtual leaders' positions, m."""
        return self._core.lead.p.copy()

    def scene(self, b: int) -> Scene:
        """The scene mission ``b`` flies."""
        return self._core.mission(b).scene

    # ------------------------------------------------------------------------ helpers

    def _start(self, k: int) -> ObsArray:
        """Reset mission ``k`` from its generator (redrawing failed draws); its first
        observations."""
        core = self._core
        for _ in range(RESET_ATTEMPTS):
            try:
                core.reset(k, self._rngs[k])
                break
            except ValueError as exc:
                self.reset_failures.append((k, self._seeds[k], str(exc)))
        else:
            raise RuntimeError(
                f"mission {k} (seed {self._seeds[k]}): {RESET_ATTEMPTS} reset draws in a row "
                f"failed; the last: {self.reset_failures[-1][2]}"
            )
        if self.version == 2:
            self._s[k] = reset_arcs(self.config, core, [k])[0]
        sensed = core.sense(k)
        e_p = core.p[k] - (core.lead.p[k] + core.offsets[k])
        path_points = core.path_points(k, sensed.min_obstacle)
        return observe_missions(
            core, [k], as_batch(sensed), e_p[None], path_points[None], self.layout,
            self.observation_scale,
        )[0]  # fmt: skip

    def _checked_actions(self, actions: npt.ArrayLike) -> FloatArray:
        """(B, N, 3) float64 actions, or ``ValueError`` naming the mission and UAV."""
        try:
            a = np.asarray(actions)
        except ValueError:  # ragged nested lists
            raise ValueError("actions: expected a (B, N, 3) array, got a ragged sequence") from None
        shape = (self.num_envs, self.num_agents, 3)
        if a.dtype.kind not in "fiu":
            raise ValueError(f"actions: expected real numbers, got dtype {a.dtype}")
        if a.shape != shape:
            raise ValueError(f"actions: expected shape {shape}, got {a.shape}")
        a = a.astype(np.float64, copy=False)
        finite = np.isfinite(a).all(axis=2)
        if not finite.all():
            k, i = (int(x[0]) for x in np.nonzero(~finite))
            raise ValueError(f"actions[{k}, {i}] (mission {k}, uav_{i}): not finite: {a[k, i]}")
        return a


def make_vector_env(
    num_envs: int,
    scenario: str | os.PathLike[str] | Scene = "paper_urban",
    *,
    version: int = 1,
    **env_kwargs: Any,
) -> FormationVectorEnv:
    """B missions of ``urban_formation_v1`` (``version=2``: ``_v2``) in one process
    (:class:`FormationVectorEnv`).

    Args:
        num_envs: B, the missions flown at once.
        version: 1 or 2, the task (``urban_formation_v1`` or ``urban_formation_v2``).
        scenario: as the parallel env's (a scene name or file, a :class:`Scene`,
            ``"random_city"``…).
        env_kwargs: the parallel env's other keyword arguments (``num_uavs``, ``config``,
            ``max_cycles``…).
    """
    return FormationVectorEnv(num_envs, version=version, scenario=scenario, **env_kwargs)


__all__ = ["RESET_ATTEMPTS", "FormationVectorEnv", "make_vector_env"]
