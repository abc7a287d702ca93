"""One neighbour search per step, reused by sensing, metrics and the policies.

A KD-tree (scipy's ``cKDTree``, compiled) finds every pair of robots closer than
a radius in O(n log n); everything downstream is array arithmetic on those pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class Neighbors:
    """All ordered pairs (i, j), i != j, with ``dist < radius``; sorted by i, dist.

    Attributes:
        i: (P,) observer robot of each pair.
        j: (P,) neighbour robot of each pair.
        dist: (P,) centre distance, m.
        offset: (P, 2) ``pos[j] - pos[i]``.
        radius: The search radius.
        knn: (n, k) the k nearest neighbours of each robot within ``radius``,
            nearest first, -1 where there are fewer.
    """

    i: np.ndarray
    j: np.ndarray
    dist: np.ndarray
    offset: np.ndarray
    radius: float
    knn: np.ndarray


def find_neighbors(positions: np.ndarray, radius: float, k: int) -> Neighbors:
    """Pairs of robots closer than ``radius`` and each robot's k nearest of them."""
    n = positions.shape[0]
    if n > 1:
        half = cKDTree(positions).query_pairs(radius, output_type="ndarray")
    else:
        half = np.zeros((0, 2), dtype=np.intp)
    i = np.concatenate([half[:, 0], half[:, 1]]).astype(np.intp)
    j = np.concatenate([half[:, 1], half[:, 0]]).astype(np.intp)
    offset = positions[j] - positions[i]
    dist = np.sqrt(offset[:, 0] ** 2 + offset[:, 1] ** 2)
    # query_pairs is inclusive (<= r); sensing regions are half-open (< r).
    keep = dist < radius
    # Sort by observer, then distance, then index: a total order, so ties between
    # equidistant neighbours resolve the same way on every run.
    order = np.lexsort((j[keep], dist[keep], i[keep]))
    i, j, dist, offset = i[keep][order], j[keep][order], dist[keep][order], (
        offset[keep][order]
    )
    starts = np.searchsorted(i, np.arange(n))
    rank = np.arange(i.shape[0]) - starts[i]
    sel = rank < k
    knn = np.full((n, k), -1, dtype=np.intp)
    knn[i[sel], rank[sel]] = j[sel]
    return Neighbors(i=i, j=j, dist=dist, offset=offset, radius=radius, knn=knn)

