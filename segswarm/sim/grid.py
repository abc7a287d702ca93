"""Compiled uniform-grid neighbour search (numba), O(n) per step.

Robots are binned into square cells of side ``radius / 2``; a robot's neighbours
within ``radius`` lie in the 5 x 5 cells around it, and those within one cell
side in the 3 x 3 block. The k-nearest search scans the 3 x 3 block first and
stops there when it already holds k robots within one cell side (the usual case
in a dense swarm), else scans the rest. Cells are found by binary search in the
sorted cell keys, so memory is O(n) however far robots spread. Results do not
depend on scan order: each robot's k nearest are kept sorted by (distance,
index).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

SPLIT = 2  # cells per search radius


@njit(cache=True)
def build_grid(
    pos: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, int, int, np.ndarray]:
    """Bin robots into cells.

    Returns (cell x, cell y, order, sorted keys, x0, y0, height, starts): when the
    cells' bounding box is small (at most 4n + 4096 cells) ``starts`` is a dense
    table of where each cell's robots begin in ``order`` (O(1) lookups);
    otherwise it is empty and cells are found by binary search in the keys.
    """
    n = pos.shape[0]
    inv = SPLIT / radius
    cx = np.empty(n, dtype=np.int64)
    cy = np.empty(n, dtype=np.int64)
    for i in range(n):
        cx[i] = math.floor(pos[i, 0] * inv)
        cy[i] = math.floor(pos[i, 1] * inv)
    x0 = cx.min() - SPLIT if n else 0
    y0 = cy.min() - SPLIT if n else 0
    height = (cy.max() - y0 + SPLIT + 1) if n else 1
    keys = (cx - x0) * height + (cy - y0)
    order = np.argsort(keys, kind="mergesort")
    skeys = keys[order]
    width = (cx.max() - x0 + SPLIT + 1) if n else 1
    if width * height <= 4 * n + 4096:
        starts = np.zeros(width * height + 1, dtype=np.int64)
        for t in range(n):
            starts[skeys[t] + 1] += 1
        for c in range(width * height):
            starts[c + 1] += starts[c]
    else:
        starts = np.zeros(0, dtype=np.int64)
    return cx, cy, order, skeys, x0, y0, height, starts


@njit(cache=True, inline="always")
def cell_range(skeys: np.ndarray, starts: np.ndarray, key: int) -> tuple[int, int]:
    """Slice [lo, hi) of the sorted cell keys equal to ``key``."""
    if starts.shape[0]:
        return starts[key], starts[key + 1]
    # Two plain binary searches (numba's np.searchsorted is slow on scalars).
    lo, hi = 0, skeys.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if skeys[mid] < key:
            lo = mid + 1
        else:
            hi = mid
    end, hi = lo, skeys.shape[0]
    while end < hi:
        mid = (end + hi) >> 1
        if skeys[mid] <= key:
            end = mid + 1
        else:
            hi = mid
    return lo, end


@njit(cache=True)
def knn_grid(
    pos: np.ndarray,
    radius: float,
    k: int,
    grid: tuple[
        np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, int, int, np.ndarray
    ],
) -> tuple[np.ndarray, np.ndarray]:
    """Each robot's k nearest others with distance < radius: (idx, dist), -1 padded."""
    cx, cy, order, skeys, x0, y0, height, starts = grid
    n = pos.shape[0]
    idx = np.full((n, k), -1, dtype=np.int64)
    dist = np.full((n, k), np.inf)
    # Positions in cell order: a cell's robots are contiguous in memory.
    xs = np.empty(n)
    ys = np.empty(n)
    for t in range(n):
        xs[t] = pos[order[t], 0]
        ys[t] = pos[order[t], 1]
    r2 = radius * radius
    side2 = (radius / SPLIT) ** 2
    best_d = np.empty(k)  # squared distances, ascending
    best_j = np.empty(k, dtype=np.int64)
    for i in range(n):
        cnt = 0
        xi, yi = pos[i, 0], pos[i, 1]
        for ring in range(2):
            if ring == 1 and cnt == k and best_d[k - 1] <= side2:
                break  # every robot outside the 3 x 3 block is farther than side
            reach = 1 if ring == 0 else SPLIT
            for ox in range(-reach, reach + 1):
                for oy in range(-reach, reach + 1):
                    if ring == 1 and abs(ox) <= 1 and abs(oy) <= 1:
                        continue
                    key = (cx[i] + ox - x0) * height + (cy[i] + oy - y0)
                    lo, hi = cell_range(skeys, starts, key)
                    for t in range(lo, hi):
                        ddx = xs[t] - xi
                        ddy = ys[t] - yi
                        d2 = ddx * ddx + ddy * ddy
                        if d2 >= r2:
                            continue
                        j = order[t]
                        if j == i:
                            continue
                        # Insertion into the sorted top-k, ordered by (d2, index).
                        if cnt == k and (
                            d2 > best_d[k - 1]
                            or (d2 == best_d[k - 1] and j > best_j[k - 1])
                        ):
                            continue
                        p = cnt if cnt < k else k - 1
                        while p > 0 and (
                            best_d[p - 1] > d2
                            or (best_d[p - 1] == d2 and best_j[p - 1] > j)
                        ):
                            best_d[p] = best_d[p - 1]
                            best_j[p] = best_j[p - 1]
                            p -= 1
                        best_d[p] = d2
                        best_j[p] = j
                        if cnt < k:
                            cnt += 1
        for c in range(cnt):
            idx[i, c] = best_j[c]
            dist[i, c] = math.sqrt(best_d[c])
    return idx, dist


@njit(cache=True)
def _scan_balls(
    pos: np.ndarray,
    r2: float,
    queries: np.ndarray,
    grid: tuple[
        np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, int, int, np.ndarray
    ],
    counts: np.ndarray,
    out_i: np.ndarray,
    out_j: np.ndarray,
    out_d: np.ndarray,
    out_x: np.ndarray,
    out_y: np.ndarray,
    fill: bool,
) -> None:
    cx, cy, order, skeys, x0, y0, height, starts = grid
    w = 0
    for q in range(queries.shape[0]):
        i = queries[q]
        c = 0
        for ox in range(-SPLIT, SPLIT + 1):
            for oy in range(-SPLIT, SPLIT + 1):
                key = (cx[i] + ox - x0) * height + (cy[i] + oy - y0)
                lo, hi = cell_range(skeys, starts, key)
                for t in range(lo, hi):
                    j = order[t]
                    if j == i:
                        continue
                    dx = pos[j, 0] - pos[i, 0]
                    dy = pos[j, 1] - pos[i, 1]
                    d2 = dx * dx + dy * dy
                    if d2 >= r2:
                        continue
                    c += 1
                    if fill:
                        out_i[w] = i
                        out_j[w] = j
                        out_d[w] = math.sqrt(d2)
                        out_x[w] = dx
                        out_y[w] = dy
                        w += 1
        counts[q] = c


@njit(cache=True)
def ball_pairs(
    pos: np.ndarray,
    radius: float,
    queries: np.ndarray,
    grid: tuple[
        np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, int, int, np.ndarray
    ],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every (query robot, other robot) pair with distance < radius.

    Returns (i, j, dist, dx, dy), grouped by query in query order; two passes
    (count, then fill) so the output is allocated once.
    """
    r2 = radius * radius
    counts = np.zeros(queries.shape[0], dtype=np.int64)
    e_i = np.empty(0, dtype=np.int64)
    e_f = np.empty(0)
    _scan_balls(pos, r2, queries, grid, counts, e_i, e_i, e_f, e_f, e_f, False)
    total = counts.sum()
    oi = np.empty(total, dtype=np.int64)
    oj = np.empty(total, dtype=np.int64)
    od = np.empty(total)
    ox = np.empty(total)
    oy = np.empty(total)
    _scan_balls(pos, r2, queries, grid, counts, oi, oj, od, ox, oy, True)
    return oi, oj, od, ox, oy
