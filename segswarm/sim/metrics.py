"""Swarm-quality metrics: segregation (Kumar et al.), mixing, integrity.

Two groups X, Y are segregated iff d_XX < d_XY and d_YY < d_XY, where d_XY is the
mean distance ||q_i - q_j|| over i in X, j in Y (over i != j when X = Y). The
paper's eq. 1 omits the norm; segswarm uses it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from segswarm.sim.neighbors import Pairs


def mean_group_distances(
    positions: np.ndarray, groups: np.ndarray, n_groups: int
) -> np.ndarray:
    """(m, m) matrix of mean inter-robot distances d_XY between groups.

    All n(n-1)/2 distances, summed per group pair in one compiled pass.
    """
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    grp = np.ascontiguousarray(groups, dtype=np.int64)
    sums = _pair_distance_sums(pos, grp, n_groups)
    counts = np.bincount(grp, minlength=n_groups).astype(np.float64)
    pairs = np.outer(counts, counts)
    np.fill_diagonal(pairs, counts * (counts - 1))
    return sums / np.maximum(pairs, 1)


@njit(cache=True)
def _pair_distance_sums(pos: np.ndarray, grp: np.ndarray, m: int) -> np.ndarray:
    sums = np.zeros((m, m))
    n = pos.shape[0]
    for i in range(n):
        gi = grp[i]
        xi, yi = pos[i, 0], pos[i, 1]
        for j in range(i + 1, n):
            dx = pos[j, 0] - xi
            dy = pos[j, 1] - yi
            sums[gi, grp[j]] += math.sqrt(dx * dx + dy * dy)
    # Each unordered pair counted once: symmetrise (the diagonal counts i<j
    # only, so double it to match the ordered-pair count n_X (n_X - 1)).
    return sums + sums.T


def segregation_subsample(
    groups: np.ndarray, n_groups: int, size: int, rng: np.random.Generator
) -> np.ndarray:
    """``size`` random robots of each group, sorted within it, group after group.

    The all-pairs segregation test costs n² distances; a fixed per-group
    subsample keeps it cheap for huge groups.
    """
    picks = [
        np.sort(rng.choice(np.flatnonzero(groups == g), size, replace=False))
        for g in range(n_groups)
    ]
    return np.concatenate(picks)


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
    """The swarm is segregated iff every pair of groups is (one compiled pass)."""
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    grp = np.ascontiguousarray(groups, dtype=np.int64)
    return bool(_all_segregated(pos, grp, n_groups))


@njit(cache=True)
def _all_segregated(pos: np.ndarray, grp: np.ndarray, m: int) -> bool:
    sums = _pair_distance_sums(pos, grp, m)
    counts = np.zeros(m)
    for i in range(grp.shape[0]):
        counts[grp[i]] += 1.0
    diag = np.empty(m)
    for x in range(m):
        diag[x] = sums[x, x] / max(counts[x] * (counts[x] - 1.0), 1.0)
    for x in range(m):
        for y in range(x + 1, m):
            d_xy = sums[x, y] / max(counts[x] * counts[y], 1.0)
            if not (diag[x] < d_xy and diag[y] < d_xy):
                return False
    return True


def mixing(pairs: Pairs, groups: np.ndarray, r1: float) -> float:
    """Mean fraction of other-group robots among each robot's neighbours within r1.

    Averaged over robots with at least one neighbour within r1; 0 when none has.
    ``pairs`` must hold all pairs within some radius >= r1.
    """
    close = pairs.dist < r1
    i, j = pairs.i[close], pairs.j[close]
    n = groups.shape[0]
    total = np.bincount(i, minlength=n)
    other = np.bincount(i, weights=(groups[i] != groups[j]).astype(float), minlength=n)
    has = total > 0
    if not has.any():
        return 0.0
    return float((other[has] / total[has]).mean())


def has_mate(pairs: Pairs, groups: np.ndarray) -> np.ndarray:
    """(n,) bool: robot has a group-mate among its pairs (within r2)."""
    same = groups[pairs.i] == groups[pairs.j]
    return np.bincount(pairs.i[same], minlength=groups.shape[0]) > 0


def integrity(pairs: Pairs, groups: np.ndarray) -> float:
    """Fraction of robots that have a group-mate within r2 (``pairs``: all of them)."""
    return float(has_mate(pairs, groups).mean())


def group_goal_distance(
    positions: np.ndarray, groups: np.ndarray, goals: np.ndarray
) -> np.ndarray:
    """(m,) mean distance of each group's robots to its goal (paper eq. 2, normed)."""
    d = np.linalg.norm(positions - goals[groups], axis=1)
    m = goals.shape[0]
    return np.bincount(groups, weights=d, minlength=m) / np.maximum(
        np.bincount(groups, minlength=m), 1
    )
