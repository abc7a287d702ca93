"""Static obstacles: the frozen data model and the geometry kernel.

Three kinds of obstacle, all convex: :class:`Circle` (a disc), :class:`Segment`
(a wall from ``a`` to ``b`` thickened by ``radius`` on every side: a capsule) and
:class:`Polygon` (convex, vertices counter-clockwise). Geometrically each is a
*rounded convex polygon*: the points within ``radius`` of the convex hull of its
vertices (a disc is one vertex, a capsule two). :func:`shape_distance`, one
compiled kernel, gives the signed distance from a point to it and the direction
away from it; validation, spawning, the world's speculative contact pass and the
route planner all use it. :class:`Map` bundles obstacles with optional group
starts and goals; :mod:`segswarm.sim.maps` builds and checks maps.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

# MapError is re-exported: it was defined here before the value checks moved.
from segswarm.sim.map_values import MapError as MapError
from segswarm.sim.map_values import convex_ccw, items, point

Point = tuple[float, float]


@dataclass(frozen=True)
class Circle:
    """A round obstacle.

    Attributes:
        center: (x, y), m.
        radius: m, > 0.
    """

    center: Point
    radius: float

    @property
    def vertices(self) -> tuple[Point, ...]:
        """The rounded polygon's vertices: the centre."""
        return (self.center,)


@dataclass(frozen=True)
class Segment:
    """A wall from ``a`` to ``b``, ``radius`` thick on every side (a capsule).

    Attributes:
        a: (x, y) one end, m.
        b: (x, y) the other end, m (distinct from ``a``).
        radius: Half the wall's thickness, m, >= 0.
    """

    a: Point
    b: Point
    radius: float = 0.0

    @property
    def vertices(self) -> tuple[Point, ...]:
        """The rounded polygon's vertices: the two ends."""
        return (self.a, self.b)


@dataclass(frozen=True)
class Polygon:
    """A convex polygon, vertices counter-clockwise (:func:`polygon` orders them).

    Attributes:
        vertices: (x, y) corners, m, at least 3, counter-clockwise.
    """

    vertices: tuple[Point, ...]

    @property
    def radius(self) -> float:
        """Polygons are not rounded: 0."""
        return 0.0


Obstacle = Circle | Segment | Polygon


@dataclass(frozen=True)
class Map:
    """Static obstacles and, optionally, each group's start centre and goal.

    Attributes:
        name: The built-in name or the file path it came from.
        obstacles: The obstacles, in a fixed order (contacts name them by index).
        starts: (n_groups, 2) group centres as nested tuples, or None (the
            configured layout's).
        goals: (n_groups, 2) goals, or None (the layout's); given with starts.
        bounds: (xmin, ymin, xmax, ymax) of the arena the route planner covers,
            m; None: derived from the obstacles, starts and goals.
    """

    name: str
    obstacles: tuple[Obstacle, ...] = ()
    starts: tuple[Point, ...] | None = None
    goals: tuple[Point, ...] | None = None
    bounds: tuple[float, float, float, float] | None = None

    @property
    def empty(self) -> bool:
        """No obstacles."""
        return not self.obstacles

    @functools.cached_property
    def packed(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The obstacles for the compiled kernels: ``(verts, starts, radii)``.

        ``verts`` (total, 2) holds every obstacle's vertices in turn; obstacle k
        owns ``verts[starts[k]:starts[k + 1]]`` and is rounded by ``radii[k]``.
        """
        return pack(self.obstacles)


def pack(obstacles: tuple[Obstacle, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(verts, starts, radii)`` of ``obstacles`` (see :attr:`Map.packed`)."""
    verts = [v for ob in obstacles for v in ob.vertices]
    starts = np.zeros(len(obstacles) + 1, dtype=np.int64)
    starts[1:] = np.cumsum([len(ob.vertices) for ob in obstacles], dtype=np.int64)
    radii = np.array([ob.radius for ob in obstacles], dtype=np.float64)
    arr = np.array(verts, dtype=np.float64).reshape(-1, 2)
    return np.ascontiguousarray(arr), starts, radii


# --- geometry -----------------------------------------------------------------


@njit(cache=True)
def shape_distance(
    verts: np.ndarray, lo: int, hi: int, radius: float, x: float, y: float
) -> tuple[float, float, float]:
    """Signed distance from (x, y) to one rounded convex polygon, and its normal.

    The polygon is ``verts[lo:hi]`` (1 vertex: a disc, 2: a capsule, >= 3: a
    counter-clockwise convex polygon), rounded by ``radius``.

    Returns:
        ``(d, nx, ny)``: d < 0 inside; (nx, ny) the unit direction in which d
        grows fastest (away from the obstacle).
    """
    k = hi - lo
    best = math.inf
    bx = 0.0
    by = 0.0
    inside = k >= 3
    for e in range(k if k >= 3 else max(k - 1, 1)):
        ax, ay = verts[lo + e, 0], verts[lo + e, 1]
        if k == 1:
            qx, qy = ax, ay
        else:
            nxt = lo + (e + 1) % k
            ex, ey = verts[nxt, 0] - ax, verts[nxt, 1] - ay
            ll = ex * ex + ey * ey
            t = 0.0 if ll == 0.0 else ((x - ax) * ex + (y - ay) * ey) / ll
            t = min(max(t, 0.0), 1.0)
            qx, qy = ax + t * ex, ay + t * ey
            if k >= 3 and ex * (y - ay) - ey * (x - ax) < 0.0:
                inside = False
        dd = (x - qx) ** 2 + (y - qy) ** 2
        if dd < best:
            best = dd
            bx, by = qx, qy
    d = math.sqrt(best)
    if d > 0.0:
        nx, ny = (x - bx) / d, (y - by) / d
        if inside:
            nx, ny = -nx, -ny
            d = -d
    else:
        # On the boundary (or a disc's centre): the nearest edge's outward normal.
        nx, ny = 1.0, 0.0
        if k >= 2:
            best_e = math.inf
            for e in range(k if k >= 3 else 1):
                ax, ay = verts[lo + e, 0], verts[lo + e, 1]
                nxt = lo + (e + 1) % k
                ex, ey = verts[nxt, 0] - ax, verts[nxt, 1] - ay
                ll = math.sqrt(ex * ex + ey * ey)
                if ll == 0.0:
                    continue
                dist = abs(ex * (y - ay) - ey * (x - ax)) / ll
                if dist < best_e:
                    best_e = dist
                    nx, ny = ey / ll, -ex / ll
    return d - radius, nx, ny


@njit(cache=True)
def nearest_obstacle(
    verts: np.ndarray, starts: np.ndarray, radii: np.ndarray, pts: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance from each point to the nearest obstacle, and which one.

    Returns:
        ``(dist, index)``, each (p,): inf and -1 where there are no obstacles.
    """
    p = pts.shape[0]
    dist = np.full(p, np.inf)
    index = np.full(p, -1, dtype=np.int64)
    for i in range(p):
        for k in range(radii.shape[0]):
            d, _, _ = shape_distance(
                verts, starts[k], starts[k + 1], radii[k], pts[i, 0], pts[i, 1]
            )
            if d < dist[i]:
                dist[i] = d
                index[i] = k
    return dist, index


def obstacle_distance(m: Map, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance from points (p, 2) to ``m``'s nearest obstacle, and its index."""
    verts, starts, radii = m.packed
    pts = np.ascontiguousarray(np.asarray(pts, dtype=np.float64).reshape(-1, 2))
    return nearest_obstacle(verts, starts, radii, pts)


def polygon(
    vertices: Any, where: str = "polygon", *, limit: float = math.inf
) -> Polygon:
    """A :class:`Polygon`, checked and ordered counter-clockwise.

    Args:
        vertices: At least 3 points [x, y] (:func:`segswarm.sim.map_values.point`).
        where: What messages call the polygon.
        limit: The largest absolute coordinate accepted, m.

    Raises:
        MapError: fewer than 3 vertices, a vertex that is not a point of finite
            numbers within ``limit``, or a polygon that is not convex
            (:func:`segswarm.sim.map_values.convex_ccw`).
    """
    given = items(vertices)
    if given is None or len(given) < 3:
        raise MapError(f"{where}: a polygon needs at least 3 vertices [[x, y], ...]")
    pts = [point(f"{where}.vertices[{i}]", v, limit) for i, v in enumerate(given)]
    arr = convex_ccw(np.array(pts, dtype=np.float64), where)
    return Polygon(tuple((float(x), float(y)) for x, y in arr))


@njit(cache=True)
def obstacle_gaps(
    pos: np.ndarray,
    radius: np.ndarray,
    verts: np.ndarray,
    starts: np.ndarray,
    radii: np.ndarray,
    reach: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Robot-obstacle pairs whose gap is below ``reach``.

    ``radius``: (n,) each robot's disc radius (the obstacles' own are ``radii``).

    Returns:
        Robot, obstacle, unit normal away from the obstacle (x, y) and the gap
        between the robot's disc and the obstacle, m; one entry per pair.
    """
    n, k = pos.shape[0], radii.shape[0]
    # Bounding discs first: most robot-obstacle pairs are far apart.
    bx = np.empty(k)
    by = np.empty(k)
    br = np.empty(k)
    for o in range(k):
        lo, hi = starts[o], starts[o + 1]
        cx = 0.0
        cy = 0.0
        for v in range(lo, hi):
            cx += verts[v, 0]
            cy += verts[v, 1]
        cx /= hi - lo
        cy /= hi - lo
        far = 0.0
        for v in range(lo, hi):
            far = max(far, math.sqrt((verts[v, 0] - cx) ** 2 + (verts[v, 1] - cy) ** 2))
        bx[o], by[o], br[o] = cx, cy, far + radii[o]
    cap = max(16, 4 * n)
    ri = np.empty(cap, dtype=np.int64)
    ok = np.empty(cap, dtype=np.int64)
    gx = np.empty(cap)
    gy = np.empty(cap)
    gap = np.empty(cap)
    w = 0
    for i in range(n):
        for o in range(k):
            ex, ey = pos[i, 0] - bx[o], pos[i, 1] - by[o]
            lim = br[o] + radius[i] + reach
            if ex * ex + ey * ey >= lim * lim:
                continue
            d, nx, ny = shape_distance(
                verts, starts[o], starts[o + 1], radii[o], pos[i, 0], pos[i, 1]
            )
            g = d - radius[i]
            if g >= reach:
                continue
            if w == cap:
                cap *= 2
                ri = np.concatenate((ri, np.empty(cap - w, dtype=np.int64)))
                ok = np.concatenate((ok, np.empty(cap - w, dtype=np.int64)))
                gx = np.concatenate((gx, np.empty(cap - w)))
                gy = np.concatenate((gy, np.empty(cap - w)))
                gap = np.concatenate((gap, np.empty(cap - w)))
            ri[w], ok[w], gx[w], gy[w], gap[w] = i, o, nx, ny, g
            w += 1
    return ri[:w], ok[:w], gx[:w], gy[:w], gap[:w]


@njit(cache=True)
def _pad(
    n: int, ri: np.ndarray, gx: np.ndarray, gy: np.ndarray, gap: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    counts = np.zeros(n, dtype=np.int64)
    for c in range(ri.shape[0]):
        counts[ri[c]] += 1
    k = 0
    for i in range(n):
        k = max(k, counts[i])
    normals = np.zeros((n, k, 2))
    normals[:, :, 0] = 1.0
    gaps = np.full((n, k), np.inf)
    valid = np.zeros((n, k), dtype=np.bool_)
    slot = np.zeros(n, dtype=np.int64)
    for c in range(ri.shape[0]):
        i = ri[c]
        s = slot[i]
        normals[i, s, 0] = gx[c]
        normals[i, s, 1] = gy[c]
        gaps[i, s] = gap[c]
        valid[i, s] = True
        slot[i] = s + 1
    return normals, gaps, valid


def padded_gaps(
    pos: np.ndarray, radius: float | np.ndarray, m: Map, reach: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each robot's obstacles within ``reach`` of its disc, padded per robot.

    ``radius``: the robots' disc radius, scalar or (n,).

    Returns:
        ``(normals, gaps, valid)`` of shapes (n, K, 2), (n, K), (n, K), K the
        most obstacles any robot has within reach, in obstacle order; padding
        is invalid (normal (1, 0), gap inf).
    """
    verts, starts, radii = m.packed
    n = pos.shape[0]
    per_robot = np.ascontiguousarray(
        np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,))
    )
    ri, _, gx, gy, gap = obstacle_gaps(
        np.ascontiguousarray(pos, dtype=np.float64),
        per_robot,
        verts,
        starts,
        radii,
        reach,
    )
    return _pad(pos.shape[0], ri, gx, gy, gap)


OBSTACLE_RAYS = 4
"""Rays per sector of the obstacle observation (:func:`sector_obstacle_distance`)."""


@njit(cache=True)
def sector_obstacle_distance(
    pos: np.ndarray,
    verts: np.ndarray,
    starts: np.ndarray,
    radii: np.ndarray,
    n_sectors: int,
    reach: float,
    rays: int,
) -> np.ndarray:
    """Per robot and sector, the nearest obstacle within ``reach``, normalised.

    Sector j covers angles [-pi + j 2pi/q, -pi + (j+1) 2pi/q) in the global
    frame (the sensing sectors). ``rays`` rays from the robot's centre, evenly
    spread inside each sector, are traced to the first obstacle surface they
    meet (sphere tracing on the signed distance); the sector's value is the
    shortest of them divided by ``reach``: 0 for a robot touching (or inside)
    an obstacle in that direction, 1 when no ray meets one within ``reach``.

    Returns:
        (n, q) float64 in [0, 1].
    """
    n = pos.shape[0]
    out = np.ones((n, n_sectors))
    k = radii.shape[0]
    if k == 0:
        return out
    width = 2.0 * math.pi / n_sectors
    for i in range(n):
        for j in range(n_sectors):
            best = reach
            for s in range(rays):
                ang = -math.pi + (j + (s + 0.5) / rays) * width
                ux, uy = math.cos(ang), math.sin(ang)
                t = 0.0
                for _ in range(100):
                    x, y = pos[i, 0] + t * ux, pos[i, 1] + t * uy
                    d = math.inf
                    for o in range(k):
                        dd, _, _ = shape_distance(
                            verts, starts[o], starts[o + 1], radii[o], x, y
                        )
                        d = min(d, dd)
                    if d <= 1e-9 * max(reach, 1.0):
                        break
                    t += d
                    if t >= best:
                        break
                best = min(best, max(t, 0.0))
            out[i, j] = best / reach
    return out
