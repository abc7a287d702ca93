"""One neighbour search per step, reused by sensing, metrics and the policies.

A uniform grid of cells of side ``radius`` (compiled, :mod:`segswarm.sim.grid`)
gives every robot's k nearest neighbours in O(n). Pairs around a few robots (the
learners' sensors) or around all of them (swarm metrics) are queried from the
same grid on demand, so the per-step cost does not grow with crowd density.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from segswarm.sim.grid import ball_pairs, build_grid, knn_grid


@dataclass(frozen=True)
class Pairs:
    """Ordered pairs (i, j), i != j, with ``dist < radius``, grouped by i.

    Attributes:
        i: (P,) observer robot of each pair.
        j: (P,) neighbour robot.
        dist: (P,) centre distance, m.
        offset: (P, 2) ``pos[j] - pos[i]``.
    """

    i: np.ndarray
    j: np.ndarray
    dist: np.ndarray
    offset: np.ndarray


@dataclass(frozen=True)
class Neighbors:
    """This step's neighbourhoods within ``radius``.

    Attributes:
        positions: (n, 2) the positions searched.
        radius: The search radius (r2).
        knn: (n, k) each robot's k nearest neighbours within ``radius``, nearest
            first (ties by index), -1 where there are fewer.
        knn_dist: (n, k) their distances, inf where padded.
    """

    positions: np.ndarray
    radius: float
    knn: np.ndarray
    knn_dist: np.ndarray
    _grid: tuple = field(repr=False)

    def around(self, robots: np.ndarray) -> Pairs:
        """All pairs (robot, other) within ``radius`` for the given robots."""
        q = np.ascontiguousarray(robots, dtype=np.int64)
        i, j, d, dx, dy = ball_pairs(self.positions, self.radius, q, self._grid)
        return Pairs(i=i, j=j, dist=d, offset=np.stack([dx, dy], axis=1))

    @cached_property
    def pairs(self) -> Pairs:
        """All pairs within ``radius`` (computed on first use)."""
        return self.around(np.arange(self.positions.shape[0]))


def find_neighbors(positions: np.ndarray, radius: float, k: int) -> Neighbors:
    """Build the grid and every robot's k nearest neighbours within ``radius``."""
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    grid = build_grid(pos, float(radius))
    idx, dist = knn_grid(pos, float(radius), int(k), grid)
    return Neighbors(
        positions=pos, radius=float(radius), knn=idx, knn_dist=dist, _grid=grid
    )
