"""The learner's sensor: signed robot counts in 2q global-frame sectors.

Sector j covers angles [-pi + j*2pi/q, -pi + (j+1)*2pi/q) of the offset from the
observer to the sensed robot (an angle of exactly +pi wraps to sector 0, the same
direction as -pi). Region 1 (sigma_1) is ``dist < r1``; region 2 (sigma_2) is
``r1 <= dist < r2`` under local sensing and ``dist >= r1`` (every other robot in the
world) under global sensing. Each count is +1 for a robot of the observer's group
and -1 for a robot of another group, so the observation is
``(s^1_1..s^1_q, s^2_1..s^2_q)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from segswarm.sim.grid import SPLIT, cell_range

_BOUNDARY_EPS = 1e-9


def sector_of(dx: np.ndarray, dy: np.ndarray, q: int) -> np.ndarray:
    """Global-frame sector index in [0, q) of offsets (dx, dy)."""
    ang = np.arctan2(dy, dx)
    # The tolerance puts a robot lying exactly on a boundary (within float error
    # of atan2) into the upper sector, as the half-open definition says.
    sec = np.floor((ang + math.pi) * (q / (2 * math.pi)) + _BOUNDARY_EPS)
    sec = sec.astype(np.intp)
    return sec % q


def sector_centres(q: int) -> np.ndarray:
    """alpha_j = pi/q + j*2pi/q - pi (paper eq. 3, 0-based), shape (q,)."""
    return math.pi / q + np.arange(q) * (2 * math.pi / q) - math.pi


@njit(cache=True)
def _sector(dx: float, dy: float, q: int) -> int:
    s = math.floor((math.atan2(dy, dx) + math.pi) * (q / (2 * math.pi)) + _BOUNDARY_EPS)
    return int(s) % q


@njit(cache=True)
def sensor_kernel(
    observers: np.ndarray,
    pos: np.ndarray,
    groups: np.ndarray,
    r1: float,
    r2: float,
    q: int,
    global_sensing: bool,
    grid: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, int, int],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Everything a learner's sensor gives, in one compiled pass per observer.

    Returns:
        counts: (k, 2q) signed sector counts (local or global, as :func:`sense`).
        mate: (k,) bool, an own-group robot within r2 (always local).
        other_sectors: (k,) number of angular sectors holding an other-group robot
            within r2 (always local; "captured" counts these).
    """
    k = observers.shape[0]
    counts = np.zeros((k, 2 * q))
    mate = np.zeros(k, dtype=np.bool_)
    other_sectors = np.zeros(k, dtype=np.int64)
    occupied = np.zeros(q, dtype=np.bool_)
    cx, cy, order, skeys, x0, y0, height = grid
    reach = SPLIT
    r2sq = r2 * r2
    for row in range(k):
        i = observers[row]
        occupied[:] = False
        for ox in range(-reach, reach + 1):
            for oy in range(-reach, reach + 1):
                key = (cx[i] + ox - x0) * height + (cy[i] + oy - y0)
                lo, hi = cell_range(skeys, key)
                for t in range(lo, hi):
                    j = order[t]
                    if j == i:
                        continue
                    dx = pos[j, 0] - pos[i, 0]
                    dy = pos[j, 1] - pos[i, 1]
                    d2 = dx * dx + dy * dy
                    if d2 >= r2sq:
                        continue
                    sec = _sector(dx, dy, q)
                    same = groups[j] == groups[i]
                    if same:
                        mate[row] = True
                    else:
                        occupied[sec] = True
                    if not global_sensing:
                        region = 0 if math.sqrt(d2) < r1 else 1
                        counts[row, region * q + sec] += 1.0 if same else -1.0
        other_sectors[row] = occupied.sum()
        if global_sensing:
            for j in range(pos.shape[0]):
                if j == i:
                    continue
                dx = pos[j, 0] - pos[i, 0]
                dy = pos[j, 1] - pos[i, 1]
                region = 0 if math.sqrt(dx * dx + dy * dy) < r1 else 1
                sec = _sector(dx, dy, q)
                counts[row, region * q + sec] += 1.0 if groups[j] == groups[i] else -1.0
    return counts, mate, other_sectors
