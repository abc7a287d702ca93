"""The compiled uniform grid: binning, cell lookup (dense and sparse), kNN and balls."""

from __future__ import annotations

import math

import numpy as np
import pytest

from segswarm.sim.grid import SPLIT, ball_pairs, build_grid, cell_range, knn_grid

RADIUS = 1.5


def test_robots_are_binned_into_cells_of_half_the_radius():
    pos = np.array([[0.0, 0.0], [0.74, 0.76], [-0.01, 2.0], [3.0, -1.0]])
    cx, cy, order, skeys, x0, y0, height, starts = build_grid(pos, RADIUS)
    side = RADIUS / SPLIT  # 0.75
    assert cx.tolist() == [math.floor(x / side) for x in pos[:, 0]] == [0, 0, -1, 4]
    assert cy.tolist() == [math.floor(y / side) for y in pos[:, 1]] == [0, 1, 2, -2]
    keys = (cx - x0) * height + (cy - y0)
    assert np.all(np.diff(skeys) >= 0) and skeys.tolist() == keys[order].tolist()
    assert starts.size > 0  # a small box: the dense table


@pytest.mark.parametrize("spread", [3.0, 5000.0])  # dense table, binary search
def test_cell_range_finds_every_robot_of_a_cell(spread):
    rng = np.random.default_rng(1)
    pos = rng.uniform(-spread, spread, size=(40, 2))
    pos[10] = pos[3] + 0.01  # two robots sharing a cell
    cx, cy, order, skeys, x0, y0, height, starts = build_grid(pos, RADIUS)
    assert (starts.size > 0) == (spread < 100)
    for i in range(40):
        key = (cx[i] - x0) * height + (cy[i] - y0)
        lo, hi = cell_range(skeys, starts, key)
        members = set(order[lo:hi].tolist())
        want = {j for j in range(40) if cx[j] == cx[i] and cy[j] == cy[i]}
        assert members == want and i in members
    assert {3, 10} <= set(
        order[slice(*cell_range(skeys, starts, (cx[3] - x0) * height + cy[3] - y0))]
    )
    # A key past every robot's (still inside the padded box) has no robots.
    lo, hi = cell_range(skeys, starts, int(skeys.max()) + 1)
    assert lo == hi


def brute(pos, radius, k):
    n = pos.shape[0]
    d = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    idx = np.full((n, k), -1)
    for i in range(n):
        cand = sorted((d[i, j], j) for j in range(n) if j != i and d[i, j] < radius)
        for c, (_, j) in enumerate(cand[:k]):
            idx[i, c] = j
    return idx, d


@pytest.mark.parametrize(
    ("spread", "n", "k"), [(2.0, 80, 10), (6.0, 50, 3), (5000.0, 30, 4)]
)
def test_knn_grid_matches_brute_force(spread, n, k):
    rng = np.random.default_rng(int(spread))
    pos = rng.uniform(-spread, spread, size=(n, 2))
    if spread > 100:  # make a few neighbourhoods in the sparse case
        pos[:10] = rng.uniform(-1, 1, size=(10, 2))
    grid = build_grid(pos, RADIUS)
    idx, dist = knn_grid(pos, RADIUS, k, grid)
    want, d = brute(pos, RADIUS, k)
    np.testing.assert_array_equal(idx, want)
    rows, cols = np.nonzero(idx >= 0)
    np.testing.assert_allclose(dist[rows, cols], d[rows, idx[rows, cols]], atol=1e-12)
    assert np.all(np.isinf(dist[idx < 0])) and (idx >= 0).any()


def test_knn_ties_are_broken_by_index():
    # Robots 1..4 all at distance 1 from robot 0; k = 2 keeps the two lowest.
    pos = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [0.0, -1.0], [-1.0, 0.0]])
    idx, dist = knn_grid(pos, RADIUS, 2, build_grid(pos, RADIUS))
    assert idx[0].tolist() == [1, 2] and dist[0].tolist() == [1.0, 1.0]


@pytest.mark.parametrize("spread", [3.0, 5000.0])
def test_ball_pairs_match_brute_force(spread):
    rng = np.random.default_rng(7)
    pos = rng.uniform(-spread, spread, size=(50, 2))
    pos[:12] = rng.uniform(-1.5, 1.5, size=(12, 2))
    queries = np.array([5, 0, 30, 5], dtype=np.int64)
    i, j, d, dx, dy = ball_pairs(pos, RADIUS, queries, build_grid(pos, RADIUS))
    _, dd = brute(pos, RADIUS, 1)
    want = [(q, m) for q in queries for m in range(50) if m != q and dd[q, m] < RADIUS]
    assert (
        sorted(zip(i.tolist(), j.tolist(), strict=True)) == sorted(want)
        and len(want) > 0
    )
    # Grouped by query, in query order (the repeated 5 twice).
    count = {
        int(q): sum(1 for p in want if p[0] == q) // list(queries).count(q)
        for q in queries
    }
    assert i.tolist() == [int(q) for q in queries for _ in range(count[int(q)])]
    np.testing.assert_allclose(d, dd[i, j], atol=1e-12)
    np.testing.assert_allclose(np.stack([dx, dy], 1), pos[j] - pos[i])


def test_empty_world():
    pos = np.zeros((0, 2))
    grid = build_grid(pos, RADIUS)
    idx, dist = knn_grid(pos, RADIUS, 3, grid)
    assert idx.shape == (0, 3) and dist.shape == (0, 3)
