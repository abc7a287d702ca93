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

from segswarm.sim.grid import ball_pairs, build_grid, knn_grid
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


@njit(cache=True)
def _sense_kernel(
    pos: np.ndarray,
    groups: np.ndarray,
    goals: np.ndarray,
    learners: np.ndarray,
    r1: float,
    r2: float,
    k: int,
    q: int,
    local_counts: bool,
):  # numba infers the result: the grid and seven arrays
    grid = build_grid(pos, r2)
    knn, knn_dist = knn_grid(pos, r2, k, grid)
    pi, pj, pd, px, py = ball_pairs(pos, r2, learners, grid)
    n, j = pos.shape[0], learners.shape[0]
    row_of = np.full(n, -1, dtype=np.int64)
    own = np.empty(j, dtype=groups.dtype)
    goal_distance = np.empty(j)
    for row in range(j):
        r = learners[row]
        row_of[r] = row
        own[row] = groups[r]
        dx = pos[r, 0] - goals[groups[r], 0]
        dy = pos[r, 1] - goals[groups[r], 1]
        goal_distance[row] = math.sqrt(dx * dx + dy * dy)
    counts, mate, other = _sensor_pass(
        j, row_of[pi], pj, pd, px, py, own, groups, r1, q, local_counts
    )
    # Each group's mean distance to its goal, summed in robot order.
    m = goals.shape[0]
    total = np.zeros(m)
    members = np.zeros(m)
    for i in range(n):
        g = groups[i]
        dx = pos[i, 0] - goals[g, 0]
        dy = pos[i, 1] - goals[g, 1]
        total[g] += math.sqrt(dx * dx + dy * dy)
        members[g] += 1.0
    group_distance = total / np.maximum(members, 1.0)
    return (
        grid,
        knn,
        knn_dist,
        goal_distance,
        group_distance,
        counts,
        mate,
        other,
    )


def sense_step(
    positions: np.ndarray,
    groups: np.ndarray,
    goals: np.ndarray,
    observers: np.ndarray,
    r1: float,
    r2: float,
    k: int,
    q: int,
    *,
    global_sensing: bool = False,
) -> tuple[Neighbors, np.ndarray, np.ndarray, SensorReading]:
    """A step's sensing in one compiled call.

    The same numbers as :func:`segswarm.sim.neighbors.find_neighbors`, the
    observers' goal distances, :func:`segswarm.sim.metrics.group_goal_distance`
    and :func:`learner_sensor` computed one after the other (a test checks it,
    bit for bit), without a Python round trip between them.

    Returns:
        (the neighbour search, (j,) each observer's distance to its group's
        goal, (m,) each group's mean distance to its goal, the observers'
        sensor reading).
    """
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    obs = np.ascontiguousarray(observers, dtype=np.int64)
    grid, knn, knn_dist, goal_d, group_d, counts, mate, other = _sense_kernel(
        pos,
        groups,
        np.ascontiguousarray(goals, dtype=np.float64),
        obs,
        float(r1),
        float(r2),
        int(k),
        int(q),
        not global_sensing,
    )
    if global_sensing:
        counts = _global_counts(obs, pos, groups, r1, q)
    neighbors = Neighbors(
        positions=pos, radius=float(r2), knn=knn, knn_dist=knn_dist, _grid=grid
    )
    return (
        neighbors,
        goal_d,
        group_d,
        SensorReading(counts=counts, has_mate=mate, other_sectors=other),
    )
