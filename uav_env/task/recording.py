"""Episode recording: frames to GIF/MP4 (imageio) and trajectories to NPZ/CSV for plots.

* :class:`VideoRecorder` collects ``env.render()`` frames (``render_mode="rgb_array"``) and
  writes them with imageio: ``.gif`` always works (Pillow), ``.mp4`` needs the optional
  ``imageio-ffmpeg`` package.
* :class:`TrajectoryRecorder` collects an episode step by step (the env keeps one) and gives
  it as a :class:`~uav_env.task.metrics.Trajectory`.
* :func:`save_trajectory_npz` / :func:`load_trajectory_npz` store a
  :class:`uav_env.task.metrics.Trajectory` losslessly; :func:`save_trajectory_csv` writes one row
  per (time step, UAV) for spreadsheets and plotting tools.
"""

from __future__ import annotations

import csv
import dataclasses
import importlib.util
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from uav_env.task.metrics import Trajectory

ImageArray = npt.NDArray[np.uint8]

VIDEO_SUFFIXES = (".gif", ".mp4")


class _Renderable(Protocol):
    render_mode: str | None

    def render(self) -> Any: ...


def write_video(frames: list[ImageArray], path: str | Path, fps: float = 20.0) -> Path:
    """Write (H, W, 3) uint8 frames to ``path`` (``.gif`` or ``.mp4``).

    Raises:
        ValueError: no frames, frames of different shapes or dtype, or an unknown suffix.
        RuntimeError: ``.mp4`` without the ``imageio-ffmpeg`` backend (install it, or use
            ``.gif``).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise ValueError(f"{path}: unknown video suffix {suffix!r} (use .gif or .mp4)")
    if not frames:
        raise ValueError(f"{path}: no frames to write")
    shape = frames[0].shape
    for i, f in enumerate(frames):
        if f.shape != shape or f.dtype != np.uint8 or f.ndim != 3 or f.shape[2] != 3:
            raise ValueError(
                f"{path}: frame {i} is {f.shape} {f.dtype}, expected {shape} uint8 (H, W, 3)"
            )
    if not (fps > 0 and np.isfinite(fps)):
        raise ValueError(f"fps: must be > 0, got {fps}")
    import imageio.v3 as iio

    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        iio.imwrite(path, np.stack(frames), extension=".gif", duration=1000.0 / fps, loop=0)
        return path
    if importlib.util.find_spec("imageio_ffmpeg") is None:
        raise RuntimeError(
            f"{path}: writing .mp4 needs the 'imageio-ffmpeg' package; "
            "pip install imageio-ffmpeg, or write a .gif"
        )
    stack = np.stack(frames)  # H.264 wants sides in multiples of 16: pad, do not rescale
    pad_h, pad_w = -stack.shape[1] % 16, -stack.shape[2] % 16
    if pad_h or pad_w:
        stack = np.pad(stack, ((0, 0), (0, pad_h), (0, pad_w), (0, 0)), mode="edge")
    iio.imwrite(path, stack, extension=".mp4", fps=fps)
    return path


class VideoRecorder:
    """Collects the frames of an ``rgb_array`` environment and writes them as a video.

    Example:
        >>> rec = VideoRecorder(env, "runs/episode.gif")
        >>> obs, infos = env.reset(seed=0); rec.capture()
        >>> while env.agents:
        ...     env.step(policy(obs)); rec.capture()
        >>> rec.close()

    Args:
        env: an environment with ``render_mode == "rgb_array"``.
        path: output file (``.gif`` or ``.mp4``).
        fps: frames per second of the video (default: the env's ``render_fps`` or 20).
        every: keep one frame in ``every`` captured.

    Raises:
        ValueError: the env does not render ``rgb_array``, bad suffix or ``every < 1``.
    """

    def __init__(
        self, env: _Renderable, path: str | Path, fps: float | None = None, every: int = 1
    ) -> None:
        if getattr(env, "render_mode", None) != "rgb_array":
            raise ValueError("VideoRecorder: the environment needs render_mode='rgb_array'")
        self.path = Path(path)
        if self.path.suffix.lower() not in VIDEO_SUFFIXES:
            raise ValueError(f"{self.path}: unknown video suffix (use .gif or .mp4)")
        if every < 1:
            raise ValueError(f"every: must be ≥ 1, got {every}")
        meta = getattr(env, "metadata", {}) or {}
        self.fps = float(fps if fps is not None else meta.get("render_fps", 20)) / every
        self.every = every
        self.env = env
        self.frames: list[ImageArray] = []
        self._count = 0
        self._closed = False

    def capture(self) -> None:
        """Render the current state and keep the frame (one in ``every``)."""
        if self._closed:
            raise RuntimeError(f"{self.path}: recorder already closed")
        if self._count % self.every == 0:
            frame = self.env.render()
            if not isinstance(frame, np.ndarray):
                raise RuntimeError("VideoRecorder: render() returned no image")
            self.frames.append(frame)
        self._count += 1

    def close(self) -> Path | None:
        """Write the video (if any frame was captured) and return its path; idempotent."""
        if self._closed:
            return self.path if self.frames else None
        self._closed = True
        if not self.frames:
            return None
        return write_video(self.frames, self.path, self.fps)


_TRAJ_ARRAYS = ("t", "p", "v", "e_p", "leader_p", "min_obs_dist", "alive", "goal")
#: the arrays a trajectory may lack (``None``): written and read back when present
_OPTIONAL_ARRAYS = ("modes", "lost_box", "leader_held")


class TrajectoryRecorder:
    """An episode recorded step by step: the arrays of a :class:`Trajectory`.

    :meth:`record` keeps references to the arrays it is given (the env hands over arrays it
    never mutates afterwards), so recording costs one list append per array.
    """

    def __init__(self) -> None:
        self._goal = np.zeros(3)
        self._lost_box: npt.NDArray[np.float64] | None = None
        self._rows: dict[str, list[Any]] = {}
        self.clear(self._goal)

    def clear(self, goal: npt.ArrayLike, lost_box: npt.ArrayLike | None = None) -> None:
        """Start a new episode towards ``goal`` ((3,), m).

        Args:
            goal: (3,) the mission's goal, m.
            lost_box: optional (2, 3) box a flying UAV must stay inside, m
                (:func:`uav_env.task.metrics.lost_box_of`), given to the trajectory so that
                its summary counts the UAVs that left the map (``None``: not counted).
        """
        self._goal = np.asarray(goal, dtype=np.float64).copy()
        self._lost_box = None if lost_box is None else np.array(lost_box, dtype=np.float64)
        names = ("t", "p", "v", "e_p", "leader_p", "min_obs_dist", "alive", "held")
        self._rows = {k: [] for k in names}

    def __len__(self) -> int:
        return len(self._rows["t"])

    def record(
        self,
        t: float,
        p: npt.NDArray[np.float64],
        v: npt.NDArray[np.float64],
        e_p: npt.NDArray[np.float64],
        leader_p: npt.NDArray[np.float64],
        min_obs_dist: npt.NDArray[np.float64],
        alive: npt.NDArray[np.bool_],
        held: bool = False,
    ) -> None:
        """Append one step: time, s; (N, 3) positions, m, velocities, m/s, formation errors,
        m; (3,) leader position, m; (N,) obstacle distances, m; (N,) bool flying flags;
        whether the leader sensed a moving obstacle (``Trajectory.leader_held``)."""
        rows = self._rows
        rows["t"].append(t)
        rows["p"].append(p)
        rows["v"].append(v)
        rows["e_p"].append(e_p)
        rows["leader_p"].append(leader_p)
        rows["min_obs_dist"].append(min_obs_dist)
        rows["alive"].append(alive)
        rows["held"].append(held)

    def trajectory(self, modes: npt.ArrayLike | None = None) -> Trajectory:
        """The episode so far (copies).

        Args:
            modes: optional (T, N) controller modes of the same steps (1 = formation), e.g.
                a policy's diagnostics.

        Raises:
            ValueError: nothing recorded yet, or ``modes`` of another shape (from
                :class:`Trajectory`).
        """
        rows = self._rows
        if not rows["t"]:
            raise ValueError("trajectory: nothing recorded yet")
        return Trajectory(
            t=np.asarray(rows["t"], dtype=np.float64),
            p=np.stack(rows["p"]),
            v=np.stack(rows["v"]),
            e_p=np.stack(rows["e_p"]),
            leader_p=np.stack(rows["leader_p"]),
            min_obs_dist=np.stack(rows["min_obs_dist"]),
            modes=None if modes is None else np.asarray(modes, dtype=np.int64),
            alive=np.stack(rows["alive"]),
            goal=self._goal.copy(),
            lost_box=None if self._lost_box is None else self._lost_box.copy(),
            leader_held=np.asarray(rows["held"], dtype=bool),
        )


def save_trajectory_npz(traj: Trajectory, path: str | Path) -> Path:
    """Write every array of ``traj`` to a compressed ``.npz`` file (``modes`` and
    ``lost_box`` if present)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {name: np.asarray(getattr(traj, name)) for name in _TRAJ_ARRAYS}
    for name in _OPTIONAL_ARRAYS:
        value = getattr(traj, name)
        if value is not None:
            data[name] = np.asarray(value)
    np.savez_compressed(path, **data)  # type: ignore[arg-type]
    return path


def load_trajectory_npz(path: str | Path) -> Trajectory:
    """Read a trajectory written by :func:`save_trajectory_npz`.

    Raises:
        ValueError: the file lacks an array (names it) or cannot be read.
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in _TRAJ_ARRAYS if k not in z.files]
            if missing:
                raise ValueError(f"{path}: not a trajectory file, missing {missing}")
            fields = {k: np.array(z[k]) for k in _TRAJ_ARRAYS}
            optional = {k: np.array(z[k]) if k in z.files else None for k in _OPTIONAL_ARRAYS}
    except OSError as exc:
        raise ValueError(f"{path}: cannot read ({exc})") from exc
    known = {f.name for f in dataclasses.fields(Trajectory)}
    kwargs: dict[str, Any] = {k: v for k, v in {**fields, **optional}.items() if k in known}
    return Trajectory(**kwargs)


CSV_COLUMNS = (
    "step", "t", "uav", "alive", "x", "y", "z", "vx", "vy", "vz", "ex", "ey", "ez",
    "formation_error", "min_obstacle_distance", "leader_x", "leader_y", "leader_z", "lost",
)  # fmt: skip


def save_trajectory_csv(traj: Trajectory, path: str | Path) -> Path:
    """Write one row per (time step, UAV) with the columns :data:`CSV_COLUMNS`: ``alive`` and
    ``lost`` are 1/0 (``lost``: flying outside the trajectory's ``lost_box``, empty without
    one), positions m, velocities m/s, errors and distances m."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    p, v, e = np.asarray(traj.p), np.asarray(traj.v), np.asarray(traj.e_p)
    steps, n = p.shape[:2]
    err = np.linalg.norm(e, axis=2)
    flags = traj.lost_flags()
    lost = np.full((steps, n), "") if flags is None else flags.astype(np.int64).astype(str)
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for k in range(steps):
            lp = traj.leader_p[k]
            for i in range(n):
                w.writerow([
                    k, f"{traj.t[k]:.6g}", i, int(bool(traj.alive[k, i])),
                    *(f"{x:.6g}" for x in p[k, i]), *(f"{x:.6g}" for x in v[k, i]),
                    *(f"{x:.6g}" for x in e[k, i]), f"{err[k, i]:.6g}",
                    f"{traj.min_obs_dist[k, i]:.6g}", *(f"{x:.6g}" for x in lp), lost[k, i],
                ])  # fmt: skip
    return path


__all__ = [
    "CSV_COLUMNS",
    "TrajectoryRecorder",
    "VideoRecorder",
    "load_trajectory_npz",
    "save_trajectory_csv",
    "save_trajectory_npz",
    "write_video",
]
