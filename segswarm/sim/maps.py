"""Static obstacles: the built-in maps, and maps resolved and checked for a config.

A map is a frozen set of static obstacles plus, optionally, where each group
starts and where its goal is. Three kinds of obstacle, all convex:

* :class:`Circle` -- a disc (``center``, ``radius``);
* :class:`Segment` -- a wall from ``a`` to ``b``, thickened by ``radius`` on
  every side (a capsule; ``radius=0`` is a thin wall);
* :class:`Polygon` -- a convex polygon (``vertices``, stored counter-clockwise).

Geometrically every obstacle is a *rounded convex polygon*: the points within
``radius`` of the convex hull of its vertices (a disc is one vertex, a capsule
two). The signed distance from a point to it (negative inside) is computed by
one compiled kernel, :func:`shape_distance`, used alike by validation, by
spawning, by the world's speculative contact pass and by route planning.

Built-in maps (:data:`BUILTIN_MAPS`) are scaled to the config's arena: the
radius R of the layout (``spawn_radius``, or the derived default), the group
disc radius rho (:func:`segswarm.sim.spawn.group_disc_radius`) and the largest
robot's radius (the doorway's gap and the pillars' spacing grow with it):

* ``"empty"`` -- no obstacles, the configured layout (segswarm 0.1's world);
* ``"doorway"`` -- groups stacked on the left (x = -R), goals mirrored on the
  right; a wall at x = 0 with one gap at y = 0, inside a walled box;
* ``"corridor"`` -- even groups start on the left, odd ones on the right,
  goals on the opposite side: all pass, in opposite directions, through one
  corridor in the middle of a walled box;
* ``"pillars"`` -- the configured layout with 24 round pillars drawn by a fixed
  seed (the same map for every episode) between the starts and the goals;
* ``"cross"`` -- two crossing corridors (a plus-shaped walled arena); group g
  starts at the end of arm g (west, south, east, north) and its goal is at the
  end of the opposite arm. At most 4 groups.

User maps are JSON files, read by :mod:`segswarm.sim.map_file`
(:func:`load_map_file`, :func:`parse_map` and :func:`map_to_json` are
re-exported here; format in ``docs/maps.md``), which checks a document's shape
and values alone. ``starts`` and ``goals`` (group centres and goals, one per
group, metres) are optional together: without them the configured layout's are
used. A map is checked by :func:`check_map` against the config: its starts one
per group, every group's spawn disc inside the world's range
(:data:`segswarm.sim.world.MAX_COORDINATE`) and apart from every other group's
by ``spawn_spacing`` (as the layouts keep them), clear of every obstacle by
more than a robot radius, every goal outside every obstacle by more than a
robot radius, and every goal reachable from its group's start by a robot (a
path on the planning grid at least a robot radius from every obstacle). With
``group_radii`` "a robot radius" is the largest group's in all three: one
planning grid serves every group, so each group's route is one its robots fit
through. Errors are :class:`MapError`, a :class:`ValueError` naming the map and
the item at fault.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from segswarm.sim.layout import (
    LayoutConfig,
    default_spawn_radius,
    group_disc_radius,
    layout_centres,
)

# Re-exported: the map file format lived here before it moved to map_file.py.
from segswarm.sim.map_file import load_map_file as load_map_file
from segswarm.sim.map_file import map_to_json as map_to_json
from segswarm.sim.map_file import parse_map as parse_map
from segswarm.sim.map_values import MapError as MapError
from segswarm.sim.obstacles import (
    Circle,
    Map,
    Obstacle,
    Polygon,
    Segment,
    obstacle_distance,
)
from segswarm.sim.routes import plan_grid
from segswarm.sim.world import MAX_COORDINATE


class MapConfig(LayoutConfig, Protocol):
    """The config fields a map is built and checked with."""

    @property
    def map(self) -> str:
        """A built-in map name or a path to a map file."""
        ...

    @property
    def max_robot_radius(self) -> float:
        """The largest robot's disc radius, m (``robot_radius`` if all alike)."""
        ...

    @property
    def group_radii(self) -> tuple[float, ...] | None:
        """Each group's disc radius, m (None: every robot has ``robot_radius``)."""
        ...


def radius_name(cfg: MapConfig) -> str:
    """The field a map's robot radius comes from, for messages."""
    return "robot_radius" if cfg.group_radii is None else "max(group_radii)"


def _rect(x0: float, y0: float, x1: float, y1: float) -> Polygon:
    return Polygon(((x0, y0), (x1, y0), (x1, y1), (x0, y1)))


# --- built-in maps --------------------------------------------------------------

BUILTIN_MAPS = ("empty", "doorway", "corridor", "pillars", "cross")
"""Names of the built-in maps (module doc)."""

_WALL = 0.1  # half the thickness of built-in walls, m
_PILLARS = 24
_PILLAR_SEED = 20150815


def _box(x: float, y: float) -> tuple[Segment, ...]:
    """The four walls (capsules) of the box [-x, x] x [-y, y]."""
    c = ((-x, -y), (x, -y), (x, y), (-x, y))
    return tuple(Segment(c[i], c[(i + 1) % 4], _WALL) for i in range(4))


@dataclass(frozen=True)
class _Scaled:
    """A layout config with another ``spawn_radius``."""

    base: LayoutConfig
    spawn_radius: float

    @property
    def n_groups(self) -> int:
        return self.base.n_groups

    @property
    def robots_per_group(self) -> int:
        return self.base.robots_per_group

    @property
    def layout(self) -> str:
        return self.base.layout

    @property
    def spawn_spacing(self) -> float:
        return self.base.spawn_spacing


def _stack(m: int, pitch: float) -> np.ndarray:
    return (np.arange(m) - (m - 1) / 2) * pitch


def _builtin(cfg: MapConfig) -> Map:
    name, m = cfg.map, cfg.n_groups
    # Scaled for the largest robot: what it fits through, every robot does.
    robot = cfg.max_robot_radius
    rho = group_disc_radius(cfg.robots_per_group, cfg.spawn_spacing)
    big_r = (
        cfg.spawn_radius if cfg.spawn_radius is not None else default_spawn_radius(cfg)
    )
    clear = rho + cfg.spawn_spacing + 2 * _WALL  # start disc to wall, centre-wise
    if name == "empty":
        return Map("empty")
    if name == "pillars":
        # The circle (or line) layout, at least 5 m out, pillars in between.
        radius = max(big_r, 5.0)
        centres, goals = layout_centres(_Scaled(cfg, radius))
        ends = np.concatenate([centres, goals])
        rng = np.random.default_rng(_PILLAR_SEED)
        reach = float(np.abs(ends).max()) - 0.5 * rho
        pillars: list[Circle] = []
        gap = max(6 * robot, 0.6)  # least free way between two pillars
        scale = max(1.0, robot / 0.1)
        for _ in range(20_000):
            if len(pillars) == _PILLARS:
                break
            r = float(rng.uniform(0.15, 0.35)) * scale
            c = rng.uniform(-reach, reach, size=2)
            if math.hypot(c[0], c[1]) > reach:
                continue
            near = np.min(np.hypot(ends[:, 0] - c[0], ends[:, 1] - c[1]))
            if near < rho + r + cfg.spawn_spacing + 0.5 * gap:
                continue
            if any(math.dist(c, p.center) < r + p.radius + gap for p in pillars):
                continue
            pillars.append(Circle((float(c[0]), float(c[1])), r))
        return Map(
            "pillars",
            tuple(pillars),
            tuple((float(x), float(y)) for x, y in centres),
            tuple((float(x), float(y)) for x, y in goals),
        )
    if name in ("doorway", "corridor"):
        pitch = 2 * rho + cfg.spawn_spacing
        y = _stack(m, pitch)
        half_y = float(np.abs(y).max()) + rho + 1.0
        if name == "doorway":
            x = max(big_r, 2 * rho + 1.5)
            starts = np.stack([np.full(m, -x), y], axis=1)
            goals = np.stack([np.full(m, x), y], axis=1)
            gap = max(1.2, 12 * robot)
            box_x = x + clear + 0.5
            obstacles: tuple[Obstacle, ...] = (
                _rect(-_WALL, gap / 2, _WALL, half_y),
                _rect(-_WALL, -half_y, _WALL, -gap / 2),
            )
        else:
            # Left groups (even g) and right groups (odd g), each side stacked.
            side = np.where(np.arange(m) % 2 == 0, -1.0, 1.0)
            rank = np.arange(m) // 2
            per_side = (m + 1) // 2
            y = _stack(per_side, pitch)[rank]
            half_y = float(np.abs(y).max()) + rho + 1.0
            width = max(2.4, 2 * rho + 0.4)
            length = max(2.0, big_r)
            x = length / 2 + rho + 2.0
            starts = np.stack([side * x, y], axis=1)
            goals = np.stack([-side * x, y], axis=1)
            box_x = x + clear + 0.5
            half_y = max(half_y, width / 2 + 1.0)
            obstacles = (
                _rect(-length / 2, width / 2, length / 2, half_y),
                _rect(-length / 2, -half_y, length / 2, -width / 2),
            )
        obstacles = obstacles + _box(box_x, half_y)
        return Map(
            name,
            obstacles,
            tuple((float(a), float(b)) for a, b in starts),
            tuple((float(a), float(b)) for a, b in goals),
            (-box_x, -half_y, box_x, half_y),
        )
    if name == "cross":
        if m > 4:
            raise MapError(
                f"map 'cross' has 4 arms: at most 4 groups, got n_groups={m}"
            )
        width = 2 * rho + 0.8
        x = max(big_r, width / 2 + 2 * rho + 1.5)
        arms = np.array([[-1.0, 0.0], [0.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
        starts = x * arms[:m]
        goals = -starts
        edge = x + clear
        w = width / 2
        obstacles = (
            _rect(-edge, -edge, -w, -w),
            _rect(w, -edge, edge, -w),
            _rect(w, w, edge, edge),
            _rect(-edge, w, -w, edge),
            *_box(edge, edge),
        )
        return Map(
            "cross",
            obstacles,
            tuple((float(a), float(b)) for a, b in starts),
            tuple((float(a), float(b)) for a, b in goals),
            (-edge, -edge, edge, edge),
        )
    raise MapError(f"map must be one of {BUILTIN_MAPS} or a path to a .json map file")


# --- resolving and checking against a config ----------------------------------------


def is_builtin(name: str) -> bool:
    """Whether ``name`` is a built-in map (else it is a file path)."""
    return name in BUILTIN_MAPS


def _key(cfg: MapConfig) -> tuple[Any, ...]:
    return (
        cfg.map,
        cfg.n_groups,
        cfg.robots_per_group,
        cfg.layout,
        cfg.spawn_radius,
        cfg.spawn_spacing,
        cfg.max_robot_radius,
    )


_CACHE: dict[tuple[Any, ...], Map] = {}
_CACHE_SIZE = 64


def _resolve(key: tuple[Any, ...], cfg: MapConfig) -> Map:
    if key in _CACHE:
        return _CACHE[key]
    m = _builtin(cfg) if is_builtin(cfg.map) else load_map_file(cfg.map)
    check_map(m, cfg)
    if len(_CACHE) >= _CACHE_SIZE:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = m
    return m


def resolve_map(cfg: MapConfig) -> Map:
    """The config's map, built (built-in) or read (file) and checked; cached.

    A file is read once per config key (the fields the map depends on); after
    editing it, call :func:`clear_map_cache`.

    Raises:
        MapError: the map is malformed or unusable with ``cfg`` (:func:`check_map`).
    """
    if cfg.map == "empty":
        return _EMPTY
    return _resolve(_key(cfg), cfg)


def clear_map_cache() -> None:
    """Forget the maps built or read so far (re-read edited map files)."""
    _CACHE.clear()


_EMPTY = Map("empty")


def map_centres(m: Map, cfg: MapConfig) -> tuple[np.ndarray, np.ndarray]:
    """Group centres and goals, (n_groups, 2) each: the map's, else the layout's."""
    if m.starts is None or m.goals is None:
        return layout_centres(cfg)
    return np.array(m.starts, dtype=np.float64), np.array(m.goals, dtype=np.float64)


def _check_spawn_discs(
    name: str, starts: np.ndarray, rho: float, cfg: MapConfig
) -> None:
    """Raise MapError unless the groups' spawn discs are in range and apart.

    The layouts' rule (:func:`segswarm.sim.layout.min_spawn_radius`): discs of
    radius ``rho`` at least ``spawn_spacing`` apart, so that no two robots
    spawn closer than that; and every robot within the world's range, as
    ``reset`` positions must be.
    """
    far = np.abs(starts).max(axis=1) + rho
    g = int(np.argmax(far))
    if far[g] > MAX_COORDINATE:
        raise MapError(
            f"{name}: starts[{g}] ({starts[g, 0]:g}, {starts[g, 1]:g}): group {g}'s "
            f"spawn disc (radius {rho:.3g} m) must lie within [-{MAX_COORDINATE:g}, "
            f"{MAX_COORDINATE:g}] m on both axes (the world's range)"
        )
    need = 2 * rho + cfg.spawn_spacing
    gap = np.hypot(*(starts[:, None, :] - starts[None, :, :]).transpose(2, 0, 1))
    gap[np.diag_indices(len(starts))] = np.inf
    i, j = np.unravel_index(int(np.argmin(gap)), gap.shape)
    if gap[i, j] < need:
        a, b = min(i, j), max(i, j)
        raise MapError(
            f"{name}: groups {a} and {b} start {gap[a, b]:.3g} m apart (starts[{a}] "
            f"and starts[{b}]): their spawn discs (radius {rho:.3g} m for "
            f"robots_per_group={cfg.robots_per_group}) must be spawn_spacing="
            f"{cfg.spawn_spacing:g} m apart, so starts at least {need:.4g} m apart"
        )


def check_map(m: Map, cfg: MapConfig) -> None:
    """Check that ``m`` can host ``cfg``'s groups (module doc).

    Raises:
        MapError: wrong number of starts, a spawn disc out of range, too near
            another group's or touching an obstacle, a goal touching an
            obstacle, or a goal unreachable from its group's start.
    """
    if m.starts is not None and len(m.starts) != cfg.n_groups:
        raise MapError(
            f"{m.name}: has starts and goals for {len(m.starts)} groups, the "
            f"config n_groups={cfg.n_groups}"
        )
    starts, goals = map_centres(m, cfg)
    rho = group_disc_radius(cfg.robots_per_group, cfg.spawn_spacing)
    # Built-in maps place their groups apart by construction (and a layout
    # radius too small for its groups is spawn_radius's error, named so).
    if m.starts is not None and not is_builtin(m.name):
        _check_spawn_discs(m.name, starts, rho, cfg)
    if m.empty:
        return
    # Every check is for the largest robot (any group's robot may be anywhere
    # in its spawn disc, and one planning grid serves all groups).
    robot, field_name = cfg.max_robot_radius, radius_name(cfg)
    d, k = obstacle_distance(m, starts)
    for g in range(cfg.n_groups):
        if d[g] <= rho + robot:
            raise MapError(
                f"{m.name}: group {g}'s start ({starts[g, 0]:g}, {starts[g, 1]:g}) "
                f"is {max(d[g], 0.0):.3g} m from obstacles[{k[g]}]: its spawn disc "
                f"(radius {rho:.3g} m) plus {field_name}={robot:g} m must be clear "
                "of obstacles"
            )
    d, k = obstacle_distance(m, goals)
    for g in range(cfg.n_groups):
        if d[g] <= robot:
            raise MapError(
                f"{m.name}: group {g}'s goal ({goals[g, 0]:g}, {goals[g, 1]:g}) lies "
                f"inside or within {field_name}={robot:g} m of obstacles[{k[g]}]"
            )
    grid = plan_grid(m, starts, goals, robot)
    for g in range(cfg.n_groups):
        field = grid.field(goals[g])
        if not math.isfinite(grid.value(field, starts[g])):
            raise MapError(
                f"{m.name}: group {g}'s goal ({goals[g, 0]:g}, {goals[g, 1]:g}) is "
                f"unreachable from its start ({starts[g, 0]:g}, {starts[g, 1]:g}): no "
                f"way at least 2*{field_name}={2 * robot:g} m wide"
            )
