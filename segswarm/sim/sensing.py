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
from dataclasses import dataclass

import numpy as np
from numba import njit

from segswarm.sim.neighbors import Neighbors

_BOUNDARY_EPS = 1e-9


@dataclass(frozen=True)
class SensorReading:
    """What the sensors of k observer robots give at one step.

    Attributes:
        counts: (k, 2q) signed sector counts (local, or global: every robot).
        has_mate: (k,) bool, an own-group robot within r2 (always local).
        other_sectors: (k,) angular sectors holding an other-group robot within
            r2 (always local; "captured" counts these).
    """

    counts: np.ndarray
    has_mate: np.ndarray
    other_sectors: np.ndarray


def sector_centres(q: int) -> np.ndarray:
    """alpha_j = pi/q + j*2pi/q - pi (paper eq. 3, 0-based), shape (q,)."""
    return math.pi / q + np.arange(q) * (2 * math.pi / q) - math.pi


@njit(cache=True)
def _sector(dx: float, dy: float, q: int) -> int:
    s = math.floor((math.atan2(dy, dx) + math.pi) * (q / (2 * math.pi)) + _BOUNDARY_EPS)
    return int(s) % q


@njit(cache=True)
def _sensor_pass(
    k: int,
    pair_row: np.ndarray,
    pair_j: np.ndarray,
    pair_d: np.ndarray,
    pair_dx: np.ndarray,
    pair_dy: np.ndarray,
    own_group: np.ndarray,
    groups: np.ndarray,
    r1: float,
    q: int,
    local_counts: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    counts = np.zeros((k, 2 * q))
    mate = np.zeros(k, dtype=np.bool_)
    occupied = np.zeros((k, q), dtype=np.bool_)
    for t in range(pair_row.shape[0]):
        row = pair_row[t]
        sec = _sector(pair_dx[t], pair_dy[t], q)
        same = groups[pair_j[t]] == own_group[row]
        if same:
            mate[row] = True
        else:
            occupied[row, sec] = True
        if local_counts:
            region = 0 if pair_d[t] < r1 else 1
            counts[row, region * q + sec] += 1.0 if same else -1.0
    return counts, mate, occupied.sum(axis=1)


@njit(cache=True)
def _global_counts(
    observers: np.ndarray, pos: np.ndarray, groups: np.ndarray, r1: float, q: int
) -> np.ndarray:
    counts = np.zeros((observers.shape[0], 2 * q))
    for row in range(observers.shape[0]):
        i = observers[row]
        for j in range(pos.shape[0]):
            if j == i:
                continue
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            region = 0 if math.sqrt(dx * dx + dy * dy) < r1 else 1
            sec = _sector(dx, dy, q)
            counts[row, region * q + sec] += 1.0 if groups[j] == groups[i] else -1.0
    return counts


def learner_sensor(
    observers: np.ndarray,
    groups: np.ndarray,
    neighbors: Neighbors,
    r1: float,
    q: int,
    *,
    global_sensing: bool = False,
) -> SensorReading:
    """Everything a learner's sensor gives, one row per observer robot."""
    obs = np.ascontiguousarray(observers, dtype=np.int64)
    pairs = neighbors.around(obs)
    # around() groups pairs by query: map each pair back to its observer's row.
    row_of = np.full(groups.shape[0], -1, dtype=np.int64)
    row_of[obs] = np.arange(obs.shape[0])
    counts, mate, other = _sensor_pass(
        obs.shape[0],
        row_of[pairs.i],
        pairs.j,
        pairs.dist,
        np.ascontiguousarray(pairs.offset[:, 0]),
        np.ascontiguousarray(pairs.offset[:, 1]),
        groups[obs],
        groups,
        r1,
        q,
        not global_sensing,
    )
    if global_sensing:
        counts = _global_counts(obs, neighbors.positions, groups, r1, q)
    return SensorReading(counts=counts, has_mate=mate, other_sectors=other)
