"""Initial conditions: spawn layouts and validated custom scenes.

Layouts:
    * ``"circle"`` (default): group centres evenly spaced on a circle of radius R,
      group 0 at (-R, 0); each goal is the antipode of its group's centre, so every
      group crosses the centre. With one group: start (-R, 0), goal (R, 0).
    * ``"line"``: group centres stacked along x = -R, goals mirrored on x = +R
      (parallel lanes, no crossing).

Robots of a group sit on a randomly shifted and rotated hexagonal lattice around
the centre, with jitter, so that no two robots are closer than ``spawn_spacing``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from segswarm.config import SegregationConfig

# Lattice pitch and jitter, in units of spawn_spacing: pitch - 2*jitter = 1, so no
# two robots are ever closer than spawn_spacing.
_PITCH = 1.25
_JITTER = 0.125


@dataclass(frozen=True)
class Scene:
    """Initial condition of one episode.

    Attributes:
        positions: (n, 2) robot positions, m.
        groups: (n,) group of each robot.
        goals: (n_groups, 2) goal of each group, m.
    """

    positions: np.ndarray
    groups: np.ndarray
    goals: np.ndarray


def group_disc_radius(robots_per_group: int, spacing: float) -> float:
    """Upper bound of the radius of one group's spawn disc, m."""
    pitch = _PITCH * spacing
    # A hexagonal cell has area pitch^2*sqrt(3)/2; one extra pitch covers the
    # boundary cells and the random shift of the lattice.
    return pitch * (math.sqrt(robots_per_group * math.sqrt(3) / (2 * math.pi)) + 1.0)


def default_spawn_radius(cfg: SegregationConfig) -> float:
    """R: just large enough that neighbouring group discs don't touch, >= 4 m."""
    rho = group_disc_radius(cfg.robots_per_group, cfg.spawn_spacing)
    gap = cfg.spawn_spacing
    if cfg.layout == "line" or cfg.n_groups == 1:
        return max(4.0, rho + gap)
    return max(4.0, (rho + gap / 2) / math.sin(math.pi / cfg.n_groups))


def _lattice(count: int, spacing: float, rng: np.random.Generator) -> np.ndarray:
    pitch = _PITCH * spacing
    half = math.ceil(math.sqrt(count)) + 2
    i, j = np.meshgrid(np.arange(-half, half + 1), np.arange(-half, half + 1))
    pts = np.stack([i + 0.5 * j, j * math.sqrt(3) / 2], axis=-1).reshape(-1, 2) * pitch
    pts = pts + rng.uniform(-0.5, 0.5, size=2) * pitch
    theta = rng.uniform(0, 2 * math.pi)
    c, s = math.cos(theta), math.sin(theta)
    pts = pts @ np.array([[c, s], [-s, c]])
    order = np.argsort(np.einsum("ij,ij->i", pts, pts), kind="stable")
    chosen = pts[order[:count]]
    ang = rng.uniform(0, 2 * math.pi, size=count)
    rad = _JITTER * spacing * np.sqrt(rng.uniform(0, 1, size=count))
    return chosen + np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)


def layout_centres(cfg: SegregationConfig) -> tuple[np.ndarray, np.ndarray]:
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


def spawn(cfg: SegregationConfig, rng: np.random.Generator) -> Scene:
    """Random initial condition of the configured layout; robot i in group i // r."""
    centres, goals = layout_centres(cfg)
    r = cfg.robots_per_group
    pos = np.concatenate(
        [centres[g] + _lattice(r, cfg.spawn_spacing, rng) for g in range(cfg.n_groups)]
    )
    groups = np.repeat(np.arange(cfg.n_groups), r)
    return Scene(positions=pos, groups=groups, goals=goals)


def _as_array(name: str, value: Any, shape: tuple[int, ...], kind: str) -> np.ndarray:
    try:
        arr = np.asarray(value)
    except Exception as exc:  # ragged lists and the like
        raise TypeError(f"options[{name!r}] must be an array of shape {shape}") from exc
    if arr.shape != shape:
        raise ValueError(f"options[{name!r}] must have shape {shape}: got {arr.shape}")
    if kind == "float":
        if (
            not (
                np.issubdtype(arr.dtype, np.floating)
                or np.issubdtype(arr.dtype, np.integer)
            )
            or arr.dtype == bool
        ):
            raise TypeError(
                f"options[{name!r}] must hold real numbers: got {arr.dtype}"
            )
        arr = arr.astype(np.float64)
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"options[{name!r}] must be finite (no NaN or inf)")
    else:
        if not np.issubdtype(arr.dtype, np.integer) or arr.dtype == bool:
            raise TypeError(f"options[{name!r}] must hold ints: got {arr.dtype}")
        arr = arr.astype(np.int64)
    return arr


RESET_OPTIONS = ("positions", "groups", "goals", "learner_robots")


class UnknownOptionWarning(UserWarning):
    """A ``reset`` option key segswarm does not know (a typo?)."""


def scene_from_options(
    cfg: SegregationConfig, options: dict[str, Any], rng: np.random.Generator
) -> tuple[Scene, np.ndarray | None]:
    """Build a scene from ``reset`` options, filling gaps from the layout.

    Returns:
        The scene and the learner robot indices if ``learner_robots`` was given.

    Raises:
        TypeError, ValueError: naming the option and the valid shape or range.
    """
    for key in options:
        if key not in RESET_OPTIONS:
            # A warning, not an error: PettingZoo's own API checker passes junk
            # options and expects reset to accept them. Make it strict with
            # warnings.simplefilter("error", UnknownOptionWarning).
            warnings.warn(
                f"unknown reset option {key!r} ignored (valid: "
                f"{', '.join(RESET_OPTIONS)})",
                UnknownOptionWarning,
                stacklevel=3,
            )
    n, m = cfg.n_robots, cfg.n_groups
    base = spawn(cfg, rng)
    pos, groups, goals = base.positions, base.groups, base.goals
    if options.get("positions") is not None:
        pos = _as_array("positions", options["positions"], (n, 2), "float")
        d = np.sqrt(((pos[:, None] - pos[None]) ** 2).sum(-1))
        np.fill_diagonal(d, np.inf)
        if d.min() < 2 * cfg.robot_radius:
            i, j = np.unravel_index(np.argmin(d), d.shape)
            raise ValueError(
                f"options['positions']: robots {i} and {j} overlap (distance "
                f"{d[i, j]:.4g} < 2*robot_radius={2 * cfg.robot_radius:g})"
            )
    if options.get("groups") is not None:
        groups = _as_array("groups", options["groups"], (n,), "int")
        if groups.min() < 0 or groups.max() >= m:
            raise ValueError(
                f"options['groups'] must be ints in [0, {m}): got "
                f"min {groups.min()}, max {groups.max()}"
            )
        counts = np.bincount(groups, minlength=m)
        if not np.all(counts == cfg.robots_per_group):
            raise ValueError(
                f"options['groups'] must give every group robots_per_group="
                f"{cfg.robots_per_group} robots: counts {counts.tolist()}"
            )
    if options.get("goals") is not None:
        goals = _as_array("goals", options["goals"], (m, 2), "float")
    learners = None
    if options.get("learner_robots") is not None:
        k = cfg.num_learners
        learners = _as_array("learner_robots", options["learner_robots"], (k,), "int")
        if k and (learners.min() < 0 or learners.max() >= n):
            raise ValueError(f"options['learner_robots'] must be indices in [0, {n})")
        if len(set(learners.tolist())) != k:
            raise ValueError("options['learner_robots'] must be distinct robots")
    return Scene(positions=pos, groups=groups, goals=goals), learners


def place_learners(
    cfg: SegregationConfig, groups: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """Robots the learners take: a group per learner, then a robot of that group."""
    k, m = cfg.num_learners, cfg.n_groups
    if k == cfg.n_robots:
        return np.arange(k)
    if cfg.learner_groups is not None:
        want = np.asarray(cfg.learner_groups, dtype=np.int64)
    elif cfg.learner_placement == "one-per-group":
        want = np.arange(k) % m
    elif cfg.learner_placement == "one-group":
        want = np.full(k, rng.integers(m))
    else:
        # The paper: a random group, then a random robot of it. Drawing groups
        # in proportion to their free robots keeps distinct robots always possible.
        want = np.empty(k, dtype=np.int64)
        free = np.bincount(groups, minlength=m).astype(np.float64)
        for a in range(k):
            g = int(rng.choice(m, p=free / free.sum()))
            want[a] = g
            free[g] -= 1
    chosen = np.empty(k, dtype=np.int64)
    taken = np.zeros(groups.shape[0], dtype=bool)
    for a in range(k):
        members = np.flatnonzero((groups == want[a]) & ~taken)
        chosen[a] = members[rng.integers(members.shape[0])]
        taken[chosen[a]] = True
    return chosen
