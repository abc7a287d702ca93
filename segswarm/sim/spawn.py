"""Initial conditions: spawn layouts and validated custom scenes.

Layouts:
    * ``"circle"`` (default): group centres evenly spaced on a circle of radius R,
      group 0 at (-R, 0); each goal is the antipode of its group's centre, so every
      group crosses the centre. With one group: start (-R, 0), goal (R, 0).
    * ``"line"``: group centres stacked along x = -R, goals mirrored on x = +R
      (parallel lanes, no crossing).

Robots of a group sit on a randomly shifted and rotated hexagonal lattice around
the centre, with jitter, so that no two robots of a group are closer than
``spawn_spacing``; each group stays inside a disc of radius
:func:`group_disc_radius` around its centre, and the layouts keep these discs at
least ``spawn_spacing`` apart, so no two robots at all are closer than that. A
``spawn_radius`` too small for that (circle layout) is an error, raised by
:func:`spawn` before anything is drawn: moving the groups silently would change
the layout asked for. :func:`min_spawn_radius` is the smallest valid value.

Custom scenes (``reset`` options) are validated by :func:`scene_from_options`:
positions within ``MAX_COORDINATE`` of the origin (the world's working range)
and no two robots closer than ``2 * robot_radius``, checked with a KD-tree in
O(n log n).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from scipy.spatial import cKDTree

from segswarm.sim.layout import (
    _JITTER,
    _PITCH,
    LayoutConfig,
    check_spawn_radius,
)

# Re-exported: the layout geometry lived here before it moved to layout.py.
from segswarm.sim.layout import default_spawn_radius as default_spawn_radius
from segswarm.sim.layout import group_disc_radius as group_disc_radius
from segswarm.sim.layout import layout_centres as layout_centres
from segswarm.sim.layout import min_spawn_radius as min_spawn_radius
from segswarm.sim.maps import map_centres, resolve_map
from segswarm.sim.obstacles import obstacle_distance
from segswarm.sim.world import MAX_COORDINATE


class SpawnConfig(LayoutConfig, Protocol):
    """The fields of the task config that spawning reads (the layout's and more).

    :class:`segswarm.SegregationConfig` has them all; the simulation core names
    them here instead of importing the config, so it depends on nothing above it.
    """

    @property
    def n_robots(self) -> int:
        """Robots in all."""
        ...

    @property
    def num_learners(self) -> int:
        """Learning robots k."""
        ...

    @property
    def learner_groups(self) -> tuple[int, ...] | None:
        """Groups the learners are pinned to, if any."""
        ...

    @property
    def learner_placement(self) -> str:
        """How learners are spread over groups."""
        ...

    @property
    def robot_radius(self) -> float:
        """Disc radius, m."""
        ...

    @property
    def max_robot_radius(self) -> float:
        """The largest robot's disc radius, m (``robot_radius`` if all alike)."""
        ...

    @property
    def group_radii(self) -> tuple[float, ...] | None:
        """Each group's disc radius, m (None: every robot has ``robot_radius``)."""
        ...

    @property
    def radii_by_group(self) -> tuple[float, ...]:
        """Each group's disc radius, m (``robot_radius`` for every group)."""
        ...

    @property
    def map(self) -> str:
        """A built-in map name or a path to a map file."""
        ...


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


def spawn(cfg: SpawnConfig, rng: np.random.Generator) -> Scene:
    """Random initial condition of the configured layout; robot i in group i // r.

    No two robots are closer than ``spawn_spacing``.

    Raises:
        ValueError: ``spawn_radius`` is below :func:`min_spawn_radius` (nothing
            is drawn from ``rng`` then).
    """
    check_spawn_radius(cfg)
    return _spawn(cfg, rng)


def _spawn(cfg: SpawnConfig, rng: np.random.Generator) -> Scene:
    centres, goals = map_centres(resolve_map(cfg), cfg)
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
        if arr.size and np.abs(arr).max() > MAX_COORDINATE:
            raise ValueError(
                f"options[{name!r}] must lie within [-{MAX_COORDINATE:g}, "
                f"{MAX_COORDINATE:g}] m on both axes (the world's range): got "
                f"{arr.flat[np.argmax(np.abs(arr))]:g}"
            )
    else:
        if not np.issubdtype(arr.dtype, np.integer) or arr.dtype == bool:
            raise TypeError(f"options[{name!r}] must hold ints: got {arr.dtype}")
        arr = arr.astype(np.int64)
    return arr


def _check_apart(pos: np.ndarray, limit: float) -> None:
    """Raise ValueError naming the closest pair if two robots are < ``limit`` apart."""
    if pos.shape[0] < 2:
        return
    dist, idx = cKDTree(pos).query(pos, k=2)
    i = int(np.argmin(dist[:, 1]))
    if dist[i, 1] >= limit:
        return
    # Coincident robots may list each other first: the partner is the one not i.
    j = int(idx[i, 1] if idx[i, 1] != i else idx[i, 0])
    raise ValueError(
        f"options['positions']: robots {min(i, j)} and {max(i, j)} overlap "
        f"(distance {dist[i, 1]:.4g} < 2*robot_radius={limit:g})"
    )


def _check_clear_of_obstacles(
    cfg: SpawnConfig, pos: np.ndarray | None, groups: np.ndarray, goals: np.ndarray
) -> None:
    """Raise ValueError if a given robot touches, or a goal lies in, an obstacle.

    Each robot is checked with its own disc (its group's radius); goals with
    the largest robot's, the radius the map's routes are planned for.
    """
    world_map = resolve_map(cfg)
    if world_map.empty:
        return
    hetero = cfg.group_radii is not None
    if pos is not None:
        radii = np.asarray(cfg.radii_by_group, dtype=np.float64)[groups]
        d, k = obstacle_distance(world_map, pos)
        i = int(np.argmin(d - radii))
        if d[i] <= radii[i]:
            own = f"group_radii[{groups[i]}]" if hetero else "robot_radius"
            raise ValueError(
                f"options['positions']: robot {i} touches obstacles[{k[i]}] of map "
                f"{world_map.name!r} (clearance {d[i]:.4g} <= {own}="
                f"{radii[i]:g})"
            )
    d, k = obstacle_distance(world_map, goals)
    g = int(np.argmin(d))
    if d[g] <= cfg.max_robot_radius:
        size = "max(group_radii)" if hetero else "a robot radius"
        raise ValueError(
            f"options['goals']: goal {g} lies in or within {size} of "
            f"obstacles[{k[g]}] of map {world_map.name!r}"
        )


RESET_OPTIONS = ("positions", "groups", "goals", "learner_robots")


class UnknownOptionWarning(UserWarning):
    """A ``reset`` option key segswarm does not know (a typo?)."""


# PettingZoo's API checkers (parallel_api_test, api_test) reset with
# options={"options": 1} to check that reset takes options: accepted silently.
_PROBE = ("options", 1)


def _api_checker_probe(key: str, value: Any) -> bool:
    return key == _PROBE[0] and type(value) is int and value == _PROBE[1]


def scene_from_options(
    cfg: SpawnConfig, options: dict[str, Any], rng: np.random.Generator
) -> tuple[Scene, np.ndarray | None]:
    """Build a scene from ``reset`` options, filling gaps from the layout.

    Returns:
        The scene and the learner robot indices if ``learner_robots`` was given.

    Raises:
        TypeError, ValueError: naming the option and the valid shape or range.
    """
    for key in options:
        if key not in RESET_OPTIONS and not _api_checker_probe(key, options[key]):
            # A warning, not an error: a typo should not crash a long run. Make
            # it strict with warnings.simplefilter("error", UnknownOptionWarning).
            warnings.warn(
                f"unknown reset option {key!r} ignored (valid: "
                f"{', '.join(RESET_OPTIONS)})",
                UnknownOptionWarning,
                stacklevel=3,
            )
    n, m = cfg.n_robots, cfg.n_groups
    given = options.get("positions") is not None
    # The layout is drawn even under custom positions (its goals may be used,
    # and the draws keep the generator's sequence the same either way); its
    # spawn_radius only has to be valid when its positions are.
    base = _spawn(cfg, rng) if given else spawn(cfg, rng)
    pos, groups, goals = base.positions, base.groups, base.goals
    if given:
        pos = _as_array("positions", options["positions"], (n, 2), "float")
        _check_apart(pos, 2 * cfg.max_robot_radius)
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
    _check_clear_of_obstacles(cfg, pos if given else None, groups, goals)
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
    cfg: SpawnConfig, groups: np.ndarray, rng: np.random.Generator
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
