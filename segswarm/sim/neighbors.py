"""One neighbour search per step, reused by sensing, metrics and the policies.

A uniform grid of cells of side ``radius`` (compiled, :mod:`segswarm.sim.grid`)
gives every robot's k nearest neighbours in O(n). Pairs around a few robots (the
learners' sensors) or around all of them (swarm metrics) are queried from the
same grid on demand, so the per-step cost does not grow with crowd density.

:func:`stack_neighbors` joins the searches of several independent worlds into
one :class:`Neighbors` over all their robots (indices offset per world), which
answers every query as the worlds' own searches would: robots of different
worlds are never neighbours, however close their coordinates.
"""

from __future__ import annotations

from collections.abc import Sequence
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

    Build one with :func:`find_neighbors` (one world) or :func:`stack_neighbors`
    (several worlds side by side).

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
    # One world's grid; empty for a stack, which asks its parts instead.
    _grid: tuple = field(repr=False)
    _parts: tuple[Neighbors, ...] = field(default=(), repr=False)

    def around(self, robots: np.ndarray) -> Pairs:
        """All pairs (robot, other) within ``radius`` for the given robots.

        Pairs are grouped by query robot, in the order of ``robots``.
        """
        q = np.ascontiguousarray(robots, dtype=np.int64).reshape(-1)
        if self._parts:
            return self._around_parts(q)
        i, j, d, dx, dy = ball_pairs(self.positions, self.radius, q, self._grid)
        return Pairs(i=i, j=j, dist=d, offset=np.stack([dx, dy], axis=1))

    @cached_property
    def pairs(self) -> Pairs:
        """All pairs within ``radius`` (computed on first use)."""
        return self.around(np.arange(self.positions.shape[0]))

    def _around_parts(self, q: np.ndarray) -> Pairs:
        sizes = [p.positions.shape[0] for p in self._parts]
        starts = np.concatenate([[0], np.cumsum(sizes)])
        if q.size and (q.min() < 0 or q.max() >= starts[-1]):
            raise IndexError(f"robot index out of range [0, {starts[-1]})")
        world = np.searchsorted(starts, q, side="right") - 1
        # Runs of queries in one world keep the query order across worlds.
        cuts = np.flatnonzero(np.diff(world)) + 1
        found = [_EMPTY_PAIRS]
        for run in np.split(np.arange(q.size), cuts) if q.size else []:
            b = int(world[run[0]])
            part = self._parts[b].around(q[run] - starts[b])
            found.append(
                Pairs(
                    i=part.i + starts[b],
                    j=part.j + starts[b],
                    dist=part.dist,
                    offset=part.offset,
                )
            )
        return Pairs(
            i=np.concatenate([p.i for p in found]),
            j=np.concatenate([p.j for p in found]),
            dist=np.concatenate([p.dist for p in found]),
            offset=np.concatenate([p.offset for p in found]),
        )


_EMPTY_PAIRS = Pairs(
    i=np.zeros(0, dtype=np.int64),
    j=np.zeros(0, dtype=np.int64),
    dist=np.zeros(0),
    offset=np.zeros((0, 2)),
)


def find_neighbors(positions: np.ndarray, radius: float, k: int) -> Neighbors:
    """Build the grid and every robot's k nearest neighbours within ``radius``."""
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    grid = build_grid(pos, float(radius))
    idx, dist = knn_grid(pos, float(radius), int(k), grid)
    return Neighbors(
        positions=pos, radius=float(radius), knn=idx, knn_dist=dist, _grid=grid
    )


def stack_neighbors(parts: Sequence[Neighbors]) -> Neighbors:
    """Several worlds' searches as one over all their robots, world after world.

    Robot ``r`` of world ``b`` becomes robot ``r + (robots in worlds before
    b)``; ``knn``, ``around()`` and ``pairs`` give exactly each world's own
    answers, offset, and never a pair across worlds.

    Raises:
        ValueError: if the parts differ in radius or in k, or there are none.
    """
    if not parts:
        raise ValueError("stack_neighbors needs at least one world")
    radius, k = parts[0].radius, parts[0].knn.shape[1]
    if any(p.radius != radius or p.knn.shape[1] != k for p in parts):
        raise ValueError("stacked worlds must share the search radius and k")
    offsets = np.cumsum([0] + [p.positions.shape[0] for p in parts[:-1]])
    return Neighbors(
        positions=np.concatenate([p.positions for p in parts]),
        radius=radius,
        knn=np.concatenate(
            [
                np.where(p.knn >= 0, p.knn + o, -1)
                for p, o in zip(parts, offsets, strict=True)
            ]
        ),
        knn_dist=np.concatenate([p.knn_dist for p in parts]),
        _grid=(),
        _parts=tuple(parts),
    )
