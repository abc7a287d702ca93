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

from segswarm.sim.neighbors import Pairs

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


def _accumulate(
    rows: np.ndarray,
    same: np.ndarray,
    region: np.ndarray,
    sector: np.ndarray,
    n_obs: int,
    q: int,
) -> np.ndarray:
    flat = rows * (2 * q) + region * q + sector
    sign = np.where(same, 1.0, -1.0)
    counts = np.bincount(flat, weights=sign, minlength=n_obs * 2 * q)
    return counts.reshape(n_obs, 2 * q)


def sense(
    observers: np.ndarray,
    positions: np.ndarray,
    groups: np.ndarray,
    pairs: Pairs,
    r1: float,
    q: int,
    *,
    global_sensing: bool = False,
) -> np.ndarray:
    """Signed sector counts for each observer robot.

    Args:
        observers: (k,) robot indices that sense.
        positions: (n, 2) positions.
        groups: (n,) group of each robot.
        pairs: Pairs within r2 around (at least) the observers; used under local
            sensing.
        r1: Inner radius.
        q: Sectors per region.
        global_sensing: Count every robot in the world (region 2 = beyond r1).

    Returns:
        (k, 2q) float64 counts.
    """
    k = observers.shape[0]
    if k == 0:
        return np.zeros((0, 2 * q))
    if global_sensing:
        n = positions.shape[0]
        rows = np.repeat(np.arange(k), n)
        obs_rob = observers[rows]
        other = np.tile(np.arange(n), k)
        keep = other != obs_rob
        rows, obs_rob, other = rows[keep], obs_rob[keep], other[keep]
        off = positions[other] - positions[obs_rob]
        dist = np.hypot(off[:, 0], off[:, 1])
    else:
        # Map each pair's observer robot to its row among the observers.
        row_of = np.full(positions.shape[0], -1, dtype=np.intp)
        row_of[observers] = np.arange(k)
        rows = row_of[pairs.i]
        keep = rows >= 0
        rows = rows[keep]
        obs_rob, other = pairs.i[keep], pairs.j[keep]
        off, dist = pairs.offset[keep], pairs.dist[keep]
    region = (dist >= r1).astype(np.intp)
    sector = sector_of(off[:, 0], off[:, 1], q)
    same = groups[other] == groups[obs_rob]
    return _accumulate(rows, same, region, sector, k, q)
