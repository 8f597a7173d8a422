"""Headless rendering of ``urban_formation_v1``: a top view (x–y) above a side view (x–z).

Everything is rasterised with numpy into a ``uint8`` (H, W, 3) image, so ``rgb_array`` works
with no display, no X server and no OpenGL. The static part of the picture — map, buildings,
trees, meshes (as their bounding boxes), the global path, start and goal — is drawn once into
a cached background; each frame copies it and draws the moving parts on top: dynamic
obstacles, the follower UAVs (a colour each, a black cross once terminated), the virtual
leader (red diamond) and its local target (magenta dot).

``human`` mode shows the same image in a matplotlib window (:class:`HumanViewer`); it needs a
display, and without one the environment warns and renders nothing.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from uav_env.config import RenderConfig

if TYPE_CHECKING:
    from uav_env.guidance.mission import Mission
    from uav_env.scenario.scene import Scene

FloatArray = npt.NDArray[np.float64]
ImageArray = npt.NDArray[np.uint8]

# RGB colours (0–255)
_BACKGROUND = (250, 250, 247)
_SEPARATOR = (120, 120, 120)
_BUILDING_LOW = (190, 190, 195)
_BUILDING_HIGH = (95, 95, 105)
_TREE = (90, 160, 90)
_MESH = (150, 140, 170)
_DYNAMIC = (235, 140, 40)
_PATH = (40, 100, 220)
_START = (40, 170, 60)
_GOAL = (210, 40, 40)
_LEADER = (220, 30, 30)
_TARGET = (200, 0, 200)
_DEAD = (20, 20, 20)
# tab10
_UAV_COLOURS = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (148, 103, 189), (140, 86, 75),
    (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207), (214, 39, 40),
)  # fmt: skip


class _Panel:
    """Maps two world axes onto a pixel rectangle of the image (row 0 at the top)."""

    def __init__(
        self, axes: tuple[int, int], lo: FloatArray, hi: FloatArray, row0: int, width: int
    ) -> None:
        self.axes = axes
        self.lo = np.array([lo[axes[0]], lo[axes[1]]], dtype=np.float64)
        self.hi = np.array([hi[axes[0]], hi[axes[1]]], dtype=np.float64)
        extent = self.hi - self.lo
        self.width = width
        self.height = max(round(width * extent[1] / extent[0]), 8)
        self.row0 = row0
        self.px_per_m = (width - 1) / extent[0]
        self.py_per_m = (self.height - 1) / extent[1]

    def to_px(self, points: FloatArray) -> FloatArray:
        """(M, 3) world points -> (M, 2) float (column, row) image coordinates."""
        a = (points[:, self.axes[0]] - self.lo[0]) * self.px_per_m
        b = (self.hi[1] - points[:, self.axes[1]]) * self.py_per_m + self.row0
        return np.stack([a, b], axis=1)

    def metres_to_px(self, r: float) -> float:
        return r * self.px_per_m


def _fill_rect(
    img: ImageArray,
    c0: float,
    r0: float,
    c1: float,
    r1: float,
    colour: tuple[int, int, int],
    alpha: float = 1.0,
) -> None:
    """Fill the pixel rectangle spanned by two corners (clipped to the image)."""
    h, w = img.shape[:2]
    a0, a1 = sorted((c0, c1))
    b0, b1 = sorted((r0, r1))
    i0, i1 = max(math.floor(b0), 0), min(math.ceil(b1) + 1, h)
    j0, j1 = max(math.floor(a0), 0), min(math.ceil(a1) + 1, w)
    if i0 >= i1 or j0 >= j1:
        return
    region = img[i0:i1, j0:j1]
    if alpha >= 1.0:
        region[...] = colour
    else:
        region[...] = (1 - alpha) * region + alpha * np.asarray(colour, dtype=np.float64)


def _fill_disc(
    img: ImageArray, c: float, r: float, radius: float, colour: tuple[int, int, int]
) -> None:
    """Fill a disc of ``radius`` px centred at column ``c``, row ``r``."""
    h, w = img.shape[:2]
    i0, i1 = max(int(r - radius), 0), min(int(r + radius) + 2, h)
    j0, j1 = max(int(c - radius), 0), min(int(c + radius) + 2, w)
    if i0 >= i1 or j0 >= j1:
        return
    ii, jj = np.ogrid[i0:i1, j0:j1]
    mask = (ii - r) ** 2 + (jj - c) ** 2 <= radius * radius
    img[i0:i1, j0:j1][mask] = colour


def _fill_polygon(img: ImageArray, corners: FloatArray, colour: tuple[int, int, int]) -> None:
    """Fill a convex polygon given by (M, 2) (column, row) corners."""
    from matplotlib.path import Path as MplPath

    h, w = img.shape[:2]
    j0, i0 = np.maximum(np.floor(corners.min(axis=0)).astype(int), 0)
    j1, i1 = np.minimum(np.ceil(corners.max(axis=0)).astype(int) + 1, (w, h))
    if i0 >= i1 or j0 >= j1:
        return
    jj, ii = np.meshgrid(np.arange(j0, j1), np.arange(i0, i1))
    pts = np.stack([jj.ravel(), ii.ravel()], axis=1).astype(np.float64)
    inside = MplPath(corners).contains_points(pts, radius=0.5).reshape(ii.shape)
    img[i0:i1, j0:j1][inside] = colour


def _draw_polyline(
    img: ImageArray, px: FloatArray, colour: tuple[int, int, int], half_width: int
) -> None:
    """Draw a polyline through (M, 2) (column, row) points, ``half_width`` px thick."""
    if len(px) < 2:
        return
    h, w = img.shape[:2]
    seg = np.diff(px, axis=0)
    n = np.maximum(np.ceil(np.abs(seg).max(axis=1) * 2).astype(int), 1)
    pts = [px[:-1][k] + seg[k] * np.linspace(0, 1, n[k] + 1)[:, None] for k in range(len(seg))]
    allp = np.rint(np.concatenate(pts)).astype(int)
    for di in range(-half_width, half_width + 1):
        for dj in range(-half_width, half_width + 1):
            rr, cc = allp[:, 1] + di, allp[:, 0] + dj
            ok = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
            img[rr[ok], cc[ok]] = colour


def _draw_cross(
    img: ImageArray, c: float, r: float, size: float, colour: tuple[int, int, int]
) -> None:
    pts1 = np.array([[c - size, r - size], [c + size, r + size]])
    pts2 = np.array([[c - size, r + size], [c + size, r - size]])
    _draw_polyline(img, pts1, colour, 1)
    _draw_polyline(img, pts2, colour, 1)


def _lerp(a: tuple[int, int, int], b: tuple[int, int, int], t: float) -> tuple[int, int, int]:
    t = min(max(t, 0.0), 1.0)
    return (
        int(a[0] + (b[0] - a[0]) * t),
        int(a[1] + (b[1] - a[1]) * t),
        int(a[2] + (b[2] - a[2]) * t),
    )


class Renderer:
    """Draws frames of one scene; the static background is rasterised once.

    Args:
        scene: the scene (bounds, static shapes, dynamic obstacle kinds).
        path: (K, 3) global path, m.
        static_aabbs: (len(scene.static), 2, 3) bounding boxes of the static obstacles, m
            (used for meshes, whose exact outline is not drawn).
        config: image size and markers.
    """

    def __init__(
        self,
        scene: Scene,
        path: FloatArray,
        static_aabbs: FloatArray,
        config: RenderConfig | None = None,
    ) -> None:
        self.scene = scene
        self.config = config if config is not None else RenderConfig()
        self.path = np.asarray(path, dtype=np.float64)
        self.static_aabbs = np.asarray(static_aabbs, dtype=np.float64)
        lo = np.asarray(scene.bounds_min, dtype=np.float64)
        hi = np.asarray(scene.bounds_max, dtype=np.float64)
        w = self.config.width
        self.panels = [_Panel((0, 1), lo, hi, 0, w)]
        if self.config.side_view:
            top = self.panels[0]
            self.panels.append(_Panel((0, 2), lo, hi, top.height + 3, w))
        self.height = self.panels[-1].row0 + self.panels[-1].height
        self._background: ImageArray | None = None

    @property
    def shape(self) -> tuple[int, int, int]:
        """(H, W, 3) of every frame."""
        return (self.height, self.config.width, 3)

    # --- static background ------------------------------------------------------------------

    def _draw_static(self, img: ImageArray) -> None:
        zmin, zmax = self.scene.bounds_min[2], self.scene.bounds_max[2]
        zr = max(zmax - zmin, 1e-9)
        order = sorted(
            range(len(self.scene.static)), key=lambda i: float(self.static_aabbs[i, 1, 2])
        )
        for idx in order:
            shape = self.scene.static[idx]
            aabb = self.static_aabbs[idx]
            top_t = (float(aabb[1, 2]) - zmin) / zr
            for panel in self.panels:
                if shape.kind == "box":
                    colour = _lerp(_BUILDING_LOW, _BUILDING_HIGH, top_t)
                    if panel.axes == (0, 1):
                        hx, hy = 0.5 * shape.size[0], 0.5 * shape.size[1]
                        c, s = math.cos(shape.yaw), math.sin(shape.yaw)
                        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
                        xy = local @ np.array([[c, s], [-s, c]]) + np.asarray(shape.center[:2])
                        pts = np.column_stack([xy, np.zeros(4)])
                        _fill_polygon(img, panel.to_px(pts), colour)
                        continue
                    self._fill_aabb(img, panel, aabb, colour, alpha=0.8)
                elif shape.kind == "cylinder":
                    if panel.axes == (0, 1):
                        (c, r), rad = panel.to_px(np.asarray([shape.center]))[0], shape.radius
                        _fill_disc(img, c, r, max(panel.metres_to_px(rad), 1.0), _TREE)
                    else:
                        self._fill_aabb(img, panel, aabb, _TREE, alpha=0.8)
                else:
                    self._fill_aabb(img, panel, aabb, _MESH, alpha=0.8)
        for panel in self.panels:
            path_px = panel.to_px(self.path)
            _draw_polyline(img, path_px, _PATH, self.config.path_px)
            marker = max(float(self.config.min_marker_px) + 1.0, panel.metres_to_px(1.0))
            for point, colour in ((self.scene.start, _START), (self.scene.goal, _GOAL)):
                c, r = panel.to_px(np.asarray([point], dtype=np.float64))[0]
                _fill_disc(img, c, r, marker, colour)
        # separator between the panels
        for panel in self.panels[1:]:
            img[panel.row0 - 3 : panel.row0] = _SEPARATOR

    @staticmethod
    def _fill_aabb(
        img: ImageArray,
        panel: _Panel,
        aabb: FloatArray,
        colour: tuple[int, int, int],
        alpha: float = 1.0,
    ) -> None:
        corners = panel.to_px(aabb)
        _fill_rect(img, corners[0, 0], corners[0, 1], corners[1, 0], corners[1, 1], colour, alpha)

    def background(self) -> ImageArray:
        """The cached (H, W, 3) static background (do not modify)."""
        if self._background is None:
            img = np.empty(self.shape, dtype=np.uint8)
            img[...] = _BACKGROUND
            self._draw_static(img)
            self._background = img
        return self._background

    # --- frames -----------------------------------------------------------------------------

    def frame(
        self,
        uav_p: FloatArray,
        alive: npt.NDArray[np.bool_],
        leader_p: FloatArray,
        local_target: FloatArray,
        dynamic_aabbs: FloatArray,
    ) -> ImageArray:
        """Draw one frame.

        Args:
            uav_p: (N, 3) follower positions, m.
            alive: (N,) whether each follower is still flying.
            leader_p: (3,) virtual leader position, m.
            local_target: (3,) the leader's local target, m.
            dynamic_aabbs: (D, 2, 3) current bounding boxes of the dynamic obstacles, m.

        Returns:
            (H, W, 3) uint8 image, a new array.
        """
        img = self.background().copy()
        for k, dyn in enumerate(self.scene.dynamic):
            aabb = dynamic_aabbs[k]
            for panel in self.panels:
                if dyn.shape.kind == "cylinder" and panel.axes == (0, 1):
                    centre = 0.5 * (aabb[0] + aabb[1])
                    c, r = panel.to_px(centre[None, :])[0]
                    rad = panel.metres_to_px(0.5 * float(aabb[1, 0] - aabb[0, 0]))
                    _fill_disc(img, c, r, max(rad, 1.0), _DYNAMIC)
                else:
                    self._fill_aabb(img, panel, aabb, _DYNAMIC)
        for panel in self.panels:
            rad = max(panel.metres_to_px(self.config.uav_radius), self.config.min_marker_px)
            c, r = panel.to_px(np.asarray([local_target], dtype=np.float64))[0]
            _fill_disc(img, c, r, max(rad * 0.6, 1.5), _TARGET)
            lc, lr = panel.to_px(np.asarray([leader_p], dtype=np.float64))[0]
            diamond = np.array([[lc, lr - 1.6 * rad], [lc + 1.6 * rad, lr],
                                [lc, lr + 1.6 * rad], [lc - 1.6 * rad, lr]])  # fmt: skip
            _fill_polygon(img, diamond, _LEADER)
            px = panel.to_px(np.asarray(uav_p, dtype=np.float64))
            for i in range(len(px)):
                if alive[i]:
                    _fill_disc(img, px[i, 0], px[i, 1], rad, _UAV_COLOURS[i % len(_UAV_COLOURS)])
                else:
                    _draw_cross(img, px[i, 0], px[i, 1], rad, _DEAD)
        return img


def display_available() -> bool:
    """Whether a window can be opened (an X/Wayland display, or macOS / Windows)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class HumanViewer:
    """A matplotlib window showing frames (``render_mode="human"``).

    Raises:
        RuntimeError: no display is available (see :func:`display_available`).
    """

    def __init__(self, title: str = "urban_formation_v1") -> None:
        if not display_available():
            raise RuntimeError("render_mode='human' needs a display (DISPLAY is not set)")
        import matplotlib.pyplot as plt

        self._plt = plt
        self._fig: Any = None
        self._im: Any = None
        self._title = title

    def show(self, frame: ImageArray, fps: float) -> None:
        """Show ``frame`` and pause for one frame period."""
        plt = self._plt
        if self._fig is None or not plt.fignum_exists(self._fig.number):
            self._fig = plt.figure(self._title)
            ax = self._fig.add_axes((0, 0, 1, 1))
            ax.set_axis_off()
            self._im = ax.imshow(frame)
            plt.show(block=False)
        else:
            self._im.set_data(frame)
        self._fig.canvas.draw_idle()
        plt.pause(1.0 / max(fps, 1e-3))

    def close(self) -> None:
        """Close the window (idempotent)."""
        if self._fig is not None:
            self._plt.close(self._fig)
            self._fig = None


class EnvView:
    """The env's view: a :class:`Renderer` per mission (rebuilt when the mission changes) and,
    for ``render_mode="human"``, the window.

    Args:
        config: image size and markers.
        title: the window title.
    """

    def __init__(self, config: RenderConfig, title: str) -> None:
        self.config = config
        self.title = title
        self._renderer: Renderer | None = None
        self._key = ""
        self._viewer: HumanViewer | None = None
        self._warned_display = False

    def frame(
        self,
        mission: Mission,
        p: FloatArray,
        alive: npt.NDArray[np.bool_],
        leader_p: FloatArray,
        local_target: FloatArray,
    ) -> ImageArray:
        """The (H, W, 3) uint8 image of the current state of ``mission``."""
        n_static = len(mission.scene.static)
        aabbs = mission.world.obstacle_aabbs()
        if self._renderer is None or self._key != mission.key:
            self._renderer = Renderer(mission.scene, mission.path, aabbs[:n_static], self.config)
            self._key = mission.key
        return self._renderer.frame(p, alive, leader_p, local_target, aabbs[n_static:])

    def show(self, frame: ImageArray, fps: float) -> bool:
        """Show ``frame`` in the window; without a display, warn once and return False."""
        if not display_available():
            if not self._warned_display:
                warnings.warn(
                    "render_mode='human' needs a display (DISPLAY is not set); nothing is "
                    "shown — use render_mode='rgb_array' headless",
                    stacklevel=3,
                )
                self._warned_display = True
            return False
        if self._viewer is None:
            self._viewer = HumanViewer(self.title)
        self._viewer.show(frame, fps)
        return True

    def close(self) -> None:
        """Close the window (idempotent)."""
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_viewer"] = None  # a window does not travel to another process
        return state


__all__ = ["EnvView", "HumanViewer", "Renderer", "display_available"]
