"""The pymunk world and the neighbour search."""

from __future__ import annotations

import numpy as np
import pytest

from segswarm.config import SegregationConfig
from segswarm.sim.neighbors import find_neighbors
from segswarm.sim.world import World


def test_commanded_velocity_is_integrated_exactly():
    w = World(np.array([[0.0, 0.0], [5.0, 5.0]]), 0.1, 1e-3)
    v = np.array([[1.0, 0.0], [0.0, -0.5]])
    for _ in range(10):
        w.step(v, 0.1, 2)
    assert w.positions == pytest.approx(np.array([[1.0, 0.0], [5.0, 4.5]]))
    assert w.velocities == pytest.approx(v)


def test_contact_reported_and_resolved():
    w = World(np.array([[0.0, 0.0], [0.25, 0.0]]), 0.1, 1e-3)
    pairs = w.step(np.array([[1.0, 0.0], [-1.0, 0.0]]), 0.1, 2)
    assert pairs.tolist() == [[0, 1]]
    # Commanded motion overlaps them (0.25 - 2 * 0.1 = 0.05 apart); once the
    # command stops, pymunk's positional correction separates them.
    assert np.linalg.norm(w.positions[1] - w.positions[0]) < 0.2
    for _ in range(3):
        w.step(np.zeros((2, 2)), 0.1, 2)
    assert np.linalg.norm(w.positions[1] - w.positions[0]) > 0.2 - 0.005


def test_no_contact_when_apart():
    w = World(np.array([[0.0, 0.0], [1.0, 0.0]]), 0.1, 1e-3)
    assert w.step(np.zeros((2, 2)), 0.1, 2).shape == (0, 2)


def test_substep_displacement_at_most_half_radius():
    cfg = SegregationConfig()
    assert cfg.speed * cfg.dt / cfg.substeps <= cfg.robot_radius / 2
    with pytest.raises(ValueError, match="substeps"):
        SegregationConfig(substeps=1)


@pytest.mark.parametrize("seed", range(5))
def test_neighbors_match_brute_force(seed):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 6, size=(150, 2))
    nb = find_neighbors(pos, 1.5, 10)
    pairs = nb.pairs
    d = np.sqrt(((pos[:, None] - pos[None]) ** 2).sum(-1))
    np.fill_diagonal(d, np.inf)
    bi, bj = np.nonzero(d < 1.5)
    assert sorted(zip(pairs.i.tolist(), pairs.j.tolist(), strict=False)) == sorted(
        zip(bi.tolist(), bj.tolist(), strict=False)
    )
    assert pairs.dist == pytest.approx(d[pairs.i, pairs.j])
    for i in range(150):
        # Nearest first, ties broken by index: exactly the lexicographic order.
        expect = [j for j in np.lexsort((np.arange(150), d[i])) if d[i, j] < 1.5][:10]
        assert [j for j in nb.knn[i] if j >= 0] == expect
        assert nb.knn_dist[i, : len(expect)] == pytest.approx(d[i, expect])


def test_neighbors_around_subset_and_far_spread():
    # Robots spread over a huge extent: the grid stays O(n) in memory.
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [1e6, 1e6], [1e6 + 0.5, 1e6], [-3e5, 7.0]])
    nb = find_neighbors(pos, 1.5, 3)
    assert nb.knn[:, 0].tolist() == [1, 0, 3, 2, -1]
    sub = nb.around(np.array([3, 4]))
    assert sub.i.tolist() == [3] and sub.j.tolist() == [2]
    assert sub.offset.tolist() == [[-0.5, 0.0]]
