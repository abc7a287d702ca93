"""Route planning on a grid: solvability checks and the navigation field.

:func:`plan_grid` covers a map's arena with square cells of side about a robot
radius and stores each cell centre's signed distance to the nearest obstacle
(its *clearance*). A cell is *free* when a robot centred there touches nothing
(clearance > robot radius). Where groups differ in size (``group_radii``) the
grid is planned for the largest robot: every group's route is then one all
its robots fit through (a smaller group is not routed through a passage only
it would fit, the price of one grid, one set of fields and one waypoint cache
for all). :meth:`PlanGrid.field` runs Dijkstra on the free
cells (8-connected, every move's length weighted up near walls so that routes
keep to the middle of a passage) from a goal: the grid distance to the goal of
every cell, inf where the goal cannot be reached.

:class:`Navigator` turns the fields into goal directions for the scripted
policies: a robot whose cell sees its goal (the straight line from the cell's
centre keeps two robot radii off every obstacle) heads straight to it; any
other walks down its cell's field for a few metres (the route of waypoints)
and heads to the farthest route cell its cell's centre sees, at the route's
remaining length. A cell's waypoint depends on the cell alone, so it is
computed once per goal and cached. On a map without
obstacles none of this is used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from segswarm.sim.obstacles import Map, nearest_obstacle

_PAD = 2.0  # m of free space the grid adds around an open map's extent
_MAX_CELLS = 400_000
_LOOKAHEAD = 3.0  # m of route a robot looks along for a waypoint it sees
_WALL_COST = 2.0  # extra cost factor of a move at a robot radius from a wall


@njit(cache=True)
def _push(heap_d: np.ndarray, heap_c: np.ndarray, n: int, d: float, c: int) -> int:
    i = n
    heap_d[i] = d
    heap_c[i] = c
    while i > 0:
        p = (i - 1) // 2
        if heap_d[p] <= heap_d[i]:
            break
        heap_d[p], heap_d[i] = heap_d[i], heap_d[p]
        heap_c[p], heap_c[i] = heap_c[i], heap_c[p]
        i = p
    return n + 1


@njit(cache=True)
def _dijkstra(
    cost: np.ndarray, free: np.ndarray, seeds: np.ndarray, seed_d: np.ndarray
) -> np.ndarray:
    """Grid distances from the seed cells (flat indices) over free cells."""
    nx, ny = free.shape
    dist = np.full(nx * ny, np.inf)
    size = nx * ny + 8 * nx * ny + 1
    heap_d = np.empty(size)
    heap_c = np.empty(size, dtype=np.int64)
    n = 0

    for s in range(seeds.shape[0]):
        if seed_d[s] < dist[seeds[s]]:
            dist[seeds[s]] = seed_d[s]
            n = _push(heap_d, heap_c, n, seed_d[s], seeds[s])
    dxs = np.array([1, -1, 0, 0, 1, 1, -1, -1])
    dys = np.array([0, 0, 1, -1, 1, -1, 1, -1])
    steps = np.array(
        [1.0, 1.0, 1.0, 1.0, math.sqrt(2), math.sqrt(2), math.sqrt(2), math.sqrt(2)]
    )
    while n > 0:
        d, c = heap_d[0], heap_c[0]
        n -= 1
        heap_d[0], heap_c[0] = heap_d[n], heap_c[n]
        i = 0
        while True:
            lft, rgt, small = 2 * i + 1, 2 * i + 2, i
            if lft < n and heap_d[lft] < heap_d[small]:
                small = lft
            if rgt < n and heap_d[rgt] < heap_d[small]:
                small = rgt
            if small == i:
                break
            heap_d[small], heap_d[i] = heap_d[i], heap_d[small]
            heap_c[small], heap_c[i] = heap_c[i], heap_c[small]
            i = small
        if d > dist[c]:
            continue
        cx, cy = c // ny, c % ny
        for k in range(8):
            x, y = cx + dxs[k], cy + dys[k]
            if x < 0 or y < 0 or x >= nx or y >= ny or not free[x, y]:
                continue
            if k >= 4 and not (free[cx + dxs[k], cy] and free[cx, cy + dys[k]]):
                continue  # no diagonal squeeze past a blocked corner
            nd = d + steps[k] * 0.5 * (cost[cx, cy] + cost[x, y])
            t = x * ny + y
            if nd < dist[t]:
                dist[t] = nd
                n = _push(heap_d, heap_c, n, nd, t)
    return dist.reshape(nx, ny)


@dataclass
class PlanGrid:
    """A map's planning grid (module doc).

    Attributes:
        x0: x of the lower-left cell's corner, m.
        y0: y of the lower-left cell's corner, m.
        cell: Cell side, m.
        clearance: (nx, ny) signed distance of each cell centre to the nearest
            obstacle, m (inf without obstacles).
        free: (nx, ny) a robot centred in the cell touches nothing.
        robot_radius: The radius planned for, m (the largest robot's).
        map: The map the grid covers.
    """

    x0: float
    y0: float
    cell: float
    clearance: np.ndarray
    free: np.ndarray
    robot_radius: float
    map: Map
    _fields: dict[tuple[float, float], np.ndarray] = field(default_factory=dict)
    _waypoints: dict[tuple[float, ...], np.ndarray] = field(default_factory=dict)

    def index(self, p: np.ndarray) -> tuple[int, int] | None:
        """The cell holding point ``p``, or None outside the grid."""
        i = math.floor((float(p[0]) - self.x0) / self.cell)
        j = math.floor((float(p[1]) - self.y0) / self.cell)
        if 0 <= i < self.free.shape[0] and 0 <= j < self.free.shape[1]:
            return i, j
        return None

    def field(self, goal: np.ndarray) -> np.ndarray:
        """(nx, ny) grid distance of every cell to ``goal``, m (inf: unreachable)."""
        key = (float(goal[0]), float(goal[1]))
        if key in self._fields:
            return self._fields[key]
        nx, ny = self.free.shape
        # Seeds: free cells within 1.5 cells of the goal, at their distance.
        cx = self.x0 + (np.arange(nx) + 0.5) * self.cell
        cy = self.y0 + (np.arange(ny) + 0.5) * self.cell
        gi = np.flatnonzero(np.abs(cx - key[0]) <= 1.5 * self.cell)
        gj = np.flatnonzero(np.abs(cy - key[1]) <= 1.5 * self.cell)
        mi, mj = np.meshgrid(gi, gj, indexing="ij")
        ii, jj = mi.ravel(), mj.ravel()
        ok = self.free[ii, jj]
        ii, jj = ii[ok], jj[ok]
        seed_d = np.hypot(cx[ii] - key[0], cy[jj] - key[1]) / self.cell
        margin = self.clearance - self.robot_radius
        cost = 1.0 + _WALL_COST * np.clip(
            1.0 - margin / (2.0 * self.robot_radius), 0.0, 1.0
        )
        dist = _dijkstra(
            np.ascontiguousarray(cost),
            self.free,
            (ii * ny + jj).astype(np.int64),
            seed_d.astype(np.float64),
        )
        out = dist * self.cell
        out.setflags(write=False)
        self._fields[key] = out
        return out

    def value(self, values: np.ndarray, p: np.ndarray) -> float:
        """``values`` (a field) at the cell of point ``p``; inf outside the grid."""
        ij = self.index(p)
        return math.inf if ij is None else float(values[ij])


_GRIDS: dict[tuple[object, ...], PlanGrid] = {}
_GRIDS_SIZE = 32


def plan_grid(
    m: Map, starts: np.ndarray, goals: np.ndarray, robot_radius: float
) -> PlanGrid:
    """The planning grid of map ``m`` for robots of ``robot_radius`` (module doc).

    With robots of several sizes, pass the largest radius.

    Grids are cached (with their fields and waypoints, which depend on the map,
    the robot radius and the goal alone), so envs on one map share them.
    """
    key = (m, np.asarray(starts).tobytes(), np.asarray(goals).tobytes(), robot_radius)
    if key not in _GRIDS:
        if len(_GRIDS) >= _GRIDS_SIZE:
            _GRIDS.pop(next(iter(_GRIDS)))
        _GRIDS[key] = _plan_grid(m, starts, goals, robot_radius)
    return _GRIDS[key]


def _plan_grid(
    m: Map, starts: np.ndarray, goals: np.ndarray, robot_radius: float
) -> PlanGrid:
    if m.bounds is not None:
        x0, y0, x1, y1 = m.bounds
    else:
        verts, _, radii = m.packed
        pts = np.concatenate([starts, goals, verts])
        reach = float(radii.max(initial=0.0))
        x0, y0 = pts.min(axis=0) - reach - _PAD
        x1, y1 = pts.max(axis=0) + reach + _PAD
    cell = robot_radius
    # The side test bounds a thin strip's cells too (by area alone, a strip
    # 1e-9 m tall and 1e6 m long would get 1e7 of them).
    side = max(x1 - x0, y1 - y0)
    while (x1 - x0) * (y1 - y0) / cell**2 > _MAX_CELLS or side / cell > _MAX_CELLS:
        cell *= 1.5
    nx = max(1, math.ceil((x1 - x0) / cell))
    ny = max(1, math.ceil((y1 - y0) / cell))
    cx = x0 + (np.arange(nx) + 0.5) * cell
    cy = y0 + (np.arange(ny) + 0.5) * cell
    xx, yy = np.meshgrid(cx, cy, indexing="ij")
    verts, starts_k, radii = m.packed
    clear, _ = nearest_obstacle(
        verts, starts_k, radii, np.stack([xx.ravel(), yy.ravel()], axis=1)
    )
    clearance = clear.reshape(nx, ny)
    free = clearance > robot_radius
    return PlanGrid(float(x0), float(y0), float(cell), clearance, free, robot_radius, m)


@njit(cache=True)
def _sees(
    clearance: np.ndarray,
    x0: float,
    y0: float,
    cell: float,
    ax: float,
    ay: float,
    bx: float,
    by: float,
    need: float,
) -> bool:
    """Whether the line a-b keeps ``need`` clearance (or the start's, if less)."""
    nx, ny = clearance.shape
    i = math.floor((ax - x0) / cell)
    j = math.floor((ay - y0) / cell)
    if 0 <= i < nx and 0 <= j < ny:
        need = min(need, clearance[i, j] - cell)
    length = math.sqrt((bx - ax) ** 2 + (by - ay) ** 2)
    k = math.ceil(length / (0.5 * cell)) + 1
    for s in range(1, k + 1):
        t = s / k
        i = math.floor((ax + t * (bx - ax) - x0) / cell)
        j = math.floor((ay + t * (by - ay) - y0) / cell)
        if i < 0 or j < 0 or i >= nx or j >= ny:
            continue  # beyond the grid: open space
        if clearance[i, j] < need:
            return False
    return True


@njit(cache=True)
def _waypoint(
    f: np.ndarray,
    i: int,
    j: int,
    gx: float,
    gy: float,
    clearance: np.ndarray,
    x0: float,
    y0: float,
    cell: float,
    need: float,
    lookahead: int,
    path_x: np.ndarray,
    path_y: np.ndarray,
) -> int:
    """Where a robot in cell (i, j) heads: -1 the goal (in sight), else a cell.

    A pure function of the cell (seen from its centre), so it can be cached.
    """
    nx, ny = f.shape
    px = x0 + (i + 0.5) * cell
    py = y0 + (j + 0.5) * cell
    if _sees(clearance, x0, y0, cell, px, py, gx, gy, need):
        return -1
    # Walk down the field: the route's next cells.
    path_x[0], path_y[0] = i, j
    w = 1
    ci, cj = i, j
    for _ in range(lookahead):
        best = f[ci, cj]
        bi, bj = -1, -1
        for k in range(8):
            a = ci + _DXS[k]
            b = cj + _DYS[k]
            if 0 <= a < nx and 0 <= b < ny and f[a, b] < best:
                best = f[a, b]
                bi, bj = a, b
        if bi < 0:
            break
        ci, cj = bi, bj
        path_x[w], path_y[w] = ci, cj
        w += 1
    # The farthest route cell in sight (the first hop if none is), by
    # bisection: along a route, sight is lost once and for all (near enough;
    # a miss only picks a nearer waypoint).
    lo = min(1, w - 1)
    hi = w - 1
    if hi > lo:
        qx = x0 + (path_x[hi] + 0.5) * cell
        qy = y0 + (path_y[hi] + 0.5) * cell
        if _sees(clearance, x0, y0, cell, px, py, qx, qy, need):
            lo = hi
        while hi - lo > 1:
            mid = (lo + hi) // 2
            qx = x0 + (path_x[mid] + 0.5) * cell
            qy = y0 + (path_y[mid] + 0.5) * cell
            if _sees(clearance, x0, y0, cell, px, py, qx, qy, need):
                lo = mid
            else:
                hi = mid
    return path_x[lo] * ny + path_y[lo]


_DXS = np.array([1, -1, 0, 0, 1, 1, -1, -1])
_DYS = np.array([0, 0, 1, -1, 1, -1, 1, -1])


@njit(cache=True)
def _steer(
    pos: np.ndarray,
    groups: np.ndarray,
    goals: np.ndarray,
    fields: np.ndarray,
    clearance: np.ndarray,
    x0: float,
    y0: float,
    cell: float,
    need: float,
    lookahead: int,
    cache: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Route directions and lengths; ``cache`` (m, nx, ny) memoises waypoints."""
    n = pos.shape[0]
    _, nx, ny = fields.shape
    unit = np.empty((n, 2))
    dist = np.empty(n)
    path_x = np.empty(lookahead + 1, dtype=np.int64)
    path_y = np.empty(lookahead + 1, dtype=np.int64)
    for r in range(n):
        g = groups[r]
        px, py = pos[r, 0], pos[r, 1]
        tx, ty = goals[g, 0], goals[g, 1]
        d = math.sqrt((tx - px) ** 2 + (ty - py) ** 2)
        i = math.floor((px - x0) / cell)
        j = math.floor((py - y0) / cell)
        code = -1
        if 0 <= i < nx and 0 <= j < ny and math.isfinite(fields[g, i, j]):
            code = cache[g, i, j]
            if code == -2:
                code = _waypoint(
                    fields[g], i, j, tx, ty, clearance, x0, y0, cell, need,
                    lookahead, path_x, path_y,
                )  # fmt: skip
                cache[g, i, j] = code
        if code >= 0:
            wi, wj = code // ny, code % ny
            qx = x0 + (wi + 0.5) * cell
            qy = y0 + (wj + 0.5) * cell
            leg = math.sqrt((qx - px) ** 2 + (qy - py) ** 2)
            if leg > 1e-12:
                tx, ty = qx, qy
                d = leg + fields[g, wi, wj]
        leg = math.sqrt((tx - px) ** 2 + (ty - py) ** 2)
        scale = 1.0 / max(leg, 1e-12)
        unit[r, 0], unit[r, 1] = (tx - px) * scale, (ty - py) * scale
        dist[r] = d
    return unit, dist


@njit(cache=True)
def _sees_all(
    pos: np.ndarray,
    targets: np.ndarray,
    clearance: np.ndarray,
    x0: float,
    y0: float,
    cell: float,
    need: float,
) -> np.ndarray:
    """Row-wise :func:`_sees` from ``pos[r]`` to ``targets[r]``."""
    n = pos.shape[0]
    out = np.empty(n, dtype=np.bool_)
    for r in range(n):
        out[r] = _sees(
            clearance, x0, y0, cell,
            pos[r, 0], pos[r, 1], targets[r, 0], targets[r, 1], need,
        )  # fmt: skip
    return out


class Navigator:
    """Goal directions that follow a map's routes (module doc).

    Args:
        grid: The map's planning grid.
        goals: (n_groups, 2) goals, m.
    """

    def __init__(self, grid: PlanGrid, goals: np.ndarray) -> None:
        self.grid = grid
        self.goals = np.ascontiguousarray(np.asarray(goals, dtype=np.float64))
        self.fields = np.ascontiguousarray(
            np.stack([grid.field(g) for g in self.goals])
        )
        self._lookahead = max(1, round(_LOOKAHEAD / grid.cell))
        # Waypoints per (group, cell), shared by every navigator to these goals.
        key = tuple(float(x) for x in self.goals.ravel())
        if key not in grid._waypoints:
            grid._waypoints[key] = np.full(self.fields.shape, -2, dtype=np.int64)
        self._cache = grid._waypoints[key]

    def directions(
        self, positions: np.ndarray, groups: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Unit goal directions (n, 2) and route lengths to the goal (n,), m."""
        g = self.grid
        return _steer(
            np.ascontiguousarray(positions, dtype=np.float64),
            np.ascontiguousarray(groups, dtype=np.int64),
            self.goals,
            self.fields,
            g.clearance,
            g.x0,
            g.y0,
            g.cell,
            2.0 * g.robot_radius,
            self._lookahead,
            self._cache,
        )

    def in_sight(self, positions: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """(n,) bool: each position sees its target (no obstacle in the way).

        The straight line between them keeps a robot radius off every
        obstacle (from a position nearer an obstacle than that, its own
        clearance less a cell).
        """
        g = self.grid
        return _sees_all(
            np.ascontiguousarray(positions, dtype=np.float64),
            np.ascontiguousarray(targets, dtype=np.float64),
            g.clearance,
            g.x0,
            g.y0,
            g.cell,
            g.robot_radius,
        )

    def route_lengths(self, points: np.ndarray, groups: np.ndarray) -> np.ndarray:
        """(n,) the grid distance from each point to its group's goal, m.

        The field at the point's cell: inf outside the grid, in an obstacle
        or where the goal cannot be reached.
        """
        g = self.grid
        _, nx, ny = self.fields.shape
        i = np.floor((points[:, 0] - g.x0) / g.cell)
        j = np.floor((points[:, 1] - g.y0) / g.cell)
        inside = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
        out = np.full(points.shape[0], np.inf)
        k = np.flatnonzero(inside)
        out[k] = self.fields[
            np.asarray(groups)[k], i[k].astype(np.int64), j[k].astype(np.int64)
        ]
        return out
