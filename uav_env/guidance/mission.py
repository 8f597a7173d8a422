"""Mission layer of ``urban_formation_v1``: which scene, and the global path through it.

At every reset the environment asks a :class:`MissionSource` for a :class:`Mission` — a scene,
its collision :class:`~uav_env.sim.world.World` and the global path from the scene's start to its
goal. Planning is the expensive part, so paths are cached per (scene, planner, planner
settings, budget, seed, and the code and libraries that plan): in memory for the whole process
(every environment instance shares it) and on disk as ``.npy`` files, so that every process —
spawned evaluation workers, the next training run — plans each path once. The folder is
``mission.cache_dir``: by default ``"auto"``, :func:`default_cache_dir`
(``$UAV_FORMATION_CACHE/paths``, else ``$XDG_CACHE_HOME/uav-formation/paths``, else
``~/.cache/uav-formation/paths``); ``""`` keeps the paths in memory only. Every hit, from
memory or disk, is re-checked against the world before it is used, and a folder that cannot
be written is warned about once and the paths stay in memory. The folder may be deleted at
any time.

Two sources exist:

* :class:`FixedSceneSource` — one scene (a shipped name, a file or a :class:`Scene`); the path
  is planned once (or injected with ``path=``) and reused by every reset.
* :class:`RandomCitySource` — procedurally generated cities
  (:func:`uav_env.scenario.random_city.random_city`). With ``pool_size > 0`` a pool of cities
  is generated and planned lazily, once per city, and each reset picks one at random; with
  ``pool_size == 0`` every reset generates (and plans) a brand-new city.

The planner is configurable by name (any entry of :data:`uav_env.planning.PLANNERS`) or by
passing a :class:`~uav_env.planning.Planner` instance.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import importlib
import importlib.metadata
import os
import warnings
import weakref
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO, Protocol

import numpy as np
import numpy.typing as npt

from uav_env import __version__
from uav_env.config import Config, PlannerConfig, PlannerOptions
from uav_env.planning import Budget, Planner, PlanningProblem, make_planner
from uav_env.scenario.reachability import reachability
from uav_env.scenario.scene import Mesh as MeshObstacle

if TYPE_CHECKING:
    from uav_env.scenario.scene import Scene
    from uav_env.sim.world import World

FloatArray = npt.NDArray[np.float64]

RANDOM_CITY = "random_city"
#: paths the process's in-memory path cache keeps (the least recently used are forgotten)
MEMORY_PATHS_KEPT = 1024
#: planned paths a fixed-scene source keeps (one per planner seed: with plan_seed = -1 every
#: reset plans with a new one)
PATHS_KEPT = 64
#: random cities kept per process by :func:`random_city_scene`
CITY_SCENES_KEPT = 256


@dataclass(frozen=True)
class Mission:
    """What one episode flies.

    Attributes:
        scene: the scene.
        world: its collision world (owned by the source; reset by the environment).
        path: (K, 3) global path from ``scene.start`` to ``scene.goal``, m, world frame.
        key: identifier of the (scene, planner, seed) the path was planned for.
    """

    scene: Scene
    world: World
    path: FloatArray
    key: str


# --------------------------------------------------------------------------------------------
# Path cache
# --------------------------------------------------------------------------------------------


def scene_key(scene: Scene) -> str:
    """A stable hex digest of the scene's content: its fields (the ``source`` file aside) and
    the bytes of every mesh file it names, so an edited mesh is another scene."""
    h = hashlib.sha256(repr(dataclasses.replace(scene, source=None)).encode("utf-8"))
    for s in scene.static:
        if isinstance(s, MeshObstacle):
            try:
                h.update(Path(s.path).read_bytes())
            except OSError as exc:
                raise ValueError(
                    f"scene {scene.name!r}: mesh {s.path}: cannot read ({exc})"
                ) from exc
    return h.hexdigest()[:32]


#: the package files whose code decides a global path: the planners, the collision world
#: they query and this module
_PLANNING_CODE = ("planning/*.py", "sim/world.py", "sim/geometry.py", "sim/native.py",
                  "guidance/mission.py")  # fmt: skip
#: the libraries whose versions decide a global path (the OMPL planners': ``ompl``)
_PLANNING_LIBRARIES = ("numpy", "scipy", "pybullet", "ompl")


def code_digest(root: Path, patterns: Sequence[str], libraries: Sequence[str]) -> str:
    """A digest of the files under ``root`` that match ``patterns`` (their relative paths and
    bytes, in sorted order) and of the installed versions of ``libraries`` ("absent" for a
    missing one)."""
    h = hashlib.sha256(__version__.encode("utf-8"))
    for pattern in patterns:
        for file in sorted(root.glob(pattern)):
            h.update(file.relative_to(root).as_posix().encode("utf-8"))
            h.update(file.read_bytes())
    for name in libraries:
        try:
            version = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            version = "absent"
        h.update(f"|{name}={version}".encode())
    return h.hexdigest()[:16]


@functools.cache
def planning_code_digest() -> str:
    """:func:`code_digest` of the code that plans — the package's planning files
    (:data:`_PLANNING_CODE`) and the libraries they use — so that a path cached on disk by
    other code (an edited planner, another numpy) is never reused. Once per process."""
    root = Path(__file__).resolve().parents[1]
    return code_digest(root, _PLANNING_CODE, _PLANNING_LIBRARIES)


def plan_key(
    scene: Scene,
    planner: str,
    config: PlannerConfig,
    options: PlannerOptions,
    budget: Budget,
    seed: int,
) -> str:
    """Cache key of one plan: scene content (mesh bytes included), planner name and settings,
    budget, seed, the package version and :func:`planning_code_digest` (a path planned by
    other code or library versions is not reused).

    A planner *instance* (not a registered name) is keyed by its ``name``: give an edited
    planner of your own another name, or set ``mission.cache_dir`` to ``""``.
    """
    text = (
        f"{scene_key(scene)}|{planner}|{config!r}|{options!r}|{budget!r}|{seed}|{__version__}"
        f"|{planning_code_digest()}"
    )
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:32]


#: the environment variable naming this project's cache folder (the paths go in ``paths/``)
CACHE_ENV = "UAV_FORMATION_CACHE"
#: the ``mission.cache_dir`` value meaning :func:`default_cache_dir`
DEFAULT_CACHE = "auto"


def default_cache_dir() -> Path | None:
    """The default folder of the on-disk path cache: ``$UAV_FORMATION_CACHE/paths`` when that
    variable is set (and not empty), else ``$XDG_CACHE_HOME/uav-formation/paths`` when that
    is an absolute path (the XDG base directory rule), else ``~/.cache/uav-formation/paths``;
    ``None`` (memory only) when there is no home folder. Read at every call."""
    own = os.environ.get(CACHE_ENV, "")
    if own:
        return Path(own).expanduser() / "paths"
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    if xdg and Path(xdg).is_absolute():
        return Path(xdg) / "uav-formation" / "paths"
    try:
        return Path.home() / ".cache" / "uav-formation" / "paths"
    except (RuntimeError, KeyError):  # no HOME and no password entry
        return None


def cache_directory(setting: str) -> Path | None:
    """The folder a ``mission.cache_dir`` value names: ``""`` → ``None`` (memory only),
    ``"auto"`` → :func:`default_cache_dir`, any other → that path (``~`` expanded)."""
    if not setting:
        return None
    if setting == DEFAULT_CACHE:
        return default_cache_dir()
    return Path(setting).expanduser()


@dataclass
class CacheMemory:
    """The in-memory layer of a :class:`PathCache`: paths by key (the last
    :data:`MEMORY_PATHS_KEPT` used; an older one is read again from disk or planned again),
    and the keys whose plan found no path."""

    paths: OrderedDict[str, FloatArray] = dataclasses.field(default_factory=OrderedDict)
    unsolved: set[str] = dataclasses.field(default_factory=set)

    def get(self, key: str) -> FloatArray | None:
        """The path of ``key`` (not a copy), now the most recently used; ``None`` if absent."""
        path = self.paths.get(key)
        if path is not None:
            self.paths.move_to_end(key)
        return path

    def put(self, key: str, path: FloatArray) -> None:
        """Keep ``path`` under ``key``, forgetting the least recently used beyond the bound."""
        self.paths[key] = path
        self.paths.move_to_end(key)
        while len(self.paths) > MEMORY_PATHS_KEPT:
            self.paths.popitem(last=False)


class PathCache:
    """Global paths by :func:`plan_key`, in memory and optionally on disk.

    Besides paths it records the plans that found none (:meth:`mark_unsolved`), so that an
    attempt that failed is not paid for again either.

    Args:
        directory: where ``<key>.npy`` files (and ``<key>.unsolved`` markers) are kept;
            ``None`` keeps them in memory only.
        memory: the in-memory layer to use (default: one of its own); :func:`path_cache`
            gives every cache of the process the same one, since a key names its path
            whichever folder it was read from.
    """

    def __init__(
        self, directory: str | Path | None = None, memory: CacheMemory | None = None
    ) -> None:
        self._memory = CacheMemory() if memory is None else memory
        self.directory = Path(directory) if directory else None
        self._unwritable = False

    def __len__(self) -> int:
        return len(self._memory.paths)

    def get(self, key: str) -> FloatArray | None:
        """The cached (K, 3) path, or ``None``. Returns a copy the caller may modify.

        A file that cannot be read as a finite (K ≥ 2, 3) array is ignored with a warning
        naming it (the next :meth:`put` of the key replaces it).
        """
        path = self._memory.get(key)
        if path is None and self.directory is not None:
            file = self.directory / f"{key}.npy"
            if file.is_file():
                try:
                    loaded = np.load(file, allow_pickle=False)
                except (OSError, ValueError, EOFError) as exc:
                    warnings.warn(
                        f"{file}: unreadable path cache entry ignored ({exc})", stacklevel=2
                    )
                    return None
                if (
                    loaded.ndim == 2
                    and loaded.shape[0] >= 2
                    and loaded.shape[1] == 3
                    and np.all(np.isfinite(loaded))
                ):
                    path = np.asarray(loaded, dtype=np.float64)
                    self._memory.put(key, path)
                else:
                    warnings.warn(
                        f"{file}: path cache entry of shape {loaded.shape} ignored (not a finite "
                        "(K ≥ 2, 3) path)",
                        stacklevel=2,
                    )
        return None if path is None else path.copy()

    def put(self, key: str, path: FloatArray) -> None:
        """Store a (K, 3) path (in memory, and on disk when a directory is set).

        The file is written under a name of this process's own and renamed into place, so
        processes that store the same key at once never leave a torn file. A folder that
        cannot be written is warned about once (naming it and the error); the path stays in
        memory.
        """
        arr = np.array(path, dtype=np.float64)
        self._memory.put(key, arr)
        self._write(f"{key}.npy", lambda fh: np.save(fh, arr, allow_pickle=False))

    def unsolved(self, key: str) -> bool:
        """Whether the plan of ``key`` is recorded as finding no path."""
        if key in self._memory.unsolved:
            return True
        if self.directory is not None and (self.directory / f"{key}.unsolved").is_file():
            self._memory.unsolved.add(key)
            return True
        return False

    def mark_unsolved(self, key: str) -> None:
        """Record that the plan of ``key`` found no path (in memory, and on disk when a
        directory is set). Only for plans that are deterministic: a registered planner with
        an iteration budget and no time cap."""
        self._memory.unsolved.add(key)
        self._write(f"{key}.unsolved", lambda fh: None)

    def _write(self, name: str, write: Callable[[BinaryIO], object]) -> None:
        """Write the file ``name`` of the folder atomically (a temporary file of this
        process's own, renamed into place); an unwritable folder is warned about once."""
        if self.directory is None or self._unwritable:
            return
        tmp = self.directory / f".{name}.{os.getpid()}.{os.urandom(4).hex()}.tmp"
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            with tmp.open("wb") as fh:
                write(fh)
            os.replace(tmp, self.directory / name)
        except OSError as exc:
            self._unwritable = True
            with contextlib.suppress(OSError):
                tmp.unlink(missing_ok=True)
            warnings.warn(
                f"{self.directory}: path cache not written ({exc}); paths stay in memory "
                "(set mission.cache_dir to a writable folder, or to '' for memory only)",
                stacklevel=3,
            )

    def clear(self) -> None:
        """Forget the in-memory entries (files on disk are kept)."""
        self._memory.paths.clear()
        self._memory.unsolved.clear()


_MEMORY_CACHE = PathCache()
_DISK_CACHES: dict[str, PathCache] = {}


def path_cache(directory: str = "") -> PathCache:
    """The process-wide cache of a ``mission.cache_dir`` value (:func:`cache_directory`:
    ``""`` memory only, ``"auto"`` the default folder, or a folder). Every one shares the
    process's memory layer (``path_cache()``'s; clearing it clears theirs)."""
    folder = cache_directory(directory)
    if folder is None:
        return _MEMORY_CACHE
    cache = _DISK_CACHES.get(str(folder))
    if cache is None:
        cache = _DISK_CACHES[str(folder)] = PathCache(folder, memory=_MEMORY_CACHE._memory)
    return cache


def validate_path(path: npt.ArrayLike, *, what: str = "path") -> FloatArray:
    """Check an injected global path and return it as a float64 (K, 3) array.

    Raises:
        ValueError: not (K, 3) with K ≥ 2, or not finite; the message names ``what``.
    """
    arr = np.array(path, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 2:
        raise ValueError(f"{what}: expected shape (K, 3) with K ≥ 2, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(arr), axis=1))[0])
        raise ValueError(f"{what}: waypoint {bad} is not finite: {arr[bad].tolist()}")
    return arr


def plan_global_path(
    world: World,
    *,
    planner: str | Planner,
    planner_config: PlannerConfig,
    options: PlannerOptions | None = None,
    budget: Budget,
    seed: int,
    attempts: int = 1,
    cache: PathCache | None = None,
) -> tuple[FloatArray, str]:
    """The global path of ``world.scene``'s mission, from the cache or freshly planned.

    Tries the seeds ``seed, seed + 1, …`` (``attempts`` of them) until one solves, each from
    the cache if it holds that seed's plan (a path, re-checked against the world; or, for a
    registered planner on an iteration budget, the record that it found none), else planned
    and stored. The answer is the one planning alone gives.

    Args:
        world: the scene's collision world.
        planner: a registered planner name, or a planner instance (keyed by its ``name``).
        planner_config: the planner's parameters (ε_goal and δ_safe set the problem too).
        options: the comparison planners' own parameters (default: the paper's).
        budget: iterations / seconds of one plan.
        seed: seed of the first attempt's ``numpy.random.Generator``.
        attempts: number of seeds tried.
        cache: where results are kept (default: the process-wide memory cache).

    Returns:
        ((K, 3) path from start to goal, its cache key).

    Raises:
        RuntimeError: no attempt found a path (names the scene, planner and seeds).
        ValueError: the scene's start or goal is invalid (from the planning problem), or
            the static obstacles close the goal off from the start at δ_safe
            (:func:`~uav_env.scenario.reachability.reachability`, checked before any planner
            runs; names the scene, the margin and where the obstacles are).
    """
    cache = cache if cache is not None else _MEMORY_CACHE
    options = options if options is not None else PlannerOptions()
    name = planner if isinstance(planner, str) else planner.name
    scene = world.scene
    # a failure is recorded only where it is sure to repeat: a registered planner (an
    # instance may be another planner of the same name) on an iteration budget
    deterministic = isinstance(planner, str) and budget.seconds is None
    solver: Planner | None = None
    problem: PlanningProblem | None = None
    # seed by seed, as planning goes: the cache answers for a seed only what planning that
    # seed would (a path, or none), so a cached later seed never stands in for an earlier one
    for attempt in range(attempts):
        s = seed + attempt
        key = plan_key(scene, name, planner_config, options, budget, s)
        hit = cache.get(key)
        if hit is not None:
            # a cache hit is re-checked against the world: it can never hand out a path that
            # collides (one batched segment query)
            free = world.segments_free(hit[:-1], hit[1:], planner_config.delta_safe)
            if free.all():
                return hit, key
            warnings.warn(
                f"path cache entry {key} of scene {scene.name!r} collides (segment "
                f"{int(np.argmin(free))}); planning again",
                stacklevel=2,
            )
        elif deterministic and cache.unsolved(key):
            continue
        if solver is None or problem is None:
            solver = (
                make_planner(planner, planner_config, options=options)
                if isinstance(planner, str)
                else planner
            )
            problem = PlanningProblem.from_world(
                world, goal_tolerance=planner_config.eps_goal, margin=planner_config.delta_safe
            )
            problem.validate()
            # no planner runs on a goal the static obstacles close off (a proof, coarse grid
            # first)
            reach = reachability(scene, planner_config.delta_safe)
            if reach.status == "disconnected":
                raise ValueError(reach.describe(f"scene {scene.name!r}"))
        result = solver.solve(problem, budget, np.random.default_rng(s))
        if result.solved and len(result.path) >= 2:
            path = validate_path(result.path, what=f"planner {name!r} result")
            # the cache holds only paths its own re-check accepts, so a planner that
            # returns a colliding path (a test's straight line, say) is not stored to be
            # refused on the next lookup
            if world.segments_free(path[:-1], path[1:], planner_config.delta_safe).all():
                cache.put(key, path)
            return path.copy(), key
        if deterministic:
            cache.mark_unsolved(key)
    raise RuntimeError(
        f"scene {scene.name!r}: planner {name!r} found no path with seeds "
        f"{seed}..{seed + attempts - 1} and budget {budget}"
    )


# --------------------------------------------------------------------------------------------
# Sources
# --------------------------------------------------------------------------------------------


class MissionSource(Protocol):
    """Gives the mission of each episode."""

    def sample(self, rng: np.random.Generator) -> Mission:
        """The next episode's mission (may draw from ``rng``)."""
        ...

    def close(self) -> None:
        """Release the worlds (idempotent)."""
        ...

    def reopen(self) -> None:
        """Allow the worlds' queries again after :meth:`close` (free when open)."""
        ...


def mission_budget(config: Config) -> Budget:
    """The :class:`~uav_env.planning.Budget` of one mission plan: ``planner.n_max``
    iterations, capped at ``mission.plan_seconds`` when that is > 0."""
    seconds = config.mission.plan_seconds
    return Budget(iterations=config.planner.n_max, seconds=seconds if seconds > 0 else None)


def _plan(
    world: World, planner: str | Planner, config: Config, seed: int
) -> tuple[FloatArray, str]:
    """:func:`plan_global_path` with the run's settings."""
    return plan_global_path(
        world,
        planner=planner,
        planner_config=config.planner,
        options=config.planner_options,
        budget=mission_budget(config),
        seed=seed,
        attempts=config.mission.plan_attempts,
        cache=path_cache(config.mission.cache_dir),
    )


def _make_world(scene: Scene) -> World:
    from uav_env.sim.world import World

    return World(scene)


class FixedSceneSource:
    """One scene for every episode.

    Args:
        scene: the scene.
        config: the run's configuration: its ``mission`` group (planner choice, seed, cache),
            ``planner`` and ``planner_options`` (the planner's parameters and budget).
        path: an explicit (K, 3) global path; skips planning.
        planner: a planner instance overriding ``mission.planner``.
    """

    def __init__(
        self,
        scene: Scene,
        config: Config,
        *,
        path: npt.ArrayLike | None = None,
        planner: Planner | None = None,
    ) -> None:
        self.scene = scene
        self.config = config
        self._planner: str | Planner = planner if planner is not None else config.mission.planner
        self.world = _make_world(scene)
        # planner seed -> (path, key), most recently used last, at most PATHS_KEPT
        self._paths: OrderedDict[int, tuple[FloatArray, str]] = OrderedDict()
        self._injected: FloatArray | None = None
        if path is not None:
            self._injected = validate_path(path, what="path")

    def sample(self, rng: np.random.Generator) -> Mission:
        """The scene with its (cached) path; draws a planner seed only if ``plan_seed == -1``."""
        if self._injected is not None:
            return Mission(self.scene, self.world, self._injected, "injected")
        seed = self.config.mission.plan_seed
        if seed < 0:
            seed = int(rng.integers(0, 2**31 - 1))
        entry = self._paths.get(seed)
        if entry is None:
            entry = _plan(self.world, self._planner, self.config, seed)
            self._paths[seed] = entry
            if len(self._paths) > PATHS_KEPT:
                self._paths.popitem(last=False)
        else:
            self._paths.move_to_end(seed)
        return Mission(self.scene, self.world, entry[0], entry[1])

    def close(self) -> None:
        """Disconnect the world's PyBullet client (idempotent)."""
        self.world.close()

    def reopen(self) -> None:
        """Allow the world's queries again after :meth:`close`."""
        self.world.reopen()


def parse_random_city(spec: str) -> tuple[int, int] | None:
    """The seed range of a ``random_city:SEED`` or ``random_city:A-B`` scenario name.

    Args:
        spec: a scenario name.

    Returns:
        ``(first, last)`` seeds (inclusive; equal for one city), or ``None`` when ``spec``
        is not of the form ``random_city:...`` (plain ``"random_city"`` included).

    Raises:
        ValueError: ``random_city:`` followed by something that is not a seed ≥ 0 or a range
            ``A-B`` with ``0 ≤ A ≤ B`` (names the spec).
    """
    prefix = f"{RANDOM_CITY}:"
    if not spec.startswith(prefix):
        return None
    body = spec[len(prefix) :]
    first, dash, last = body.partition("-")
    try:
        a = int(first)
        b = int(last) if dash else a
    except ValueError:
        raise ValueError(
            f"scenario {spec!r}: expected random_city:SEED or random_city:A-B (seeds ≥ 0)"
        ) from None
    if a < 0 or b < a or (dash and not last.strip()):
        raise ValueError(
            f"scenario {spec!r}: expected random_city:SEED or random_city:A-B with 0 ≤ A ≤ B"
        )
    return a, b


def expand_scenarios(specs: list[str]) -> list[str]:
    """Scenario names with every ``random_city:A-B`` range expanded into its cities
    (``random_city:A`` … ``random_city:B``); other names are kept as given.

    Raises:
        ValueError: a bad ``random_city:`` range (from :func:`parse_random_city`).
    """
    out: list[str] = []
    for spec in specs:
        seeds = parse_random_city(spec)
        if seeds is None or seeds[0] == seeds[1]:
            out.append(spec)
        else:
            out.extend(f"{RANDOM_CITY}:{k}" for k in range(seeds[0], seeds[1] + 1))
    return out


@functools.lru_cache(maxsize=CITY_SCENES_KEPT)
def random_city_scene(seed: int) -> Scene:
    """The random city of ``seed`` (memoised for the process: the last
    :data:`CITY_SCENES_KEPT` cities asked for; scenes are immutable)."""
    module = importlib.import_module("uav_env.scenario.random_city")
    scene: Scene = module.random_city(seed)
    return scene


class RandomCitySource:
    """Procedurally generated cities, pooled so that resets stay cheap.

    With ``config.pool_size = P > 0`` the cities of seeds ``pool_seed … pool_seed + P − 1`` are
    generated and planned on first use and kept (scene, world, path); each reset draws one
    uniformly from the pool with the reset generator. A city whose planning fails is replaced
    by the next unused seed. With ``P = 0`` every reset generates a new city from a seed drawn
    from the reset generator; its world lives as long as a mission flies it (several missions
    of a batched env may fly different fresh cities at once) and disconnects when the last
    reference to it goes, so memory stays flat over any number of cities.

    Args:
        config: the run's configuration: its ``mission`` group (pool size and seed, planner
            choice, seed, cache), ``planner`` and ``planner_options``.
        planner: a planner instance overriding ``mission.planner``.
    """

    def __init__(self, config: Config, *, planner: Planner | None = None) -> None:
        self.config = config
        mcfg = config.mission
        self._planner: str | Planner = planner if planner is not None else mcfg.planner
        self._pool: dict[int, Mission] = {}
        self._next_spare = mcfg.pool_seed + mcfg.pool_size
        # the fresh cities' worlds still flown (close() and reopen() reach them)
        self._fresh: weakref.WeakSet[World] = weakref.WeakSet()

    def _build(self, city_seed: int) -> Mission:
        scene = random_city_scene(city_seed)
        world = _make_world(scene)
        try:
            plan_seed = self.config.mission.plan_seed
            path, key = _plan(
                world, self._planner, self.config, plan_seed if plan_seed >= 0 else city_seed
            )
        except (RuntimeError, ValueError):
            world.close()
            raise
        return Mission(scene, world, path, key)

    def _pool_entry(self, slot: int) -> Mission:
        mission = self._pool.get(slot)
        if mission is not None:
            return mission
        seed = self.config.mission.pool_seed + slot
        last_error: Exception | None = None
        for _ in range(max(self.config.mission.pool_size, 1) * 2 + 1):
            try:
                mission = self._build(seed)
            except (RuntimeError, ValueError) as exc:
                last_error = exc
                seed = self._next_spare
                self._next_spare += 1
                continue
            self._pool[slot] = mission
            return mission
        raise RuntimeError(
            f"random_city: no plannable city found for pool slot {slot} (last: {last_error})"
        )

    def pool_mission(self, slot: int) -> Mission:
        """The mission of pool city ``slot`` (0 ≤ slot < pool_size).

        Raises:
            ValueError: ``slot`` outside the pool.
        """
        if not 0 <= slot < self.config.mission.pool_size:
            raise ValueError(f"slot: {slot} not in the pool 0..{self.config.mission.pool_size - 1}")
        return self._pool_entry(slot)

    def sample(self, rng: np.random.Generator) -> Mission:
        """A pooled city (uniform over the pool) or, with ``pool_size == 0``, a new one."""
        if self.config.mission.pool_size > 0:
            return self._pool_entry(int(rng.integers(self.config.mission.pool_size)))
        last_error: Exception | None = None
        for _ in range(2 * self.config.mission.plan_attempts + 1):
            try:
                mission = self._build(int(rng.integers(0, 2**31 - 1)))
                self._fresh.add(mission.world)
                return mission
            except (RuntimeError, ValueError) as exc:
                last_error = exc
        raise RuntimeError(f"random_city: no plannable city found ({last_error})")

    def __getstate__(self) -> dict[str, Any]:
        # the fresh worlds as a list (a copy of the env pickles them with its missions, so
        # the copy's list names the copy's worlds)
        state = self.__dict__.copy()
        state["_fresh"] = list(self._fresh)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        fresh: list[World] = state.pop("_fresh")
        self.__dict__.update(state)
        self._fresh = weakref.WeakSet(fresh)

    def close(self) -> None:
        """Disconnect every pooled world (idempotent)."""
        for mission in self._pool.values():
            mission.world.close()
        for world in list(self._fresh):
            world.close()

    def reopen(self) -> None:
        """Allow every pooled world's queries again after :meth:`close`."""
        for mission in self._pool.values():
            mission.world.reopen()
        for world in list(self._fresh):
            world.reopen()


__all__ = [
    "CACHE_ENV",
    "CITY_SCENES_KEPT",
    "DEFAULT_CACHE",
    "MEMORY_PATHS_KEPT",
    "PATHS_KEPT",
    "RANDOM_CITY",
    "CacheMemory",
    "FixedSceneSource",
    "Mission",
    "MissionSource",
    "PathCache",
    "RandomCitySource",
    "cache_directory",
    "code_digest",
    "default_cache_dir",
    "expand_scenarios",
    "mission_budget",
    "parse_random_city",
    "path_cache",
    "plan_global_path",
    "plan_key",
    "planning_code_digest",
    "random_city_scene",
    "scene_key",
    "validate_path",
]
