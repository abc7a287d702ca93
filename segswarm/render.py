"""Rendering in the look of the paper's Figure 2 (pygame, optional, read-only).

Groups are drawn in distinct colours, learners in black, each group's goal as a
square in its colour, the learners' sensing regions (σ1 disc, σ2 ring, sector
lines) shaded, and the step counter in a corner. ``rgb_array`` works headless;
``human`` opens a window. pygame is imported lazily: install ``segswarm[render]``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from segswarm._validate import check_float
from segswarm.config import SegregationConfig
from segswarm.sim.maps import map_centres, resolve_map
from segswarm.sim.obstacles import Circle, Map, Polygon
from segswarm.sim.spawn import group_disc_radius, layout_centres

# What write_gif writes, and so what ``segswarm demo --out`` must end in.
GIF_SUFFIX = ".gif"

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

    def draw(self, snap: dict[str, Any]) -> np.ndarray | None:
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
    if len(frames) == 0:
        raise ValueError("frames must hold at least one frame: got none")
    shapes = {np.shape(f) for f in frames}
    if len(shapes) != 1 or len(next(iter(shapes))) != 3:
        raise ValueError(
            f"frames must be (H, W, 3) arrays of one shape: got shapes {sorted(shapes)}"
        )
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
