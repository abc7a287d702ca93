"""Swarm-quality metrics: segregation (Kumar et al.), mixing, integrity.

Two groups X, Y are segregated iff d_XX < d_XY and d_YY < d_XY, where d_XY is the
mean distance ||q_i - q_j|| over i in X, j in Y (over i != j when X = Y). The
paper's eq. 1 omits the norm; segswarm uses it.
"""

from __future__ import annotations

import numpy as np

from segswarm.sim.neighbors import Neighbors


def mean_group_distances(
    positions: np.ndarray, groups: np.ndarray, n_groups: int
) -> np.ndarray:
    """(m, m) matrix of mean inter-robot distances d_XY between groups.

    Costs O(n^2) distances in blocks of one group against all, so memory stays
    O(n * n/m); used for a few metrics per step, not in the physics loop.
    """
    d = np.zeros((n_groups, n_groups))
    counts = np.bincount(groups, minlength=n_groups)
    for x in range(n_groups):
        px = positions[groups == x]
        dist = np.sqrt(((px[:, None, :] - positions[None, :, :]) ** 2).sum(-1))
        sums = np.zeros(n_groups)
        np.add.at(sums, groups, dist.sum(axis=0))
        pairs = counts * counts[x]
        pairs[x] = counts[x] * (counts[x] - 1)
        d[x] = sums / np.maximum(pairs, 1)
    return d


def segregated_pairs(d: np.ndarray) -> np.ndarray:
    """(m, m) bool: group pair (X, Y) segregated; the diagonal is True."""
    diag = np.diag(d)
    seg = (diag[:, None] < d) & (diag[None, :] < d)
    np.fill_diagonal(seg, True)
    return seg


def pairwise_segregation(seg: np.ndarray) -> float:
    """Fraction of unordered group pairs that are segregated (1.0 for one group)."""
    m = seg.shape[0]
    if m < 2:
        return 1.0
    iu = np.triu_indices(m, k=1)
    return float(seg[iu].mean())


def is_segregated(positions: np.ndarray, groups: np.ndarray, n_groups: int) -> bool:
    """The swarm is segregated iff every pair of groups is."""
    return bool(segregated_pairs(mean_group_distances(positions, groups, n_groups)).all())


def mixing(neighbors: Neighbors, groups: np.ndarray, r1: float) -> float:
    """Mean fraction of other-group robots among each robot's neighbours within r1.

    Averaged over robots with at least one neighbour within r1; 0 when none has.
    """
    close = neighbors.dist < r1
    i, j = neighbors.i[close], neighbors.j[close]
    n = groups.shape[0]
    total = np.bincount(i, minlength=n)
    other = np.bincount(i, weights=(groups[i] != groups[j]).astype(float), minlength=n)
    has = total > 0
    if not has.any():
        return 0.0
    return float((other[has] / total[has]).mean())


def has_mate(neighbors: Neighbors, groups: np.ndarray) -> np.ndarray:
    """(n,) bool: robot has a group-mate closer than the neighbour radius (r2)."""
    same = groups[neighbors.i] == groups[neighbors.j]
    return np.bincount(neighbors.i[same], minlength=groups.shape[0]) > 0


def integrity(neighbors: Neighbors, groups: np.ndarray) -> float:
    """Fraction of robots that have a group-mate within r2."""
    return float(has_mate(neighbors, groups).mean())


def group_goal_distance(
    positions: np.ndarray, groups: np.ndarray, goals: np.ndarray
) -> np.ndarray:
    """(m,) mean distance of each group's robots to its goal (paper eq. 2, normed)."""
    d = np.linalg.norm(positions - goals[groups], axis=1)
    m = goals.shape[0]
    return np.bincount(groups, weights=d, minlength=m) / np.maximum(
        np.bincount(groups, minlength=m), 1
    )
