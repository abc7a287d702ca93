"""Layout geometry: group spawn discs, the layout radius, group centres and goals.

Split from :mod:`segswarm.sim.spawn` so that maps (:mod:`segswarm.sim.maps`) can
place their groups the way the layouts do; :mod:`segswarm.sim.spawn` re-exports
every name.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np


class LayoutConfig(Protocol):
    """The fields of the task config that the layouts read."""

    @property
    def n_groups(self) -> int:
        """Groups m."""
        ...

    @property
    def robots_per_group(self) -> int:
        """Robots in each group."""
        ...

    @property
    def layout(self) -> str:
        """``"circle"`` or ``"line"``."""
        ...

    @property
    def spawn_radius(self) -> float | None:
        """Layout radius, m (None: derived)."""
        ...

    @property
    def spawn_spacing(self) -> float:
        """Least distance between robots at t = 0, m."""
        ...


# Lattice pitch and jitter, in units of spawn_spacing: pitch - 2*jitter = 1, so no
# two robots are ever closer than spawn_spacing.
_PITCH = 1.25
_JITTER = 0.125


def group_disc_radius(robots_per_group: int, spacing: float) -> float:
    """Upper bound of the radius of one group's spawn disc, m."""
    pitch = _PITCH * spacing
    # A hexagonal cell has area pitch^2*sqrt(3)/2; one extra pitch covers the
    # boundary cells and the random shift of the lattice.
    return pitch * (math.sqrt(robots_per_group * math.sqrt(3) / (2 * math.pi)) + 1.0)


def min_spawn_radius(cfg: LayoutConfig) -> float:
    """Smallest ``spawn_radius`` that keeps group discs ``spawn_spacing`` apart, m.

    Circle layout: neighbouring centres are ``2 R sin(pi / n_groups)`` apart and
    must be at least two disc radii plus the spacing. With one group, or in the
    line layout (groups stacked a disc apart whatever R), any R > 0 is valid: 0.
    """
    if cfg.layout == "line" or cfg.n_groups == 1:
        return 0.0
    rho = group_disc_radius(cfg.robots_per_group, cfg.spawn_spacing)
    return (rho + cfg.spawn_spacing / 2) / math.sin(math.pi / cfg.n_groups)


def default_spawn_radius(cfg: LayoutConfig) -> float:
    """R: just large enough that neighbouring group discs don't touch, >= 4 m."""
    rho = group_disc_radius(cfg.robots_per_group, cfg.spawn_spacing)
    if cfg.layout == "line" or cfg.n_groups == 1:
        return max(4.0, rho + cfg.spawn_spacing)
    return max(4.0, min_spawn_radius(cfg))


def _round_up(x: float, digits: int = 6) -> float:
    """``x`` rounded up to ``digits`` significant digits (safe to copy back)."""
    if x <= 0.0:
        return x
    scale = 10.0 ** (digits - 1 - math.floor(math.log10(x)))
    return math.ceil(x * scale) / scale


def check_spawn_radius(cfg: LayoutConfig) -> None:
    """Raise ValueError if ``spawn_radius`` would make groups spawn overlapping."""
    low = min_spawn_radius(cfg)
    if cfg.spawn_radius is not None and cfg.spawn_radius < low:
        raise ValueError(
            f"spawn_radius={cfg.spawn_radius:g} m is too small for {cfg.n_groups} "
            f"groups of robots_per_group={cfg.robots_per_group} at spawn_spacing="
            f"{cfg.spawn_spacing:g}: neighbouring groups would spawn overlapping. "
            f"The smallest valid spawn_radius is {_round_up(low):g} m (None "
            f"picks {_round_up(default_spawn_radius(cfg)):g} m)"
        )


def layout_centres(cfg: LayoutConfig) -> tuple[np.ndarray, np.ndarray]:
    """Group centres and goals, each (n_groups, 2), of the configured layout."""
    radius = (
        cfg.spawn_radius if cfg.spawn_radius is not None else default_spawn_radius(cfg)
    )
    m = cfg.n_groups
    if cfg.layout == "circle":
        ang = math.pi + 2 * math.pi * np.arange(m) / m
        centres = radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        return centres, -centres
    rho = group_disc_radius(cfg.robots_per_group, cfg.spawn_spacing)
    pitch = 2 * rho + cfg.spawn_spacing
    y = (np.arange(m) - (m - 1) / 2) * pitch
    centres = np.stack([np.full(m, -radius), y], axis=1)
    goals = np.stack([np.full(m, radius), y], axis=1)
    return centres, goals
