"""The one contact rule: physics contacts or centres closer than two radii."""

from __future__ import annotations

import numpy as np

from segswarm.sim.contacts import in_contact, pair_codes, touching_pairs
from segswarm.sim.neighbors import find_neighbors

R = 0.1


def test_centre_distance_and_physics_pairs_are_united():
    pos = np.array(
        [
            [0.0, 0.0],  # 0
            [0.19, 0.0],  # 1: 0.19 from robot 0 < 2R, touching
            [5.0, 0.0],  # 2
            [5.2, 0.0],  # 3: exactly 2R from robot 2, not by centre distance
            [0.0, 0.3],  # 4: 0.3 from robot 0, 0.354 from robot 1
        ]
    )
    nb = find_neighbors(pos, 1.5, 10)
    physics = np.array([[2, 3], [0, 1]])  # unsorted, and (0, 1) found both ways
    pairs = touching_pairs(physics, nb, R)
    assert pairs.tolist() == [[0, 1], [2, 3]]
    assert touching_pairs(np.zeros((0, 2), dtype=np.intp), nb, R).tolist() == [[0, 1]]


def test_nothing_touching_gives_an_empty_int_array():
    pos = np.array([[0.0, 0.0], [1.0, 0.0]])
    pairs = touching_pairs(
        np.zeros((0, 2), dtype=np.intp), find_neighbors(pos, 1.5, 4), R
    )
    assert pairs.shape == (0, 2) and pairs.dtype.kind == "i"


def test_in_contact_and_codes():
    pairs = np.array([[0, 3], [2, 3]])
    assert in_contact(pairs, 5).tolist() == [True, False, True, True, False]
    assert pair_codes(pairs, 5) == {0 * 5 + 3, 2 * 5 + 3}
    assert pair_codes(np.zeros((0, 2), dtype=np.intp), 5) == set()
