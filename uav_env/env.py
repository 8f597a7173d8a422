"""``UAVFormationEnv``: the PettingZoo parallel environment of ``urban_formation_v1``.

A thin shell over the simulation core (:mod:`uav_env.core`, a batch of one mission: the
dynamics, the collision world, sensing, the virtual leader and the mission's end): it adds
the observations (:mod:`uav_env.task.observation`), rewards (:mod:`uav_env.task.rewards`),
metrics (:mod:`uav_env.task.metrics`) and the PettingZoo ``ParallelEnv`` API. It owns no
physics and no force law of its own.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from uav_env.config import Config, load_config, override
from uav_env.control.formation import formation_offsets
from uav_env.core import MissionBatch
from uav_env.guidance.leader import VirtualLeader
from uav_env.guidance.mission import (
    RANDOM_CITY,
    FixedSceneSource,
    Mission,
    MissionSource,
    RandomCitySource,
    parse_random_city,
    random_city_scene,
)
from uav_env.render import EnvView
from uav_env.scenario import validate_scene
from uav_env.scenario.scene import Scene
from uav_env.sim.dynamics import saturate_norm
from uav_env.sim.sensing import Sensing, as_batch, team_of
from uav_env.task.metrics import Trajectory, formation_summary, summary_kwargs
from uav_env.task.observation import ObservationLayout, ObservationScale, encode_observations
from uav_env.task.recording import TrajectoryRecorder
from uav_env.task.rewards import reward_terms, total_reward

if TYPE_CHECKING:
    from uav_env.planning import Planner

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
ObsArray = npt.NDArray[np.float32]

AGENT_PREFIX = "uav_"


def observe_missions(
    core: MissionBatch,
    rows: Sequence[int],
    sensed: Sensing,
    e_p: FloatArray,
    path_points: FloatArray,
    layout: ObservationLayout,
    scale: ObservationScale,
) -> ObsArray:
    """(R, N, layout.size) observations of the UAVs of the R missions ``rows`` (finished
    UAVs' rows included), encoded at once.

    Args:
        core: the missions' state.
        rows: the missions, R of them.
        sensed: their sensing, with a leading axis over ``rows``.
        e_p: (R, N, 3) their formation errors, m.
        path_points: (R, N, 3) their UAVs' nearest reachable path points, m.
        layout: the observation layout.
        scale: the observation normalisation.
    """
    n, k = core.num_uavs, core.k_sensed
    idx = list(rows)
    if len(idx) == 1:  # one team: its (N, ·) arrays
        b = idx[0]
        lead = core.lead
        p, v = core.p[b], core.v[b]
        lead_v = lead.v[b]
        obs = encode_observations(
            layout, p, v, e_p[0], v - lead_v, lead.p[b], lead_v, lead.target[b],
            path_points[0], lead.goal[b], sensed.points[0, :n, :k], sensed.velocity[0, :n, :k],
            sensed.mask[0, :n, :k], core.alive[b],
            None if sensed.lidar is None else sensed.lidar[0], scale,
            off_diagonal=core.off_diagonal, check=False,
        )[None]  # fmt: skip
    else:
        p, v, alive = core.p[idx], core.v[idx], core.alive[idx]
        lead_p = core.lead.p[idx][:, None, :]
        lead_v = core.lead.v[idx][:, None, :]
        target = core.lead.target[idx][:, None, :]
        goal = core.lead.goal[idx][:, None, :]
        obs = encode_observations(
            layout, p, v, e_p, v - lead_v, lead_p, lead_v, target, path_points, goal,
            sensed.points[:, :n, :k], sensed.velocity[:, :n, :k], sensed.mask[:, :n, :k],
            alive, sensed.lidar, scale, off_diagonal=core.off_diagonal, check=False,
        )  # fmt: skip
    if layout.fold:  # the column fold β of each mission (docs/model.md §4.6)
        obs[..., layout.slices["fold"]] = core.fold[idx][:, None, None]
    return obs


def task_v1(
    config: Config,
    e_norm: FloatArray,
    progress: float | FloatArray,
    sensed: Sensing,
    u: FloatArray,
    success: bool | BoolArray,
) -> tuple[dict[str, FloatArray], FloatArray, BoolArray]:
    """The task of ``urban_formation_v1`` for one mission's step (or B missions' at once:
    every array below with a leading mission axis, ``sensed`` stacked).

    Args:
        config: the reward weights, ``safety`` and ``env.terminate_on_collision``.
        e_norm: (N,) formation error norms, m.
        progress: the leader's arc-length progress this step, m.
        sensed: the sensing of the new state.
        u: (N, 3) applied accelerations, m/s².
        success: the mission succeeded this step.

    Returns:
        ``(terms, reward, dies)``: the (N,) reward terms of
        :func:`uav_env.task.rewards.reward_terms`, their (N,) total, and (N,) which UAVs'
        episodes end this step (leaving the map; colliding when
        ``env.terminate_on_collision``), besides success and truncation.
    """
    collided, lost = sensed.collided, sensed.lost
    terms = reward_terms(
        e_norm, progress, sensed.min_obstacle, collided | lost, u, success,
        config.reward, config.safety, config.dynamics.u_max, check=False,
    )  # fmt: skip
    dies = lost | (collided if config.env.terminate_on_collision else False)
    return terms, total_reward(terms, check=False), dies


class UAVFormationEnv(ParallelEnv[str, ObsArray, ObsArray]):
    """A formation of N follower UAVs tracking a virtual leader along a global path through a city.

    The mission comes from the paper (Wang et al., Sensors 2026): a virtual leader flies the
    global path (planned by DASRRT* by default) and waits for lagging UAVs; each follower
    ``uav_i`` must hold its formation offset ``d_i`` from the leader while avoiding the static
    buildings and trees, the moving obstacles and each other. One agent per follower;
    ``uav_0`` is the paper's U1, whose offset is zero.

    ## Action Space

    ``Box(-1, 1, (3,), float32)`` per agent: the commanded acceleration in the world frame,
    divided by ``u_max`` (6 m/s² by default). Components outside [-1, 1] are clipped, the
    vector is scaled by ``u_max`` and its norm saturated to ``u_max``
    (``u = sat(clip(a, -1, 1) · u_max)``). NaN/inf, a wrong shape, a non-numeric dtype or an
    unknown agent id raise before any state changes; an action for an agent that has already
    finished is ignored.

    ## Observation Space

    ``Box(low, high, (size,), float32)``, the same size for every N, laid out by
    :class:`uav_env.task.observation.ObservationLayout` (defaults: 4 neighbours, 4 obstacles,
    16 obstacle ranges, no lidar; 119 entries), decoded by its ``decode`` (in SI units with
    the env's :attr:`observation_scale`). Everything is relative to the agent, in the world
    frame, and normalised: errors and leader/target/path offsets by ``env.obs_scale``
    (10 m), velocities by v_max, neighbour positions by the communication range
    ``safety.r_comm``, obstacle points and ranges by r_u, the goal distance by
    ``env.goal_scale``; every entry is clipped into the finite bounds ([-1, 1]; masks,
    distances and lidar [0, 1]).

    | Slice               | Size        | Content                                              |
    |---------------------|-------------|------------------------------------------------------|
    | velocity            | 3           | own velocity                                         |
    | e_p                 | 3           | formation position error p_i − (p_0 + d_i)           |
    | e_v                 | 3           | formation velocity error v_i − v_0                   |
    | leader_rel_pos      | 3           | p_0 − p_i                                            |
    | leader_rel_vel      | 3           | v_0 − v_i                                            |
    | local_target_rel    | 3           | leader's local target − p_i                          |
    | path_point_rel      | 3           | own nearest path point − p_i (on the stretch from    |
    |                     |             | ``env.path_window`` behind the leader to its target) |
    | goal_dir            | 3           | unit vector to the mission goal                      |
    | goal_dist           | 1           | distance to the goal                                 |
    | anchor              | 10          | U1 (``uav_0``), as a neighbour slot (mask 0 for U1   |
    |                     |             | itself, or out of comm range, or dead)               |
    | neighbours          | k_n · 10    | k_n nearest alive UAVs in comm range (but U1 for the |
    |                     |             | followers): rel. position, rel. velocity, e_p, mask  |
    | obstacles           | k_o · 7     | k_o nearest obstacle points within r_u: rel. position|
    |                     |             | obstacle velocity, mask                              |
    | obstacle_ranges     | k_r         | distances of the k_r nearest obstacles within r_u    |
    |                     |             | (1 = none): the inputs of the complexity η           |
    | lidar               | n_lidar     | normalised ray ranges (0 = touching, 1 = free)       |

    ``state()`` is the global state (``state_space``, float32): all UAV positions (N·3),
    velocities (N·3), alive flags (N), leader position (3), leader velocity (3) and the
    leader's local target (3); positions are clipped to the map box enlarged by
    ``env.lost_margin``.

    ## Rewards

    Per agent, :func:`uav_env.task.rewards.reward_terms` (weights in
    :class:`~uav_env.config.RewardConfig`): a formation-error penalty, the leader's progress
    along the path, an obstacle-proximity penalty inside r_u, a collision penalty (also for
    leaving the map, so that leaving never pays), a control penalty on ‖u‖²/u_max² and a
    goal bonus when the mission ends at the goal. The last step's terms are in
    :attr:`reward_terms`.

    ## Starting State

    The leader starts at the scene's lead position; the followers at their formation slots
    (the scene's own positions when its formation has ``num_uavs`` UAVs and no shape is asked
    for, else ``formation_offsets(num_uavs, shape)`` around the lead position), plus optional
    Gaussian noise ``env.init_noise``; all velocities are zero. ``"random_city"`` draws a city
    from the mission pool with the reset generator. ``reset(options=...)`` takes
    ``{"positions": (N, 3)}`` (explicit initial positions, e.g. the paper's disturbed starts)
    and ``{"city": k}`` (pool city k).

    ## Episode End

    * Termination of one agent: it collides (obstacle clearance < δ_safe, or closer than r_s
      to another UAV) when ``env.terminate_on_collision`` (else it is penalised and flies
      on), or it leaves the map box by more than ``env.lost_margin``.
    * Termination of all agents (arrived): the leader and every flying UAV's slot at the
      goal are within ``planner.eps_goal`` of the goal (docs/model.md §6.1, the rule the
      summary's ``success`` and ``target_reached`` use, so a successful episode ends at the
      step it arrived).
    * Truncation: after ``max_cycles`` steps, or at the step the mission is found trapped
      (``env.end_trapped``: over ``metrics.trap_window`` neither the leader nor the UAVs'
      mean distance to their goal slots made ``metrics.trap_progress``, and the leader was
      not waiting for a moving obstacle; ``infos[agent]["trapped"]`` is True then);
      ``infos[agent]["TimeLimit.truncated"]`` is True.

    Every step's ``infos[agent]`` has the same keys (RL clients such as TorchRL need fixed
    keys): ``formation_error`` (m), ``min_obstacle_distance`` (m, capped at r_u),
    ``min_neighbour_distance`` (m, inf when alone), ``collision``, ``lost``, ``trapped`` and
    ``TimeLimit.truncated``. When an episode ends, :attr:`episode_summary` holds the
    :func:`uav_env.task.metrics.formation_summary` of :meth:`trajectory`, and keeps it through
    the next :meth:`reset` until the next episode ends (RL clients reset at once).

    ## Arguments

    ```python
    from uav_env import urban_formation_v1
    env = urban_formation_v1.parallel_env(scenario="paper_urban", num_uavs=5,
                                          render_mode="rgb_array")
    ```

    * ``scenario``: a shipped scene name, a scene file path, a :class:`Scene` (validated as
      a scene file is), ``"random_city"`` (a seeded city per reset, from a pool: the
      ``mission`` group), ``"random_city:SEED"`` (that generated city) or
      ``"random_city:A-B"`` (the pool of cities A … B).
    * ``num_uavs``: number of follower UAVs N ≥ 1 (default 5).
    * ``formation``: ``"v"``, ``"line"``, ``"wedge"`` or ``"diamond"``; ``None`` keeps the
      scene's formation when its N matches, else ``"v"``. ``spacing``: slot spacing, m.
    * ``max_cycles``: steps before truncation (default ``EnvConfig.max_cycles``).
    * ``dt``: control step, s (default ``DynamicsConfig.dt`` = 0.05).
    * ``render_mode``: ``None``, ``"rgb_array"`` (uint8 H×W×3) or ``"human"`` (a window).
    * ``config``: a :class:`~uav_env.config.Config`, a YAML/JSON override file, or a mapping
      of overrides (``{"env": {"init_noise": 0.2}, "mission": {"pool_size": 3}}``): every
      parameter of the env, its mission, its planner and its rendering is in this one tree.
    * ``path``: an explicit (K, 3) global path (fixed scenes only; skips planning).
    * ``planner``: a planner instance used instead of ``mission.planner``.

    Unknown keyword arguments are an error (``TypeError``).

    ## Version History

    * v1: observations gain ``goal_dir``, ``goal_dist``, the ``anchor`` slot (U1) and
      ``obstacle_ranges`` (what the paper's controller needs, for every policy); leaving the
      map is penalised like a collision; every step's infos have the same keys (the episode
      summary moved to :attr:`episode_summary`). Later within v1 (observation and reward
      unchanged): an episode ends at the step the mission arrives, by the rule the summary's
      ``success`` uses (it used to wait for the mean error to settle), and a mission found
      trapped is truncated there (``env.end_trapped``; the ``trapped`` info), docs/model.md
      §6.1.
    * v0: initial version.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012 - PettingZoo convention
        "name": "urban_formation_v1",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 20,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        scenario: str | os.PathLike[str] | Scene = "paper_urban",
        num_uavs: int = 5,
        *,
        formation: str | None = None,
        spacing: float = 2.0,
        max_cycles: int | None = None,
        dt: float | None = None,
        render_mode: str | None = None,
        config: Config | str | os.PathLike[str] | Mapping[str, Any] | None = None,
        path: npt.ArrayLike | None = None,
        planner: Planner | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            modes = ", ".join(self.metadata["render_modes"])
            raise ValueError(f"render_mode: {render_mode!r} is not one of None, {modes}")
        if isinstance(num_uavs, bool) or not isinstance(num_uavs, (int, np.integer)):
            raise ValueError(f"num_uavs: expected an integer, got {num_uavs!r}")
        if num_uavs < 1:
            raise ValueError(f"num_uavs: must be ≥ 1, got {num_uavs}")
        if isinstance(config, Config):
            cfg = config
        elif isinstance(config, Mapping):
            cfg = override(Config(), config, where="config: ")
        else:
            cfg = load_config(None if config is None else os.fspath(config))
        if dt is not None:
            cfg = override(cfg, {"dynamics": {"dt": dt}}, where="dt: ")
        if max_cycles is not None:
            if isinstance(max_cycles, bool) or not isinstance(max_cycles, (int, np.integer)):
                raise ValueError(f"max_cycles: expected an integer, got {max_cycles!r}")
            if max_cycles < 1:
                raise ValueError(f"max_cycles: must be ≥ 1, got {max_cycles}")
        self.config = cfg
        self.render_mode = render_mode
        self.max_cycles = int(max_cycles) if max_cycles is not None else cfg.env.max_cycles
        self.num_uavs = int(num_uavs)
        self._shape_arg = formation
        if (
            isinstance(spacing, bool)
            or not isinstance(spacing, (int, float, np.floating))
            or not (math.isfinite(spacing) and spacing > 0)
        ):
            raise ValueError(f"spacing: must be a finite number > 0, got {spacing!r}")
        self._spacing = float(spacing)
        if formation is not None:
            formation_offsets(self.num_uavs, formation, self._spacing)  # validates early

        self._source: MissionSource = self._make_source(scenario, path, planner)

        n = self.num_uavs
        self.possible_agents = [f"{AGENT_PREFIX}{i}" for i in range(n)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._all_rows = list(range(n))
        self.layout = ObservationLayout.from_config(cfg)
        low = np.asarray(self.layout.low, dtype=np.float32)
        high = np.asarray(self.layout.high, dtype=np.float32)
        self.observation_spaces = {
            a: spaces.Box(low, high, dtype=np.float32) for a in self.possible_agents
        }
        self.action_spaces = {
            a: spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32) for a in self.possible_agents
        }
        self.observation_scale = ObservationScale.from_config(cfg)
        self._state_space: spaces.Box | None = None
        self._state_box: tuple[FloatArray, FloatArray] | None = None

        # episode state: the mission's in the core (a batch of one), the API's here
        self._core = MissionBatch(
            [self._source], cfg, n, max_cycles=self.max_cycles, formation=formation,
            spacing=self._spacing,
        )  # fmt: skip
        self._rng: np.random.Generator | None = None
        self._done = True
        self._closed = False
        self._recorder = TrajectoryRecorder()
        self._view = EnvView(cfg.render, title=str(self.metadata["name"]))
        self._last_summary: dict[str, Any] | None = None
        self._terms: dict[str, FloatArray] = {}

    # ---------------------------------------------------------------------------------------
    # the core's state of the one mission (views, not copies; the public properties copy)
    # ---------------------------------------------------------------------------------------

    @property
    def core(self) -> MissionBatch:
        """The simulation core of the env's one mission (:mod:`uav_env.core`)."""
        return self._core

    @property
    def _p(self) -> FloatArray:
        return self._core.p[0]

    @property
    def _v(self) -> FloatArray:
        return self._core.v[0]

    @property
    def _alive(self) -> BoolArray:
        return self._core.alive[0]

    @property
    def _offsets(self) -> FloatArray:
        return self._core.offsets[0]

    @property
    def _steps(self) -> int:
        return int(self._core.steps[0])

    @property
    def _mission(self) -> Mission | None:
        return self._core.missions[0]

    @property
    def _leader(self) -> VirtualLeader | None:
        return self._core.leaders[0]

    # ---------------------------------------------------------------------------------------
    # construction helpers
    # ---------------------------------------------------------------------------------------

    def _make_source(
        self,
        scenario: str | os.PathLike[str] | Scene,
        path: npt.ArrayLike | None,
        planner: Planner | None,
    ) -> MissionSource:
        seeds = parse_random_city(scenario) if isinstance(scenario, str) else None
        if (isinstance(scenario, str) and scenario == RANDOM_CITY) or (
            seeds is not None and seeds[0] != seeds[1]
        ):
            if path is not None:
                raise ValueError("path: an explicit path needs a fixed scene, not 'random_city'")
            if seeds is not None:  # random_city:A-B: the pool of cities A..B
                pool = {"pool_seed": seeds[0], "pool_size": seeds[1] - seeds[0] + 1}
                self.config = override(self.config, {"mission": pool}, where="scenario: ")
            return RandomCitySource(self.config, planner=planner)
        if seeds is not None:  # random_city:SEED: that one city
            scene = random_city_scene(seeds[0])
        elif isinstance(scenario, Scene):
            scene = validate_scene(scenario)
        elif isinstance(scenario, (str, os.PathLike)):
            from uav_env.scenario.io import get_scene

            scene = get_scene(scenario)
        else:
            raise ValueError(
                f"scenario: expected a scene name, a file path, a Scene or 'random_city', "
                f"got {type(scenario).__name__}"
            )
        return FixedSceneSource(scene, self.config, path=path, planner=planner)

    def _state_bounds(self, scene: Scene) -> tuple[FloatArray, FloatArray]:
        n = self.num_uavs
        m = self.config.env.lost_margin
        lo = np.asarray(scene.bounds_min, dtype=np.float64) - m
        hi = np.asarray(scene.bounds_max, dtype=np.float64) + m
        vmax = self.config.dynamics.v_max * 1.001
        low = np.concatenate([np.tile(lo, n), np.full(3 * n, -vmax), np.zeros(n),
                              lo, np.full(3, -vmax), lo])  # fmt: skip
        high = np.concatenate([np.tile(hi, n), np.full(3 * n, vmax), np.ones(n),
                               hi, np.full(3, vmax), hi])  # fmt: skip
        return low, high

    # ---------------------------------------------------------------------------------------
    # spaces
    # ---------------------------------------------------------------------------------------

    def observation_space(self, agent: str) -> spaces.Box:
        """The agent's observation space (the same object every call)."""
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        """The agent's action space (the same object every call)."""
        return self.action_spaces[agent]

    @property
    def state_space(self) -> spaces.Box:
        """Box of :meth:`state` (built on first use; its bounds follow the map box).

        For ``"random_city"`` all cities share the generator's map box, so the space is
        fixed for the life of the environment.
        """
        if self._state_space is None:
            scene = self._mission.scene if self._mission is not None else self._peek_scene()
            low, high = self._state_bounds(scene)
            self._state_box = (low, high)
            self._state_space = spaces.Box(
                low.astype(np.float32), high.astype(np.float32), dtype=np.float32
            )
        return self._state_space

    def _peek_scene(self) -> Scene:
        if isinstance(self._source, FixedSceneSource):
            return self._source.scene
        return self._source.sample(np.random.default_rng(0)).scene

    # ---------------------------------------------------------------------------------------
    # API
    # ---------------------------------------------------------------------------------------

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, ObsArray], dict[str, dict[str, Any]]]:
        """Start an episode.

        Args:
            seed: seeds the environment's generator (initial noise, city choice); ``None``
                continues the current generator (seeded from entropy on first use).
            options: ``{"positions": (N, 3) initial follower positions, m}`` (replaces the
                formation slots and ``init_noise``, e.g. for the paper's disturbed starts),
                ``{"city": k}`` (``random_city``: fly pool city ``k`` instead of a random
                one). Other keys are ignored with a warning.

        Returns:
            (observations, infos) for every agent.

        Raises:
            ValueError: a seed that is not a non-negative integer, a bad option value, or a
                start position outside the map or within ``safety.delta_safe`` of an
                obstacle, naming the UAV and the obstacle (nothing is changed then).
        """
        if seed is not None and (
            isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0
        ):
            raise ValueError(f"seed: expected a non-negative integer or None, got {seed!r}")
        positions, city = self._check_options(options)
        self._source.reopen()  # after close(), as Gymnasium envs do
        self._closed = False
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
        rng = self._rng
        core = self._core
        core.reset(0, rng, positions=positions, city=city)  # checked before any change
        mission, leader = core.mission(0), core.leader(0)
        self._done = False
        self._terms = {}
        self.agents = self.possible_agents[:]
        self._reset_task()
        sensed = core.sense(0)
        e_p, e_norm = (x[0] for x in core.errors())
        obs = self._observe(sensed, e_p, core.path_points(0, sensed.min_obstacle))
        infos = self._infos(e_norm, sensed, truncated=False, trapped=False)
        self._recorder.clear(
            mission.scene.goal, lost_box=np.stack([core.lost_lo[0], core.lost_hi[0]])
        )
        self._recorder.record(
            float(core.time[0]), self._p, self._v, e_p, leader.p, sensed.min_obstacle,
            self._alive.copy(),
        )  # fmt: skip
        if self.render_mode == "human":
            self.render()
        return dict(zip(self.agents, obs, strict=True)), dict(zip(self.agents, infos, strict=True))

    def _check_options(
        self, options: dict[str, Any] | None
    ) -> tuple[FloatArray | None, int | None]:
        """Validated ``(positions, city)`` of :meth:`reset`'s options."""
        if options is None:
            return None, None
        if not isinstance(options, dict):
            raise ValueError(f"options: expected a dict, got {type(options).__name__}")
        unknown = sorted(str(k) for k in options if k not in ("positions", "city"))
        if unknown:
            warnings.warn(
                f"reset(options): unknown keys {unknown} ignored (known: city, positions)",
                stacklevel=3,
            )
        positions = None
        if options.get("positions") is not None:
            positions = np.array(options["positions"], dtype=np.float64)
            if positions.shape != (self.num_uavs, 3):
                raise ValueError(
                    f"options['positions']: expected shape ({self.num_uavs}, 3), "
                    f"got {positions.shape}"
                )
            if not np.all(np.isfinite(positions)):
                bad = int(np.flatnonzero(~np.isfinite(positions).all(axis=1))[0])
                raise ValueError(f"options['positions'][{bad}]: not finite")
        city = options.get("city")
        if city is not None:
            if not isinstance(self._source, RandomCitySource):
                raise ValueError("options['city']: only for scenario='random_city'")
            size = self._source.config.mission.pool_size
            if isinstance(city, bool) or not isinstance(city, (int, np.integer)):
                raise ValueError(f"options['city']: expected an integer, got {city!r}")
            if not 0 <= city < size:
                raise ValueError(f"options['city']: {city} not in the pool 0..{size - 1}")
            city = int(city)
        return positions, city

    def _validate_actions(self, actions: dict[str, Any]) -> FloatArray:
        """(N, 3) accelerations, m/s², from the action dict (validated, clipped, saturated).

        Nothing is modified here, so a bad action leaves the environment untouched.
        """
        if not isinstance(actions, dict):
            raise ValueError(
                f"actions: expected a dict agent -> action, got {type(actions).__name__}"
            )
        index, alive = self._index, self._alive.tolist()
        rows: list[int] = []
        arrays: list[npt.NDArray[Any]] = []
        for agent, action in actions.items():
            i = index.get(agent)
            if i is None:
                raise KeyError(
                    f"actions: unknown agent {agent!r} (agents: {self.possible_agents[0]}.."
                    f"{self.possible_agents[-1]})"
                )
            if not alive[i]:
                continue  # finished agents' actions are ignored
            try:
                arr = action if isinstance(action, np.ndarray) else np.asarray(action)
            except ValueError:  # a ragged nested list
                raise ValueError(
                    f"actions[{agent!r}]: expected 3 numbers, got {action!r}"
                ) from None
            if arr.dtype.kind not in "fiu":
                raise ValueError(
                    f"actions[{agent!r}]: expected a real numeric array, got dtype {arr.dtype}"
                )
            if arr.shape != (3,):
                raise ValueError(f"actions[{agent!r}]: expected shape (3,), got {arr.shape}")
            rows.append(i)
            arrays.append(arr)
        if len(rows) != sum(alive):
            given = set(rows)
            missing = [a for a in self.agents if index[a] not in given]
            raise ValueError(f"actions: missing for live agents {missing}")
        if rows:
            stacked = np.array(arrays, dtype=np.float64)
            if not np.isfinite(stacked).all():
                k = int(np.argmin(np.isfinite(stacked).all(axis=1)))
                agent = self.possible_agents[rows[k]]
                raise ValueError(f"actions[{agent!r}]: not finite: {stacked[k].tolist()}")
        if rows == self._all_rows:  # every agent, in order: the stack is the action table
            a = stacked
        else:
            a = np.zeros((self.num_uavs, 3))
            if rows:
                a[rows] = stacked
        u_max = self.config.dynamics.u_max
        return saturate_norm(a.clip(-1.0, 1.0) * u_max, u_max, check=False)

    def step(
        self, actions: dict[str, Any]
    ) -> tuple[
        dict[str, ObsArray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """Advance every UAV, the leader and the dynamic obstacles by one step ``dt``.

        Args:
            actions: {agent: (3,) action in [-1, 1]} for every live agent; actions of
                finished agents are ignored.

        Raises:
            RuntimeError: called before :meth:`reset`, after the episode ended or after
                :meth:`close`.
            KeyError: an unknown agent id.
            ValueError: a missing action of a live agent, a NaN/inf, wrong-shape or
                non-numeric action (names the agent); nothing has changed then.
        """
        if self._mission is None:
            raise RuntimeError("step() called before reset()")
        if self._closed:
            raise RuntimeError("step() called after close(); call reset() to fly again")
        if self._done:
            raise RuntimeError("step() called after the episode ended; call reset()")
        # Validated once here; the pure modules below get checked arrays and run their
        # unchecked variants (same arithmetic, no per-call validation).
        u = self._validate_actions(actions)
        core = self._core
        alive = core.alive[0].copy()
        live_agents = self.agents
        every = len(live_agents) == self.num_uavs
        out = core.step(u[None])
        sensed = team_of(out.sensing, 0)
        e_p, e_norm = out.e_p[0], out.e_norm[0]
        obs = self._observe(sensed, e_p, out.path_points[0])
        progress = float(out.progress[0])
        success, trunc = bool(out.arrived[0]), bool(out.truncated[0])
        reward, dies = self._task_step(e_norm, progress, sensed, u, success)
        dies = dies & alive
        term = dies | success
        infos = self._infos(e_norm, sensed, truncated=trunc, trapped=bool(out.trapped[0]))

        # recorded as flying in the step they end in, so metrics see the collision itself
        self._recorder.record(
            float(core.time[0]), self._p, self._v, e_p, core.leader(0).p, sensed.min_obstacle,
            alive, bool(out.held[0]),
        )  # fmt: skip
        core.retire(dies[None])
        if success or trunc or not self._alive.any():
            self._done = True
            self._last_summary = self._summary()
        index = self._index
        # per-agent values of the live agents, in their order (rows 0..N-1 while all fly)
        obs_l: list[ObsArray] = list(obs)
        rew_l, term_l = reward.tolist(), term.tolist()
        if not every:
            rows = [index[a] for a in live_agents]
            obs_l = [obs_l[i] for i in rows]
            rew_l, term_l = [rew_l[i] for i in rows], [term_l[i] for i in rows]
            infos = [infos[i] for i in rows]
        obs_d = dict(zip(live_agents, obs_l, strict=True))
        rew_d = dict(zip(live_agents, rew_l, strict=True))
        term_d = dict(zip(live_agents, term_l, strict=True))
        trunc_d = {a: trunc and not t for a, t in zip(live_agents, term_l, strict=True)}
        info_d = dict(zip(live_agents, infos, strict=True))
        if trunc:
            for a in live_agents:
                info_d[a]["TimeLimit.truncated"] = trunc_d[a]
        self.agents = [a for a in live_agents if not (term_d[a] or trunc_d[a])]
        if self.render_mode == "human":
            self.render()
        return obs_d, rew_d, term_d, trunc_d, info_d

    def _task_step(
        self, e_norm: FloatArray, progress: float, sensed: Sensing, u: FloatArray, success: bool
    ) -> tuple[FloatArray, BoolArray]:
        """The task of this version: (N,) rewards and (N,) which UAVs' episodes end this step
        (besides success and truncation); sets :attr:`reward_terms`.

        Args:
            e_norm: (N,) formation error norms, m.
            progress: the leader's arc-length progress this step, m.
            sensed: the sensing of the new state.
            u: (N, 3) applied accelerations, m/s².
            success: the mission succeeded this step.
        """
        terms, reward, dies = task_v1(self.config, e_norm, progress, sensed, u, success)
        self._terms = terms
        return reward, dies

    def _reset_task(self) -> None:
        """Episode state of this version's task, at the start of an episode (none in v1)."""

    # ---------------------------------------------------------------------------------------
    # sensing and observations
    # ---------------------------------------------------------------------------------------

    def _observe(self, sensed: Sensing, e_p: FloatArray, path_points: FloatArray) -> ObsArray:
        """(N, size) observations of every UAV (rows of finished UAVs included)."""
        return observe_missions(
            self._core, [0], as_batch(sensed), e_p[None], path_points[None],
            self.layout, self.observation_scale,
        )[0]  # fmt: skip

    def path_points(self, clearance: FloatArray | None = None) -> FloatArray:
        """(N, 3) each UAV's nearest path point in line of sight on the stretch the formation
        is flying: from ``env.path_window`` behind the leader's nearest point to its local
        target, m (:meth:`~uav_env.guidance.leader.GlobalPath.reachable_from`).

        Args:
            clearance: optional (N,) sensed obstacle distances of the UAVs, m: segments
                shorter than them need no line-of-sight query.

        Raises:
            RuntimeError: before :meth:`reset`.
        """
        if self._mission is None:
            raise RuntimeError("path_points() called before reset()")
        return self._core.path_points(0, clearance)

    def _infos(
        self, e_norm: FloatArray, sensed: Sensing, *, truncated: bool, trapped: bool
    ) -> list[dict[str, Any]]:
        """Per-UAV info dicts, the same keys every step."""
        return [
            {
                "formation_error": e,
                "min_obstacle_distance": d,
                "min_neighbour_distance": nb,
                "collision": c,
                "lost": lost,
                "trapped": trapped,
                "TimeLimit.truncated": truncated,
            }
            for e, d, nb, c, lost in zip(
                e_norm.tolist(),
                sensed.min_obstacle.tolist(),
                sensed.min_neighbour.tolist(),
                sensed.collided.tolist(),
                sensed.lost.tolist(),
                strict=True,
            )
        ]

    # ---------------------------------------------------------------------------------------
    # recording and metrics
    # ---------------------------------------------------------------------------------------

    def trajectory(self, modes: npt.ArrayLike | None = None) -> Trajectory:
        """The current episode so far as a :class:`uav_env.task.metrics.Trajectory` (copies).

        Args:
            modes: optional (T, N) controller modes of the same T steps (a policy's
                diagnostics), for the mode-switch and recovery metrics.

        Raises:
            RuntimeError: before the first :meth:`reset`.
        """
        if self._mission is None:
            raise RuntimeError("trajectory() called before reset()")
        return self._recorder.trajectory(modes)

    def _summary(self) -> dict[str, Any]:
        """The metrics summary, NaN entries replaced by ``None`` (undefined; JSON-friendly,
        and equal to itself, so seeded runs compare equal)."""
        summary = formation_summary(self._recorder.trajectory(), **summary_kwargs(self.config))
        return {
            k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in summary.items()
        }

    @property
    def reward_terms(self) -> dict[str, FloatArray]:
        """The last step's reward terms, each (N,) over all followers (empty after reset)."""
        return {k: v.copy() for k, v in self._terms.items()}

    @property
    def episode_summary(self) -> dict[str, Any] | None:
        """The summary of the last finished episode (``None`` until the first one ends).

        It stays through :meth:`reset`: SuperSuit's vector envs and TorchRL's rollouts reset
        the env as soon as an episode ends.
        """
        return self._last_summary

    @property
    def mission(self) -> Mission:
        """The current mission (scene, world, global path).

        Raises:
            RuntimeError: before the first :meth:`reset`.
        """
        if self._mission is None:
            raise RuntimeError("mission is set by reset()")
        return self._mission

    @property
    def leader(self) -> VirtualLeader:
        """The virtual leader of the current episode.

        Raises:
            RuntimeError: before the first :meth:`reset`.
        """
        if self._leader is None:
            raise RuntimeError("leader is set by reset()")
        return self._leader

    @property
    def offsets(self) -> FloatArray:
        """(N, 3) formation offsets d_i relative to the leader, m (a copy)."""
        return self._offsets.copy()

    @property
    def positions(self) -> FloatArray:
        """(N, 3) follower positions, m (a copy)."""
        return self._p.copy()

    @property
    def velocities(self) -> FloatArray:
        """(N, 3) follower velocities, m/s (a copy)."""
        return self._v.copy()

    @property
    def alive(self) -> BoolArray:
        """(N,) which followers are still flying (a copy)."""
        return self._alive.copy()

    def state(self) -> ObsArray:
        """Global state (see ``state_space``): UAV p, v, alive; leader p, v; local target.

        Raises:
            RuntimeError: before :meth:`reset`.
        """
        if self._leader is None:
            raise RuntimeError("state() called before reset()")
        space = self.state_space
        assert self._state_box is not None
        leader = self._leader
        s = np.concatenate([
            self._p.ravel(), self._v.ravel(), self._alive.astype(np.float64),
            leader.p, leader.v, leader.local_target,
        ]).astype(np.float32)  # fmt: skip
        return np.clip(s, space.low, space.high)

    # ---------------------------------------------------------------------------------------
    # rendering
    # ---------------------------------------------------------------------------------------

    def _frame(self) -> npt.NDArray[np.uint8]:
        assert self._mission is not None and self._leader is not None
        leader = self._leader
        return self._view.frame(self._mission, self._p, self._alive, leader.p, leader.local_target)

    def render(self) -> npt.NDArray[np.uint8] | None:
        """Render the current state.

        Returns:
            ``rgb_array``: a (H, W, 3) uint8 image (top view above a side view);
            ``human``: ``None`` (the frame is shown in a window; without a display a
            warning is issued once and nothing is shown); ``None`` render mode: a warning
            and ``None``.

        Raises:
            RuntimeError: before :meth:`reset`.
        """
        if self.render_mode is None:
            warnings.warn(
                "render() called with render_mode=None; pass render_mode='rgb_array' or "
                "'human' to the constructor",
                stacklevel=2,
            )
            return None
        if self._mission is None:
            raise RuntimeError("render() called before reset()")
        if self.render_mode == "rgb_array":
            return self._frame()
        self._view.show(self._frame(), float(self.metadata["render_fps"]))
        return None

    def close(self) -> None:
        """Close the window and disconnect every PyBullet client (idempotent; :meth:`reset`
        opens them again)."""
        self._closed = True
        self._view.close()
        self._source.close()


# --------------------------------------------------------------------------------------------
# Factories (re-exported by uav_env.urban_formation_v1, PettingZoo's pistonball_v6 pattern)
# --------------------------------------------------------------------------------------------

raw_env = UAVFormationEnv
"""The raw (unwrapped) environment class; it is natively parallel."""


def parallel_env(**kwargs: Any) -> UAVFormationEnv:
    """The parallel environment; keyword arguments as :class:`UAVFormationEnv`."""
    return UAVFormationEnv(**kwargs)


def env(**kwargs: Any) -> AECEnv[str, ObsArray, ObsArray | None]:
    """The AEC version: ``parallel_to_aec`` (order-enforcing) of :func:`parallel_env`."""
    return parallel_to_aec(UAVFormationEnv(**kwargs))


__all__ = ["AGENT_PREFIX", "UAVFormationEnv", "env", "parallel_env", "raw_env"]
