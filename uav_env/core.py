"""The simulation core: B missions of N follower UAVs each, stepped together.

One step of every mission, in this order (docs/model.md §7.1)::

    integrate the UAVs (eq. 3)  →  move the dynamic obstacles  →  sense (obstacles,
    neighbours, collisions, the map edge)  →  move the virtual leader  →  each UAV's nearest
    reachable path point  →  formation errors, the leader's progress, the mission's end

:class:`MissionBatch` holds the state of the B missions as arrays — positions and velocities
(B, N, 3), alive flags (B, N), offsets (B, N, 3) — and, per mission, its
:class:`~uav_env.guidance.mission.Mission` (scene, collision world, global path) and its
:class:`~uav_env.guidance.leader.VirtualLeader`. It knows no reward, no observation layout
and no PettingZoo: :class:`uav_env.env.UAVFormationEnv` is a shell over a batch of one,
:class:`uav_env.vector.FormationVectorEnv` over a batch of B; what a step *means* (rewards,
which UAVs' episodes end) is theirs, and they tell the core with :meth:`MissionBatch.retire`.

The UAV dynamics and the formation errors run on the whole (B, N, 3) arrays at once; the
collision queries, the leader and the path points run mission by mission (each mission has
its own world, path and leader). Missions may share a collision world (one scene flown B
times): each mission keeps its own clock and the world is set to it before it is queried.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from uav_env.config import Config
from uav_env.control.formation import formation_offsets, initial_positions
from uav_env.guidance.leader import GlobalPath, LeaderBatch, VirtualLeader, stack_rows
from uav_env.guidance.mission import Mission, MissionSource, RandomCitySource
from uav_env.guidance.passage import (
    column_offsets,
    column_ranks,
    column_reach,
    fold_target,
    folded_offsets,
    misfit_arcs,
    step_fold,
    stop_arc,
)
from uav_env.guidance.start import check_start, place_formation
from uav_env.sim.dynamics import integrate
from uav_env.sim.sensing import Sensing, lidar_directions, ray_lidar, sense_hits, team_of
from uav_env.sim.world import World
from uav_env.task.outcome import (
    NEVER_HELD,
    arrived,
    flying_mean,
    slot_distances,
    trap_steps,
    trapped,
)

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: the planned paths a :class:`MissionBatch` keeps as :class:`GlobalPath` (the most recent)
PATHS_SHARED = 64


class _MissionClock:
    """Mission ``b``'s world for segment queries, set to the mission's clock only when one is
    asked (a shared world may be at another mission's time)."""

    def __init__(self, batch: MissionBatch, b: int) -> None:
        self.batch, self.b = batch, b

    def segments_free(self, a: npt.ArrayLike, b: npt.ArrayLike, margin: float) -> BoolArray:
        return self.batch._world_at(self.b).world.segments_free(a, b, margin)


class CoreStep(NamedTuple):
    """What one :meth:`MissionBatch.step` found, for the missions it stepped.

    Attributes:
        rows: the stepped missions' indices, in the order of ``sensing``.
        sensing: the :class:`~uav_env.sim.sensing.Sensing` of the stepped missions at their
            new state (the UAVs' new positions, the leader's position before it moved), with
            a leading axis over ``rows``.
        path_points: (B, N, 3) each UAV's nearest reachable path point, m (rows of missions
            not stepped are stale).
        e_p: (B, N, 3) formation position errors p − (p_0 + d), m, after the leader moved.
        e_norm: (B, N) their norms, m.
        progress: (B,) the leader's arc-length progress this step, m.
        arrived: (B,) the mission arrived this step: the leader and every flying UAV's
            slot within ``eps_goal`` of the goal (:func:`uav_env.task.outcome.arrived`);
            the mission ends.
        trapped: (B,) the mission was found trapped this step
            (:func:`uav_env.task.outcome.trapped`: neither the leader nor the UAVs made
            ``metrics.trap_progress`` over ``metrics.trap_window``).
        truncated: (B,) the mission ends without arriving: its step limit, or trapped when
            ``env.end_trapped``.
        held: (B,) the leader sensed a moving obstacle this step (it waits for it; such
            steps do not count toward trapped).
    """

    rows: list[int]
    sensing: Sensing
    path_points: FloatArray
    e_p: FloatArray
    e_norm: FloatArray
    progress: FloatArray
    arrived: BoolArray
    trapped: BoolArray
    truncated: BoolArray
    held: BoolArray


class MissionBatch:
    """The state of B missions of N UAVs and the one step that advances them (module doc).

    Args:
        sources: B mission sources, one per mission (the same object may serve several:
            they then share its worlds, each on its own clock).
        config: the configuration tree (dynamics, safety, leader, planner tolerance,
            metrics, env sensing).
        num_uavs: N ≥ 1.
        max_cycles: steps of a mission before it is truncated.
        formation: the formation shape, or ``None`` for the scene's own when its N matches.
        spacing: slot spacing of generated formations, m.
    """

    def __init__(
        self,
        sources: Sequence[MissionSource],
        config: Config,
        num_uavs: int,
        *,
        max_cycles: int,
        formation: str | None = None,
        spacing: float = 2.0,
    ) -> None:
        b, n = len(sources), num_uavs
        if b < 1:
            raise ValueError("sources: at least one mission source is needed")
        self.sources = list(sources)
        self.config = config
        self.num_missions = b
        self.num_uavs = n
        self.max_cycles = max_cycles
        self.shape = formation
        self.spacing = spacing
        ecfg = config.env
        self.lidar_rays = (
            lidar_directions(ecfg.n_lidar) * ecfg.lidar_range if ecfg.n_lidar > 0 else None
        )
        self.k_sensed = max(ecfg.k_obstacles, ecfg.k_ranges, 1)
        self.off_diagonal = ~np.eye(n, dtype=bool)
        #: (B, N, 3) positions, m; velocities, m/s; offsets d_i from the leader, m
        self.p = np.zeros((b, n, 3))
        self.v = np.zeros((b, n, 3))
        self.offsets = np.zeros((b, n, 3))
        #: (B, N, 3) the nominal offsets and (B,) the column fold β of ``passage``
        #: (docs/model.md §4.6; the offsets are the nominal ones while β = 0)
        self.nominal = np.zeros((b, n, 3))
        self.fold = np.zeros(b)
        self._misfits: list[FloatArray] = [np.zeros(0)] * b
        self._ranks: list[npt.NDArray[np.int64]] = [np.zeros(n, dtype=np.int64)] * b
        self._reach = np.zeros(b)
        self._stop = np.full(b, math.inf)
        # the misfit and stop arcs of each (planned path, nominal offsets), the last
        # PATHS_SHARED
        self._fits: OrderedDict[tuple[str, bytes], tuple[FloatArray, float]] = OrderedDict()
        #: (B, N) which UAVs still fly
        self.alive = np.zeros((b, n), dtype=bool)
        #: (B,) per mission: steps flown, the mission clock (s), the leader's arc position
        #: at the last step (m); (B, 3) each: the lost box lo, hi (m)
        self.steps = np.zeros(b, dtype=np.int64)
        self.time = np.zeros(b)
        self.arc = np.zeros(b)
        #: K, the steps of the trap window; (B, K) the flying UAVs' mean slot distance (m)
        #: and (B, K, 3) the leader's position (m) of the last K steps, step k at k mod K
        self.trap_steps = trap_steps(config.metrics.trap_window, config.dynamics.dt)
        self.trap_slots = np.zeros((b, self.trap_steps))
        self.trap_leader = np.zeros((b, self.trap_steps, 3))
        #: (B,) the step at which each leader last sensed a moving obstacle
        self.held_at = np.full(b, -NEVER_HELD, dtype=np.int64)
        self.lost_lo = np.zeros((b, 3))
        self.lost_hi = np.zeros((b, 3))
        self.missions: list[Mission | None] = [None] * b
        #: the B virtual leaders' state as arrays, and each mission's view of its row
        self.lead = LeaderBatch(b, config.leader, config.dynamics, config.controller.rho_min)
        self.leaders: list[VirtualLeader | None] = [None] * b
        self._keys: list[str | None] = [None] * b
        # the missions grouped by world and by path (MissionBatch.groups), until a reset
        self._groups: dict[str, list[list[int]]] = {}
        # one GlobalPath per planned path, shared by the missions flying it (their leaders
        # then step as one array computation); the last PATHS_SHARED paths are kept
        self._paths: OrderedDict[str, GlobalPath] = OrderedDict()

    # ---------------------------------------------------------------------------- reset

    def reset(
        self,
        b: int,
        rng: np.random.Generator,
        *,
        positions: FloatArray | None = None,
        city: int | None = None,
    ) -> None:
        """Start mission ``b``: draw its mission from its source, place the formation, put
        the leader at the lead position.

        Args:
            b: the mission's index.
            rng: the generator of the mission draw and the initial noise ``env.init_noise``.
            positions: (N, 3) checked finite start positions, m, or ``None`` for the slots.
            city: a random-city pool index to fly instead of a random draw.

        Raises:
            ValueError: a start position outside the map or within ``safety.delta_safe`` of
                an obstacle (names the UAV and the obstacle), or no free arrangement; the
                batch's state is unchanged then.
        """
        source = self.sources[b]
        self._groups.clear()
        if city is not None:
            assert isinstance(source, RandomCitySource)
            mission = source.pool_mission(city)
        else:
            mission = source.sample(rng)
        mission.world.reset(0.0)
        p0, offsets = self._formation_for(mission, positions)  # checked before any change
        cfg = self.config
        m = cfg.env.lost_margin
        scene = mission.scene
        self.lost_lo[b] = np.asarray(scene.bounds_min, dtype=np.float64) - m
        self.lost_hi[b] = np.asarray(scene.bounds_max, dtype=np.float64) + m
        if positions is None and cfg.env.init_noise > 0:
            p0 = p0 + rng.normal(0.0, cfg.env.init_noise, size=p0.shape)
        self.missions[b] = mission
        self.offsets[b] = offsets
        self.nominal[b] = offsets
        self.fold[b] = 0.0
        self.p[b] = p0
        self.v[b] = 0.0
        self.alive[b] = True
        leader = self.leaders[b]
        path = leader.path if leader is not None and self._keys[b] == mission.key else None
        if path is None:
            path = self._path(mission)
            self._keys[b] = mission.key
        goal = np.asarray(scene.goal, dtype=np.float64)
        self.leaders[b] = leader = VirtualLeader.row_of(self.lead, b, path, goal)
        leader.reset(np.asarray(scene.formation.positions[0], dtype=np.float64))
        if cfg.passage.enabled:
            self._fit(b, mission, path, offsets)
        self.arc[b] = self.lead.s[b]
        self.steps[b] = 0
        self.time[b] = 0.0
        e_p = self.p[b] - (self.lead.p[b] + self.offsets[b])
        slots = slot_distances(e_p, self.lead.p[b], self.lead.goal[b])
        self.trap_slots[b, 0] = flying_mean(slots, self.alive[b])
        self.trap_leader[b, 0] = self.lead.p[b]
        self.held_at[b] = -NEVER_HELD

    def _fit(self, b: int, mission: Mission, path: GlobalPath, offsets: FloatArray) -> None:
        """Mission ``b``'s misfit arcs, stop arc, column ranks and reach (``passage``), its
        world at t = 0."""
        pcfg = self.config.passage
        key = (mission.key, offsets.tobytes())
        fit = self._fits.get(key)
        if fit is None:
            world, delta = mission.world, self.config.safety.delta_safe
            fit = (
                misfit_arcs(path, offsets, world, delta, pcfg),
                stop_arc(path, world, delta, pcfg),
            )
            self._fits[key] = fit
            if len(self._fits) > PATHS_SHARED:
                self._fits.popitem(last=False)
        else:
            self._fits.move_to_end(key)
        self._misfits[b], self._stop[b] = fit
        self._ranks[b] = column_ranks(offsets)
        self._reach[b] = column_reach(offsets, pcfg.spacing)

    def _refold(self, stepped: list[int]) -> None:
        """Step the column fold β of the missions ``stepped`` and set their offsets
        (docs/model.md §4.6), the leaders having moved."""
        pcfg = self.config.passage
        dt = self.config.dynamics.dt
        lead = self.lead
        for b in stepped:
            s = float(lead.s[b])
            target = fold_target(self._misfits[b], s, float(self._reach[b]), pcfg.ahead)
            was = float(self.fold[b])
            beta = step_fold(was, target, pcfg.rate, dt)
            self.fold[b] = beta
            if beta > 0.0:
                path = lead.paths[b]
                assert path is not None
                column = column_offsets(path, s, lead.p[b], self._ranks[b], pcfg.spacing)
                self.offsets[b] = folded_offsets(self.nominal[b], column, beta)
            elif was > 0.0:
                self.offsets[b] = self.nominal[b]

    def _path(self, mission: Mission) -> GlobalPath:
        """The shared :class:`GlobalPath` of the mission's planned path."""
        path = self._paths.get(mission.key)
        if path is None:
            path = GlobalPath(mission.path)
            self._paths[mission.key] = path
            if len(self._paths) > PATHS_SHARED:
                self._paths.popitem(last=False)
        else:
            self._paths.move_to_end(mission.key)
        return path

    def _formation_for(
        self, mission: Mission, positions: FloatArray | None
    ) -> tuple[FloatArray, FloatArray]:
        """(initial positions, offsets), each (N, 3), for the mission and N.

        The scene's own positions (when its formation has N UAVs and no shape is asked
        for) and given ``positions`` are used as they are, and must be free. Generated slots
        (``formation_offsets(N, shape, spacing)`` around the lead position) that are not are
        re-placed by the rule of :func:`~uav_env.guidance.start.place_formation`.
        """
        scene = mission.scene
        f = scene.formation
        delta_safe = self.config.safety.delta_safe
        own = self.shape is None and f.num_uavs == self.num_uavs
        if own:
            offsets = np.asarray(f.offsets, dtype=np.float64)
            p0 = np.asarray(f.positions, dtype=np.float64)
        else:
            offsets = formation_offsets(self.num_uavs, self.shape or "v", self.spacing)
            p0 = initial_positions(np.asarray(f.positions[0], dtype=np.float64), offsets)
        if positions is not None:
            check_start(mission.world, positions, delta_safe, "options['positions']")
            return positions, offsets
        if own:
            check_start(mission.world, p0, delta_safe, f"scene {scene.name!r}: formation.positions")
            return p0, offsets
        return place_formation(
            mission.world, np.asarray(f.positions[0], dtype=np.float64), offsets,
            np.asarray(mission.path, dtype=np.float64), delta_safe,
        )  # fmt: skip

    # ----------------------------------------------------------------------- queries

    def mission(self, b: int) -> Mission:
        """Mission ``b`` (after its first :meth:`reset`)."""
        mission = self.missions[b]
        assert mission is not None, "mission queried before reset()"
        return mission

    def leader(self, b: int) -> VirtualLeader:
        """Mission ``b``'s virtual leader (after its first :meth:`reset`)."""
        leader = self.leaders[b]
        assert leader is not None, "leader queried before reset()"
        return leader

    def _world_at(self, b: int) -> Mission:
        """Mission ``b`` with its world at the mission's clock (a shared world may be at
        another mission's)."""
        mission = self.mission(b)
        world = mission.world
        t = float(self.time[b])
        if world.time != t:
            world.set_time(t)
        return mission

    def sense(self, b: int) -> Sensing:
        """The sensing of mission ``b`` at its current state."""
        return team_of(self._sense([b]), 0)

    def _sense(self, rows: list[int]) -> Sensing:
        """The :class:`Sensing` of the missions ``rows`` at their current state, with a
        leading axis over ``rows``: obstacles near the UAVs and the leader (``env.sensing``:
        PyBullet mission by mission, or analytic for all missions on one scene at once),
        lidar, then the arithmetic of every mission at once."""
        safety = self.config.safety
        n = self.num_uavs
        points = np.concatenate([self.p[rows], self.lead.p[rows][:, None, :]], axis=1)
        if self.config.env.sensing == "analytic":
            distance, point, velocity = self._analytic_hits(rows, points, self.k_sensed)
        else:
            hits = [
                self._world_at(b).world.nearby_obstacles(points[j], safety.r_u, self.k_sensed)
                for j, b in enumerate(rows)
            ]
            distance = stack_rows([h.distance for h in hits])
            point = stack_rows([h.point for h in hits])
            velocity = stack_rows([h.velocity for h in hits])
        lidar = None
        if self.lidar_rays is not None:
            lidar = stack_rows(
                [ray_lidar(self._world_at(b).world, points[j, :n], self.lidar_rays)
                 for j, b in enumerate(rows)]
            )  # fmt: skip
        return sense_hits(
            distance, point, velocity, self.p[rows], self.alive[rows], r_u=safety.r_u,
            delta_safe=safety.delta_safe, r_s=safety.r_s,
            lost_lo=self.lost_lo[rows], lost_hi=self.lost_hi[rows],
            off_diagonal=self.off_diagonal, lidar=lidar,
        )  # fmt: skip

    def _analytic_clearance(self, rows: list[int], points: FloatArray, radius: float) -> FloatArray:
        """(S, M) distances of ``points`` (S, M, 3) of the missions ``rows`` to the nearest
        obstacle, capped at ``radius``: one analytic query per world, at each one's clock."""
        out = np.empty(points.shape[:2])
        for js, world, times in self._worlds_of(rows):
            out[js] = world.clearance_at(points[js], times, radius)
        return out

    def _analytic_hits(
        self, rows: list[int], points: FloatArray, k: int
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(S, M, k) distances, (S, M, k, 3) points and velocities of the ``k`` obstacles
        within ``safety.r_u`` nearest to ``points`` (S, M, 3) of the missions ``rows``: one
        analytic query per world, for every mission flying it, each at its own clock."""
        r_u = self.config.safety.r_u
        s, m = points.shape[:2]
        distance = np.empty((s, m, k))
        point = np.empty((s, m, k, 3))
        velocity = np.empty((s, m, k, 3))
        for js, world, times in self._worlds_of(rows):
            hits = world.nearby_obstacles_at(points[js], times, r_u, k)
            distance[js], point[js], velocity[js] = hits.distance, hits.point, hits.velocity
        return distance, point, velocity

    def groups(self, rows: Sequence[int], by: str) -> list[list[int]]:
        """The positions in ``rows`` (sorted mission indices) of the missions that fly one
        collision world (``by="world"``) or one global path (``by="path"``), in order: what
        one array computation can serve. Kept for the whole batch until the next reset."""
        full = len(rows) == self.num_missions
        cached = self._groups.get(by) if full else None
        if cached is not None:
            return cached
        found: dict[int, list[int]] = {}
        for j, b in enumerate(rows):
            key = self.mission(b).world if by == "world" else self.lead.paths[b]
            found.setdefault(id(key), []).append(j)
        out = list(found.values())
        if full:
            self._groups[by] = out
        return out

    def _worlds_of(self, rows: list[int]) -> list[tuple[list[int], World, FloatArray]]:
        """For each world the missions ``rows`` fly: their positions in ``rows``, the world
        and their (G,) clocks."""
        out = []
        for js in self.groups(rows, "world"):
            missions = [rows[j] for j in js]
            out.append((js, self.mission(missions[0]).world, self.time[missions]))
        return out

    def path_points(self, b: int, clearance: FloatArray | None = None) -> FloatArray:
        """(N, 3) each UAV's nearest path point in line of sight on the stretch the formation
        of mission ``b`` flies: from ``env.path_window`` behind the leader's nearest point to
        its local target, m (:meth:`~uav_env.guidance.leader.GlobalPath.reachable_from`).

        Args:
            b: the mission.
            clearance: optional (N,) sensed obstacle distances, m: segments shorter than
                them need no line-of-sight query.
        """
        c = np.zeros(self.num_uavs) if clearance is None else clearance
        return self._step_path_points([b], c[None])[b]

    def errors(self) -> tuple[FloatArray, FloatArray]:
        """(B, N, 3) formation errors e_p = p − (p_0 + d), m, and their (B, N) norms."""
        e_p = self.p - (self.lead.p[:, None, :] + self.offsets)
        return e_p, np.sqrt(np.einsum("bij,bij->bi", e_p, e_p))

    # ----------------------------------------------------------------------------- step

    def step(self, u: FloatArray, rows: Sequence[int] | None = None) -> CoreStep:
        """Advance the missions ``rows`` (default: all) by one control step ``dynamics.dt``.

        Args:
            u: (B, N, 3) finite accelerations already saturated to ``u_max``, m/s² (rows of
                finished UAVs and of missions not stepped are ignored).
            rows: the missions to step, each reset and not finished.

        Returns:
            The :class:`CoreStep` of the stepped missions.
        """
        cfg = self.config
        dyn = cfg.dynamics
        stepped = list(range(self.num_missions)) if rows is None else list(rows)
        every = len(stepped) == self.num_missions
        # the stepped missions' rows: a slice (views) when every mission steps
        ix: slice | list[int] = slice(None) if every else stepped
        alive = self.alive
        all_fly = bool(alive.all())
        p_new, v_new = integrate(self.p, self.v, u, dyn, check=False)
        if every and all_fly:
            self.p, self.v = p_new, v_new
        else:  # finished UAVs (and missions not stepped) stay where they are, at rest
            moves = np.zeros_like(alive)
            moves[ix] = alive[ix]
            self.p = np.where(moves[..., None], p_new, self.p)
            self.v = np.where(moves[..., None], v_new, np.where(alive[..., None], self.v, 0.0))
        n = self.num_uavs
        self.time[ix] += dyn.dt  # as World.step: set_time(time + dt)
        self.steps[ix] += 1
        # what the UAVs sense at their new positions, the leaders at their current ones
        sensed = self._sense(stepped)
        # then move the leaders, all at once, on what each sensed
        lead_points = sensed.points[:, n]
        lead_vel = sensed.velocity[:, n]
        lead_mask = sensed.mask[:, n]
        moving = lead_vel.any(axis=2)  # (S, K)
        held = np.zeros(self.num_missions, dtype=bool)
        held[ix] = (lead_mask & moving).any(axis=1)
        self.held_at[ix] = np.where(held[ix], self.steps[ix], self.held_at[ix])
        if not cfg.leader.repel_static:  # only moving obstacles repel the leader
            lead_mask &= moving
        self.lead.step(
            stepped, self.p[ix], self.offsets[ix], alive[ix], lead_points, lead_vel, lead_mask,
            dyn.dt, groups=self.groups(stepped, "path"),
        )  # fmt: skip
        if cfg.passage.enabled:
            self._refold(stepped)
        path_points = self._step_path_points(stepped, sensed.min_obstacle)
        progress = np.zeros(self.num_missions)
        progress[ix] = self.lead.s[ix] - self.arc[ix]
        self.arc[ix] = self.lead.s[ix]
        e_p, e_norm = self.errors()
        arrived, trapped = self._outcome(ix, e_p[ix], alive[ix])
        truncated = np.zeros(self.num_missions, dtype=bool)
        truncated[ix] = self.steps[ix] >= self.max_cycles
        if cfg.env.end_trapped:
            truncated |= trapped
        return CoreStep(
            stepped, sensed, path_points, e_p, e_norm, progress, arrived, trapped, truncated,
            held,
        )  # fmt: skip

    def _outcome(
        self, ix: slice | list[int], e_p: FloatArray, flying: BoolArray
    ) -> tuple[BoolArray, BoolArray]:
        """(B,) which of the missions ``ix`` arrived and which were found trapped at this
        step (:mod:`uav_env.task.outcome`, on the stepped rows' (M, N, 3) errors ``e_p`` and
        (M, N) ``flying`` flags); records the step in the trap window."""
        lead_p = self.lead.p[ix]
        slots = slot_distances(e_p, lead_p, self.lead.goal[ix])
        here = arrived(self.lead.goal_distances(ix), slots, flying, self.config.planner.eps_goal)
        mean_slot = flying_mean(slots, flying)
        k = self.steps[ix]
        rows = np.arange(self.num_missions)[ix]
        col = k % self.trap_steps  # step k − K's entry, now step k's
        then_slots, then_lead = self.trap_slots[rows, col], self.trap_leader[rows, col]
        progress = self.config.metrics.trap_progress
        stuck = (k >= self.trap_steps) & ~here & (k - self.held_at[ix] >= self.trap_steps)
        stuck &= trapped(then_slots, mean_slot, then_lead, lead_p, progress)
        self.trap_slots[rows, col] = mean_slot
        self.trap_leader[rows, col] = lead_p
        out_arrived = np.zeros(self.num_missions, dtype=bool)
        out_trapped = np.zeros(self.num_missions, dtype=bool)
        out_arrived[ix], out_trapped[ix] = here, stuck
        return out_arrived, out_trapped

    def _step_path_points(self, stepped: list[int], clearances: FloatArray) -> FloatArray:
        """(B, N, 3) :meth:`path_points` of the missions ``stepped`` (with their (S, N)
        sensed clearances), the projections of missions on one path computed at once.

        A segment from a UAV to its nearest path point needs no line-of-sight query when it
        is shorter than the UAV's clearance (it lies in an obstacle-free ball). With
        ``env.sensing = "analytic"`` the path point's own clearance is added (the two
        obstacle-free balls about the segment's ends then cover it), found by one analytic
        query for all missions.
        """
        n = self.num_uavs
        out = np.zeros((self.num_missions, n, 3))
        behind, ahead = self.config.env.path_window, self.config.leader.ds_max
        near = np.empty((len(stepped), n, 3))
        arcs = np.empty((len(stepped), n))
        lo = np.empty(len(stepped))
        hi = np.empty(len(stepped))
        for js in self.groups(stepped, "path"):
            path = self.leader(stepped[js[0]]).path
            s0 = self.lead.s[[stepped[j] for j in js]]
            lo[js], hi[js] = s0 - behind, s0 + ahead
            q = self.p[[stepped[j] for j in js]]  # (G, N, 3), one window per mission
            _, near[js], arcs[js] = path.project_windows(q, lo[js], hi[js])
        q = self.p[stepped]
        d = near - q
        reach = clearances
        if self.config.env.sensing == "analytic":
            r_u = self.config.safety.r_u
            reach = clearances + self._analytic_clearance(stepped, near, r_u)
        seen = np.sqrt(np.add.reduce(d * d, axis=2)) < reach  # (S, N)
        if self.config.passage.enabled:
            self._carrots(stepped, near, arcs, seen)
        free = seen.all(axis=1)
        out[np.asarray(stepped)[free]] = near[free]  # every segment in an obstacle-free ball
        for j in np.flatnonzero(~free).tolist():
            b = stepped[j]
            out[b] = self.leader(b).path.reachable_from(
                q[j], near[j], (float(lo[j]), float(hi[j])), _MissionClock(self, b),
                clearance=reach[j],
            )  # fmt: skip
        return out

    def _carrots(
        self, stepped: list[int], near: FloatArray, arcs: FloatArray, seen: BoolArray
    ) -> None:
        """In a folded formation (β > 0), each UAV's path point moves along the path from
        its nearest point (arc ``arcs``) toward its column slot, at most ``passage.spacing``
        (docs/model.md §4.6), where the nearest point is in the UAV's obstacle-free ball
        (``seen``); ``near`` is changed in place."""
        spacing = self.config.passage.spacing
        for j, b in enumerate(stepped):
            if self.fold[b] <= 0.0:
                continue
            path = self.lead.paths[b]
            assert path is not None
            stop = float(self._stop[b])
            slot = min(float(self.lead.s[b]), stop) - self._ranks[b] * spacing
            carrot = np.minimum(np.minimum(arcs[j] + spacing, np.maximum(slot, arcs[j])), stop)
            near[j] = np.where(seen[j][:, None], path.points_at(carrot), near[j])

    def retire(self, dies: BoolArray) -> None:
        """End the episodes of the UAVs ``dies`` ((B, N) bool): they stop flying."""
        self.alive &= ~dies

    def widened(self, num_missions: int) -> MissionBatch:
        """A new batch of ``num_missions`` missions like this one (its configuration, N,
        step limit and formation), all drawing from this batch's first mission source."""
        return MissionBatch(
            [self.sources[0]] * num_missions, self.config, self.num_uavs,
            max_cycles=self.max_cycles, formation=self.shape, spacing=self.spacing,
        )  # fmt: skip


__all__ = ["CoreStep", "MissionBatch"]
