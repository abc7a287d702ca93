"""Rendering in the look of the paper's Figure 2 (pygame, optional, read-only).

Groups are drawn in distinct colours, learners in black, each group's goal as a
square in its colour, the learners' sensing regions (σ1 disc, σ2 ring, sector
lines) shaded, and the step counter in a corner. ``rgb_array`` works headless;
``human`` opens a window. pygame is imported lazily: install ``segswarm[render]``.

An :class:`Overlay` adds what a demo shows on top: a ring around every learner's
robot (kept after it finished, when the robot is drawn in its group's colour),
text lines (outcomes) under the step counter, and a legend.
:func:`write_frames` writes frames by the output's suffix: ``.gif``, ``.mp4``
(needs ``imageio-ffmpeg``) or ``.png`` (a strip of evenly spaced frames).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from segswarm._validate import check_float
from segswarm.config import SegregationConfig
from segswarm.sim.maps import map_centres, resolve_map
from segswarm.sim.obstacles import Circle, Map, Polygon
from segswarm.sim.spawn import group_disc_radius, layout_centres

# What write_gif writes.
GIF_SUFFIX = ".gif"
# What write_frames writes, by the output's suffix (``segswarm demo --out``).
OUT_SUFFIXES = (".gif", ".mp4", ".png")
# Frames in a .png strip.
STRIP_FRAMES = 6

PALETTE = (
    (46, 160, 67),  # green
    (214, 39, 40),  # red
    (31, 119, 180),  # blue
    (255, 187, 0),  # yellow
    (148, 103, 189),  # purple
    (255, 127, 14),  # orange
    (23, 190, 207),  # cyan
    (227, 119, 194),  # pink
    (140, 86, 75),  # brown
    (127, 127, 127),  # grey
)


def group_colour(g: int) -> tuple[int, int, int]:
    """Colour of group g (cycled, shaded darker every full cycle)."""
    base = PALETTE[g % len(PALETTE)]
    shade = 0.75 ** (g // len(PALETTE))
    return (int(base[0] * shade), int(base[1] * shade), int(base[2] * shade))


@dataclass(frozen=True)
class Overlay:
    """What a demo draws over a snapshot.

    Attributes:
        marked: Robots ringed as learners (finished learners included).
        notes: Text lines under the step counter (e.g. each learner's outcome).
        legend: Draw the legend (groups, goals, learner, sensor rings).
    """

    marked: Sequence[int] = ()
    notes: Sequence[str] = ()
    legend: bool = False


def _import_pygame() -> Any:
    try:
        import pygame
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError(
            "rendering needs pygame: install it with pip install 'segswarm[render]'"
        ) from exc
    return pygame


class Renderer:
    """Draws snapshots of a :class:`segswarm.env.SegregationEnv`.

    Args:
        config: The env's config (fixes the arena extent and sensor geometry).
        mode: ``"rgb_array"`` or ``"human"``.
        fps: Frame rate of the human window.
        size: Frame width and height in pixels.
    """

    def __init__(
        self, config: SegregationConfig, mode: str, fps: int = 10, size: int = 640
    ) -> None:
        self.pygame = _import_pygame()
        self.config = config
        self.mode = mode
        self.fps = fps
        self.size = size
        centres, goals = layout_centres(config)
        rho = group_disc_radius(config.robots_per_group, config.spawn_spacing)
        self.extent = float(np.abs(np.concatenate([centres, goals])).max() + rho + 1.0)
        self.map = resolve_map(config)
        if not self.map.empty:
            self.extent = map_extent(self.map, config, self.extent)
        self.window: Any = None
        self.clock: Any = None
        if mode == "rgb_array":
            # A headless machine has no display; pygame draws onto plain surfaces.
            os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
        self.pygame.font.init()
        self.font = self.pygame.font.Font(None, 22)

    def _px(self, xy: np.ndarray) -> np.ndarray:
        scale = self.size / (2 * self.extent)
        out = np.empty_like(xy, dtype=np.float64)
        out[..., 0] = (xy[..., 0] + self.extent) * scale
        out[..., 1] = (self.extent - xy[..., 1]) * scale
        return out

    def draw(
        self, snap: dict[str, Any], overlay: Overlay | None = None
    ) -> np.ndarray | None:
        """Draw one snapshot; return an (H, W, 3) uint8 array in ``rgb_array``."""
        pg = self.pygame
        cfg = self.config
        scale = self.size / (2 * self.extent)
        surf = pg.Surface((self.size, self.size))
        surf.fill((255, 255, 255))
        if not self.map.empty:
            draw_obstacles(pg, surf, self.map, self._px, scale)
        shade = pg.Surface((self.size, self.size), pg.SRCALPHA)
        for r in snap["learners"]:
            c = self._px(snap["positions"][r])
            pg.draw.circle(shade, (0, 0, 0, 28), c, cfg.r2 * scale)
            pg.draw.circle(shade, (0, 0, 0, 40), c, cfg.r1 * scale)
            for j in range(cfg.n_sectors):
                ang = -math.pi + j * 2 * math.pi / cfg.n_sectors
                end = snap["positions"][r] + cfg.r2 * np.array(
                    [math.cos(ang), math.sin(ang)]
                )
                pg.draw.line(shade, (0, 0, 0, 70), c, self._px(end), 1)
        surf.blit(shade, (0, 0))
        half = max(4.0, 0.25 * scale)
        for g, goal in enumerate(snap["goals"]):
            x, y = self._px(goal)
            pg.draw.rect(
                surf, group_colour(g), pg.Rect(x - half, y - half, 2 * half, 2 * half)
            )
        radii = cfg.radii_by_group  # each group's disc radius
        learners = set(np.asarray(snap["learners"]).tolist())
        for i, (p, g) in enumerate(
            zip(self._px(snap["positions"]), snap["groups"], strict=True)
        ):
            colour = (0, 0, 0) if i in learners else group_colour(int(g))
            pg.draw.circle(surf, colour, p, max(2.0, radii[int(g)] * scale))
        label = self.font.render(f"step {snap['step']}", True, (0, 0, 0))
        surf.blit(label, (8, 8))
        if overlay is not None:
            # Rings and legend discs sized by the largest robot.
            rad = max(2.0, max(radii) * scale)
            self._draw_overlay(surf, snap, overlay, rad)
        if self.mode == "human":
            if self.window is None:
                pg.display.init()
                self.window = pg.display.set_mode((self.size, self.size))
                pg.display.set_caption("segswarm")
                self.clock = pg.time.Clock()
            self.window.blit(surf, (0, 0))
            pg.event.pump()
            pg.display.flip()
            self.clock.tick(self.fps)
            return None
        return np.transpose(pg.surfarray.array3d(surf), (1, 0, 2)).copy()

    def _draw_overlay(
        self, surf: Any, snap: dict[str, Any], overlay: Overlay, rad: float
    ) -> None:
        """Learner rings, note lines and the legend."""
        pg = self.pygame
        pos = self._px(snap["positions"])
        for r in overlay.marked:
            pg.draw.circle(surf, (0, 0, 0), pos[int(r)], rad + 4, 2)
        for i, line in enumerate(overlay.notes):
            surf.blit(self.font.render(line, True, (0, 0, 0)), (8, 28 + 18 * i))
        if overlay.legend:
            self._draw_legend(surf, len(snap["goals"]), rad)

    def _draw_legend(self, surf: Any, n_groups: int, rad: float) -> None:
        """A boxed legend in the bottom-left corner."""
        pg = self.pygame
        rows = ("groups", "goals", "learner", "learner, finished", "sensor r1 / r2")
        line, pad = 18, 6
        w, h = 190, pad * 2 + line * len(rows)
        x0, y0 = 8, self.size - h - 8
        box = pg.Surface((w, h), pg.SRCALPHA)
        box.fill((255, 255, 255, 220))
        surf.blit(box, (x0, y0))
        pg.draw.rect(surf, (120, 120, 120), pg.Rect(x0, y0, w, h), 1)
        r = max(3.0, min(rad, 5.0))
        for i, text in enumerate(rows):
            cy = y0 + pad + line * i + line / 2
            cx = x0 + 14
            if i == 0:
                for g in range(min(n_groups, 4)):
                    pg.draw.circle(surf, group_colour(g), (cx + 8 * g, cy), r)
                cx += 8 * (min(n_groups, 4) - 1)
            elif i == 1:
                pg.draw.rect(surf, group_colour(0), pg.Rect(cx - 4, cy - 4, 8, 8))
            elif i == 2:
                pg.draw.circle(surf, (0, 0, 0), (cx, cy), r)
            elif i == 3:
                pg.draw.circle(surf, group_colour(0), (cx, cy), r)
                pg.draw.circle(surf, (0, 0, 0), (cx, cy), r + 4, 2)
            else:
                pg.draw.circle(surf, (205, 205, 205), (cx, cy), 8)
                pg.draw.circle(surf, (170, 170, 170), (cx, cy), 4)
            label = self.font.render(text, True, (0, 0, 0))
            surf.blit(label, (x0 + 48, cy - label.get_height() / 2))

    def close(self) -> None:
        """Close the window of ``human`` mode."""
        if self.window is not None:
            self.pygame.display.quit()
            self.window = None


def check_gif_path(path: str | os.PathLike[str], name: str = "path") -> str:
    """``path`` as a str if it names a ``.gif`` file (not a directory)."""
    text = os.fspath(path)
    if not isinstance(text, str) or not text.lower().endswith(GIF_SUFFIX):
        raise ValueError(
            f"{name} must end in {GIF_SUFFIX} (segswarm writes animated GIFs; for "
            f"an MP4 convert it, e.g. ffmpeg -i demo.gif demo.mp4): got {text!r}"
        )
    if os.path.isdir(text):
        raise ValueError(f"{name} must be a file path, not a directory: got {text!r}")
    return text


def write_gif(
    frames: Sequence[np.ndarray], path: str | os.PathLike[str], fps: float = 10
) -> None:
    """Write frames to an animated GIF atomically (imageio, ``segswarm[render]``).

    Args:
        frames: At least one (H, W, 3) uint8 frame, all of one shape.
        path: The GIF to write (it must end in ``.gif``).
        fps: Frame rate in [0.01, 100]: a GIF's frame delays are whole 1/100 s,
            at most 655.35 s.
    """
    path = check_gif_path(path)
    fps = check_float("fps", fps, 0.01, 100.0, low_open=False)
    _check_frames(frames)
    try:
        import imageio.v3 as iio
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError(
            "writing GIFs needs imageio: install it with pip install 'segswarm[render]'"
        ) from exc
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = f"{path}.tmp.gif"
    iio.imwrite(tmp, np.stack(frames), extension=".gif", duration=1000 / fps, loop=0)
    os.replace(tmp, path)


OBSTACLE_COLOUR = (90, 90, 90)


def map_extent(world_map: Map, config: SegregationConfig, least: float) -> float:
    """Half the side of a square view holding the map's starts, goals and obstacles."""
    centres, goals = map_centres(world_map, config)
    rho = group_disc_radius(config.robots_per_group, config.spawn_spacing)
    verts, _, radii = world_map.packed
    reach = float(np.abs(np.concatenate([centres, goals])).max() + rho + 1.0)
    if world_map.bounds is not None:
        reach = max(reach, *(abs(b) for b in world_map.bounds))
    else:
        reach = max(reach, float(np.abs(verts).max()) + float(radii.max()))
    return max(least, reach + 0.2)


def draw_obstacles(
    pg: Any, surf: Any, world_map: Map, to_px: Any, scale: float
) -> None:
    """Draw a map's obstacles in grey (discs, capsules, polygons) onto ``surf``.

    ``to_px`` maps (..., 2) metres to pixels and ``scale`` is pixels per metre.
    """
    for ob in world_map.obstacles:
        if isinstance(ob, Circle):
            pg.draw.circle(
                surf, OBSTACLE_COLOUR, to_px(np.array(ob.center)), ob.radius * scale
            )
        elif isinstance(ob, Polygon):
            pts = to_px(np.array(ob.vertices))
            pg.draw.polygon(surf, OBSTACLE_COLOUR, [tuple(p) for p in pts])
        else:
            a, b = to_px(np.array(ob.a)), to_px(np.array(ob.b))
            width = max(1, round(2 * ob.radius * scale))
            pg.draw.line(surf, OBSTACLE_COLOUR, a, b, width)
            for end in (a, b):
                pg.draw.circle(surf, OBSTACLE_COLOUR, end, max(0.5, ob.radius * scale))


def _check_frames(frames: Sequence[np.ndarray]) -> None:
    if len(frames) == 0:
        raise ValueError("frames must hold at least one frame: got none")
    shapes = {np.shape(f) for f in frames}
    if len(shapes) != 1 or len(next(iter(shapes))) != 3:
        raise ValueError(
            f"frames must be (H, W, 3) arrays of one shape: got shapes {sorted(shapes)}"
        )


def check_out_path(path: str | os.PathLike[str], name: str = "path") -> str:
    """``path`` as a str if :func:`write_frames` can write it, else ValueError.

    It must end in ``.gif``, ``.mp4`` or ``.png`` and not be a directory; an
    ``.mp4`` needs the ``imageio-ffmpeg`` package (checked here, before any work).
    """
    text = os.fspath(path)
    suffix = os.path.splitext(text)[1].lower() if isinstance(text, str) else ""
    if suffix not in OUT_SUFFIXES:
        raise ValueError(
            f"{name} must end in {', '.join(OUT_SUFFIXES)} (an animated GIF, an "
            f"MP4 video or a PNG strip of frames): got {text!r}"
        )
    if os.path.isdir(text):
        raise ValueError(f"{name} must be a file path, not a directory: got {text!r}")
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401 - probing the optional encoder
        except ImportError:
            raise ValueError(
                f"{name}: writing .mp4 needs the ffmpeg encoder: pip install "
                f"imageio-ffmpeg (or write a .gif or .png): got {text!r}"
            ) from None
    return text


def strip(frames: Sequence[np.ndarray], count: int = STRIP_FRAMES) -> np.ndarray:
    """Up to ``count`` evenly spaced frames (first and last kept), side by side.

    Each frame is halved (every second pixel) and frames are parted by 4 white
    columns.
    """
    _check_frames(frames)
    idx = np.unique(np.linspace(0, len(frames) - 1, min(count, len(frames))).round())
    tiles = [np.asarray(frames[int(i)])[::2, ::2] for i in idx]
    gap = np.full((tiles[0].shape[0], 4, 3), 255, dtype=np.uint8)
    parts: list[np.ndarray] = []
    for t in tiles:
        parts += [t, gap]
    return np.concatenate(parts[:-1], axis=1).astype(np.uint8)


def write_frames(
    frames: Sequence[np.ndarray], path: str | os.PathLike[str], fps: float = 10
) -> None:
    """Write frames atomically, by ``path``'s suffix (see :func:`check_out_path`).

    ``.gif``: :func:`write_gif`; ``.mp4``: an H.264 video at ``fps`` (frame
    sizes rounded down to even pixels, as the codec needs); ``.png``: the
    :func:`strip` of the frames.
    """
    path = check_out_path(path)
    suffix = os.path.splitext(path)[1].lower()
    if suffix == ".gif":
        write_gif(frames, path, fps=fps)
        return
    fps = check_float("fps", fps, 0.01, 100.0, low_open=False)
    _check_frames(frames)
    import imageio.v3 as iio

    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = f"{path}.tmp{suffix}"
    if suffix == ".png":
        iio.imwrite(tmp, strip(frames), extension=".png")
    else:
        h, w = (np.shape(frames[0])[0] // 2) * 2, (np.shape(frames[0])[1] // 2) * 2
        video = np.stack([np.asarray(f)[:h, :w] for f in frames]).astype(np.uint8)
        iio.imwrite(tmp, video, extension=".mp4", fps=fps, plugin="FFMPEG")
    os.replace(tmp, path)
