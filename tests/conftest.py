"""Shared fixtures: a small random scene of boxes and cylinders with its analytic distances,
and the on-disk path cache in a temporary folder (never the real home)."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from collections.abc import Iterator

import numpy as np
import numpy.typing as npt
import pytest

from uav_env.scenario.scene import Box, Cylinder, DynamicObstacle, Formation, Scene
from uav_env.sim.geometry import box_signed_distance, cylinder_signed_distance

FloatArray = npt.NDArray[np.float64]

#: the variable ``mission.cache_dir = "auto"`` honours (uav_env.guidance.mission.CACHE_ENV)
CACHE_ENV = "UAV_FORMATION_CACHE"

# Before anything is imported or collected, this test process's default path cache is a
# folder of its own (module- and session-scoped fixtures plan into it); the autouse fixture
# below gives every test a fresh one on top, so that no test finds another's paths on disk.
# Worker processes spawned by a test inherit the variable (and plan into that test's folder).
_SESSION_CACHE = tempfile.mkdtemp(prefix="uav-formation-test-cache-")
os.environ[CACHE_ENV] = _SESSION_CACHE
atexit.register(shutil.rmtree, _SESSION_CACHE, ignore_errors=True)


@pytest.fixture(autouse=True)
def _path_cache_in_a_temporary_folder(
    tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch
) -> Iterator[None]:
    """Every test's default on-disk path cache is an empty temporary folder."""
    monkeypatch.setenv(CACHE_ENV, str(tmp_path_factory.mktemp("path-cache")))
    yield


def make_block_scene(seed: int = 0, n: int = 40) -> Scene:
    """A 150 × 60 × 20 m scene with ``n`` random yawed boxes and cylinders, one mover."""
    rng = np.random.default_rng(seed)
    static: list[Box | Cylinder] = []
    for i in range(n):
        c = tuple(float(x) for x in rng.uniform([10, 0, 0], [140, 60, 12]))
        if i % 2:
            size = tuple(float(x) for x in rng.uniform(1.0, 8.0, 3))
            static.append(Box(c, size, float(rng.uniform(0.0, np.pi))))  # type: ignore[arg-type]
        else:
            r, h = float(rng.uniform(0.3, 3.0)), float(rng.uniform(2.0, 20.0))
            static.append(Cylinder(c, r, h))  # type: ignore[arg-type]
    dynamic = (DynamicObstacle(Cylinder((82.8, 65.0, 10.0), 3.0, 20.0), (0.0, -0.325, 0.0)),)
    return Scene(
        name=f"blocks_{seed}",
        bounds_min=(0.0, 0.0, 0.0),
        bounds_max=(150.0, 60.0, 20.0),
        start=(2.0, 30.0, 5.0),
        goal=(145.0, 30.0, 5.0),
        formation=Formation(((2.0, 30.0, 5.0),), ((0.0, 0.0, 0.0),)),
        static=tuple(static),
        dynamic=dynamic,
    )


def analytic_distances(scene: Scene, points: FloatArray, t: float = 0.0) -> FloatArray:
    """(K, M) signed distance of every point to every obstacle (static, then dynamic)."""
    rows = []
    shapes: list[tuple[Box | Cylinder, FloatArray]] = []
    for s in scene.static:
        assert isinstance(s, (Box, Cylinder))
        shapes.append((s, np.asarray(s.center, dtype=float)))
    for d in scene.dynamic:
        shapes.append((d.shape, d.state_at(t, scene.bounds_min, scene.bounds_max)[0]))
    for s, c in shapes:
        if isinstance(s, Box):
            rows.append(box_signed_distance(points, c, s.size, s.yaw))
        else:
            rows.append(cylinder_signed_distance(points, c, s.radius, s.height))
    return np.array(rows)


@pytest.fixture(scope="session")
def block_scene() -> Scene:
    return make_block_scene(0)
