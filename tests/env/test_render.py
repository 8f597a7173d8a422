"""Rendering (headless rgb_array, human without a display) and episode recording."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import uav_env.render as render_module
from uav_env.config import RenderConfig
from uav_env.render import _UAV_COLOURS, Renderer
from uav_env.task.recording import (
    CSV_COLUMNS,
    VideoRecorder,
    load_trajectory_npz,
    save_trajectory_csv,
    save_trajectory_npz,
    write_video,
)

from .envkit import SMALL_SCENE, make_small_env

ZERO = np.zeros(3, np.float32)


def _pixel(env: Any, point: np.ndarray, panel: int = 0) -> tuple[int, int]:
    c, r = env._view._renderer.panels[panel].to_px(np.asarray([point], dtype=np.float64))[0]
    return round(r), round(c)


def test_rgb_array_frame_shows_uavs_leader_and_moving_obstacle() -> None:
    env = make_small_env(render_mode="rgb_array")
    try:
        env.reset(seed=0)
        f0 = env.render()
        assert isinstance(f0, np.ndarray) and f0.dtype == np.uint8
        assert f0.ndim == 3 and f0.shape[2] == 3 and f0.shape[1] == 720
        # top view 720 px for 40 m → 360 px for 20 m; side view 180 px for 10 m; 3 px rule
        assert f0.shape[0] == 360 + 3 + 180
        for i in range(3):
            r, c = _pixel(env, env.positions[i])
            assert tuple(f0[r, c]) == _UAV_COLOURS[i]
        # the leader's diamond (1.6 marker radii) sticks out around uav_0, which it carries
        rad = env._view._renderer.panels[0].metres_to_px(0.8)
        r, c = _pixel(env, env.leader.p)
        assert tuple(f0[r - int(1.3 * rad), c]) == (220, 30, 30)
        bg = env._view._renderer.background()
        for _ in range(20):
            env.step({a: ZERO for a in env.agents})
        f1 = env.render()
        assert env._view._renderer.background() is bg  # the static background is drawn once
        # the dynamic cylinder moved +y by 0.5 m/s × 1 s: its new centre is orange
        centre = np.array([30.0, 0.5, 5.0])
        r, c = _pixel(env, centre)
        assert tuple(f1[r, c]) == (235, 140, 40)
        assert not np.array_equal(f0, f1)
    finally:
        env.close()


def test_background_has_buildings_and_path() -> None:
    env = make_small_env(render_mode="rgb_array")
    try:
        env.reset(seed=0)
        env.render()
        bg = env._view._renderer.background()
        r, c = _pixel(env, np.array([15.0, 2.5, 5.0]))  # inside the first building
        assert tuple(bg[r, c]) not in ((250, 250, 247),)
        assert bg[r, c, 0] == bg[r, c, 1] or abs(int(bg[r, c, 0]) - int(bg[r, c, 2])) < 20
        r, c = _pixel(env, np.array([12.0, 10.0, 5.0]))  # on the straight path
        assert tuple(bg[r, c]) == (40, 100, 220)
        r, c = _pixel(env, np.array([12.0, 10.0, 5.0]), panel=1)  # side view of the path
        assert tuple(bg[r, c]) == (40, 100, 220)
    finally:
        env.close()


def test_dead_uav_drawn_as_cross() -> None:
    from uav_env.env import UAVFormationEnv

    from .envkit import SMALL_PATH
    from .test_env import CRASH_SCENE

    env = UAVFormationEnv(CRASH_SCENE, 3, path=SMALL_PATH, render_mode="rgb_array")
    try:
        env.reset(seed=0)
        env.step({a: ZERO for a in env.agents})
        frame = env.render()
        r, c = _pixel(env, env.positions[2])
        assert tuple(frame[r, c]) == (20, 20, 20)
    finally:
        env.close()


def test_renderer_without_side_view() -> None:
    aabbs = np.zeros((len(SMALL_SCENE.static), 2, 3))
    aabbs[:, 1] = 1.0
    r = Renderer(SMALL_SCENE, np.array([[4, 10, 5], [36, 10, 5.0]]), aabbs,
                 RenderConfig(width=200, side_view=False))  # fmt: skip
    assert r.shape == (100, 200, 3)
    frame = r.frame(np.array([[4, 10, 5.0]]), np.array([True]), np.array([4, 10, 5.0]),
                    np.array([6, 10, 5.0]), np.zeros((1, 2, 3)))  # fmt: skip
    assert frame.shape == (100, 200, 3)


def test_human_mode_without_display_warns_once(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(render_module, "display_available", lambda: False)
    env = make_small_env(render_mode="human")
    try:
        with pytest.warns(UserWarning, match="needs a display"):
            env.reset(seed=0)  # human mode renders on reset and step
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("error")
            env.step({a: ZERO for a in env.agents})
            assert env.render() is None
    finally:
        env.close()


def test_human_mode_with_display_shows_frames(monkeypatch: pytest.MonkeyPatch) -> None:
    shown: list[np.ndarray] = []

    class FakeViewer:
        def __init__(self, title: str) -> None:
            assert title == "urban_formation_v1"

        def show(self, frame: np.ndarray, fps: float) -> None:
            shown.append(frame)

        def close(self) -> None:
            shown.append(np.zeros(0, np.uint8))

    monkeypatch.setattr(render_module, "display_available", lambda: True)
    monkeypatch.setattr(render_module, "HumanViewer", FakeViewer)
    env = make_small_env(render_mode="human")
    env.reset(seed=0)
    env.step({a: ZERO for a in env.agents})
    assert env.render() is None
    assert len(shown) == 3 and shown[0].dtype == np.uint8
    env.close()
    assert shown[-1].size == 0  # the window was closed


def test_render_before_reset_raises() -> None:
    env = make_small_env(render_mode="rgb_array")
    with pytest.raises(RuntimeError, match="before reset"):
        env.render()
    env.close()


# --------------------------------------------------------------------------------------------
# recording
# --------------------------------------------------------------------------------------------


def test_video_recorder_writes_gif(tmp_path: Path) -> None:
    import imageio.v3 as iio

    env = make_small_env(render_mode="rgb_array", max_cycles=6)
    try:
        rec = VideoRecorder(env, tmp_path / "ep.gif", every=2)
        env.reset(seed=0)
        rec.capture()
        while env.agents:
            env.step({a: ZERO for a in env.agents})
            rec.capture()
        out = rec.close()
        assert out == tmp_path / "ep.gif" and out.is_file()
        frames = iio.imread(out, index=None)
        assert frames.shape[0] == 4  # 7 captures, one in 2 kept
        assert frames.shape[1:3] == (543, 720)
        assert rec.close() == out  # idempotent
        with pytest.raises(RuntimeError, match="closed"):
            rec.capture()
    finally:
        env.close()


def test_video_errors(tmp_path: Path) -> None:
    env = make_small_env()
    with pytest.raises(ValueError, match="rgb_array"):
        VideoRecorder(env, tmp_path / "x.gif")
    env.close()
    frame = np.zeros((8, 8, 3), np.uint8)
    with pytest.raises(ValueError, match="suffix"):
        write_video([frame], tmp_path / "x.avi")
    with pytest.raises(ValueError, match="no frames"):
        write_video([], tmp_path / "x.gif")
    with pytest.raises(ValueError, match="frame 1"):
        write_video([frame, np.zeros((4, 8, 3), np.uint8)], tmp_path / "x.gif")
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        with pytest.raises(RuntimeError, match="imageio-ffmpeg"):
            write_video([frame], tmp_path / "x.mp4")
    else:
        frames = [np.full((64, 96, 3), 40 * k, np.uint8) for k in range(5)]
        out = write_video(frames, tmp_path / "x.mp4")
        import imageio.v3 as iio

        back = iio.imread(out, index=None)
        assert back.shape[0] == 5 and back.shape[-1] == 3
        # a side that is no multiple of 16 is padded by its edge pixels, not rescaled
        # (imageio warned and resized, e.g. the fly command's 720 × 387 frames)
        odd = [np.full((40, 90, 3), 200, np.uint8)] * 2
        back = iio.imread(write_video(odd, tmp_path / "odd.mp4"), index=None)
        assert back.shape[1:] == (48, 96, 3)
        assert abs(int(back[0, 20, 45, 0]) - 200) < 10 and abs(int(back[0, 46, 94, 0]) - 200) < 10


def test_trajectory_npz_and_csv(tmp_path: Path) -> None:
    env = make_small_env(max_cycles=5)
    try:
        env.reset(seed=0)
        while env.agents:
            env.step({a: np.array([0.3, 0, 0], np.float32) for a in env.agents})
        tr = env.trajectory()
        back = load_trajectory_npz(save_trajectory_npz(tr, tmp_path / "tr.npz"))
        for name in ("t", "p", "v", "e_p", "leader_p", "min_obs_dist", "alive", "goal"):
            np.testing.assert_array_equal(getattr(back, name), getattr(tr, name))
        assert back.modes is None
        rows = list(csv.reader(save_trajectory_csv(tr, tmp_path / "tr.csv").open()))
        assert tuple(rows[0]) == CSV_COLUMNS
        assert len(rows) == 1 + 6 * 3
        last = rows[-1]
        assert int(last[0]) == 5 and int(last[2]) == 2
        assert float(last[4]) == pytest.approx(tr.p[5, 2, 0], rel=1e-5)
    finally:
        env.close()


def test_load_trajectory_rejects_other_files(tmp_path: Path) -> None:
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(ValueError, match="missing"):
        load_trajectory_npz(tmp_path / "other.npz")
    with pytest.raises(ValueError, match="cannot read"):
        load_trajectory_npz(tmp_path / "absent.npz")
