"""Which robots touch: the one contact rule of segswarm.

Two robots touch at a control step when the physics reported a contact between
their discs in any substep of it, or when their centres are closer than two
radii after it (an overlap that the contact solver is still undoing). Both the
collision outcome and the episode's contact count use :func:`touching_pairs`.

The centre-distance test looks only at each robot's k nearest neighbours
(``max_neighbors``), the ones this step's search keeps. At most six discs touch
one without overlapping, so the default k = 10 misses nothing the contact
solver lets happen; a k below six may miss some centre-distance touches (the
physics contacts are all counted whatever k).
"""

from __future__ import annotations

import numpy as np

from segswarm.sim.neighbors import Neighbors


def touching_pairs(
    physics_pairs: np.ndarray, neighbors: Neighbors, radius: float | np.ndarray
) -> np.ndarray:
    """(c, 2) sorted unique robot pairs (i < j) whose discs touch at this step.

    Args:
        physics_pairs: (p, 2) pairs (i < j) in contact in any substep, as
            :meth:`segswarm.sim.world.World.step` returns them.
        neighbors: The neighbour search of the positions after the step.
        radius: Robot disc radius, m: scalar, or (n,) each robot's (a pair
            touches below the sum of its two radii).
    """
    if np.ndim(radius):
        r = np.asarray(radius, dtype=np.float64)
        close = neighbors.knn_dist < r[:, None] + r[neighbors.knn]
    else:
        close = neighbors.knn_dist < 2 * radius
    rows, cols = np.nonzero(close)
    centre = np.stack([rows, neighbors.knn[rows, cols]], axis=1)
    centre = centre[centre[:, 0] < centre[:, 1]]
    if not (physics_pairs.size or centre.size):
        return np.zeros((0, 2), dtype=np.intp)
    return np.unique(np.concatenate([physics_pairs, centre]), axis=0)


def in_contact(pairs: np.ndarray, n: int) -> np.ndarray:
    """(n,) bool: the robot is in one of ``pairs``."""
    touched = np.zeros(n, dtype=bool)
    touched[pairs.ravel()] = True
    return touched


def pair_codes(pairs: np.ndarray, n: int) -> set[int]:
    """Each pair (i, j) as the int ``i * n + j``, to compare steps' contacts."""
    return set((pairs[:, 0].astype(np.int64) * n + pairs[:, 1]).tolist())


__all__ = ["in_contact", "pair_codes", "touching_pairs"]
