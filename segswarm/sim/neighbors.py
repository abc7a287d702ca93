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
    """This step's neighbourhoods within ``radius``.

    Attributes:
        i: (P,) observer robot of each ordered pair (i != j, ``dist < radius``);
            pairs come in no particular but deterministic order.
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
    tree = cKDTree(positions)
    if n > 1:
        half = tree.query_pairs(radius, output_type="ndarray")
    else:
        half = np.zeros((0, 2), dtype=np.intp)
    i = np.concatenate([half[:, 0], half[:, 1]]).astype(np.intp)
    j = np.concatenate([half[:, 1], half[:, 0]]).astype(np.intp)
    offset = positions[j] - positions[i]
    dist = np.sqrt(offset[:, 0] ** 2 + offset[:, 1] ** 2)
    # query_pairs is inclusive (<= r); sensing regions are half-open (< r).
    keep = dist < radius
    if not keep.all():
        i, j, dist, offset = i[keep], j[keep], dist[keep], offset[keep]
    return Neighbors(
        i=i,
        j=j,
        dist=dist,
        offset=offset,
        radius=radius,
        knn=_knn(tree, positions, radius, k),
    )


def _knn(tree: cKDTree, positions: np.ndarray, radius: float, k: int) -> np.ndarray:
    n = positions.shape[0]
    kk = min(k + 1, n)
    d, idx = tree.query(positions, k=kk, distance_upper_bound=radius)
    d, idx = d.reshape(n, kk), idx.reshape(n, kk)
    valid = (d < radius) & (idx < n)
    own = np.arange(n)[:, None]
    if np.array_equal(idx[:, 0], own[:, 0]):
        idx, valid = idx[:, 1:], valid[:, 1:]
    else:
        # A coincident robot may be listed before self: drop self wherever it is,
        # keeping the others' order (a stable sort of the "is self" flag).
        not_self = valid & (idx != own)
        order = np.argsort(~not_self, axis=1, kind="stable")[:, : kk - 1]
        idx = np.take_along_axis(idx, order, axis=1)
        valid = np.take_along_axis(not_self, order, axis=1)
    out = np.where(valid, idx, -1).astype(np.intp)
    if out.shape[1] < k:
        out = np.concatenate([out, np.full((n, k - out.shape[1]), -1, np.intp)], axis=1)
    return out
