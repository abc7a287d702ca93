"""The neighbour search against a brute-force all-pairs reference (one world, many)."""

from __future__ import annotations

import numpy as np
import pytest

from segswarm.sim.neighbors import find_neighbors, stack_neighbors

RADIUS, K = 1.5, 10


def brute_pairs(pos, radius, queries):
    """Every (q, j) with 0 < |p_j - p_q| < radius, grouped by query, j ascending."""
    rows = []
    for q in queries:
        d = np.linalg.norm(pos - pos[q], axis=1)
        for j in np.flatnonzero(d < radius):
            if j != q:
                rows.append((int(q), int(j), float(d[j])))
    return rows


def assert_same_rows(got, want):
    """The same (i, j) pairs in the same order, with the same distances."""
    assert [r[:2] for r in got] == [r[:2] for r in want]
    np.testing.assert_allclose([r[2] for r in got], [r[2] for r in want], atol=1e-12)


def brute_knn(pos, radius, k):
    n = pos.shape[0]
    idx = np.full((n, k), -1)
    dist = np.full((n, k), np.inf)
    for i in range(n):
        d = np.linalg.norm(pos - pos[i], axis=1)
        cand = sorted((d[j], j) for j in range(n) if j != i and d[j] < radius)[:k]
        for c, (dj, j) in enumerate(cand):
            idx[i, c], dist[i, c] = j, dj
    return idx, dist


def as_rows(pairs):
    """Pairs as (i, j, dist) rows, in their order."""
    return [
        (int(i), int(j), float(d))
        for i, j, d in zip(pairs.i, pairs.j, pairs.dist, strict=True)
    ]


def by_query_then_j(rows, queries):
    order = {q: t for t, q in enumerate(dict.fromkeys(queries))}
    return sorted(rows, key=lambda r: (order[r[0]], r[1]))


def scene(seed, n=60, spread=3.0):
    return np.random.default_rng(seed).uniform(-spread, spread, size=(n, 2))


@pytest.mark.parametrize("seed", range(5))
def test_knn_matches_brute_force(seed):
    pos = scene(seed, spread=1.0 + seed)
    nb = find_neighbors(pos, RADIUS, K)
    idx, dist = brute_knn(pos, RADIUS, K)
    np.testing.assert_array_equal(nb.knn, idx)
    np.testing.assert_allclose(nb.knn_dist, dist, rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_pairs_and_around_match_brute_force(seed):
    pos = scene(seed)
    nb = find_neighbors(pos, RADIUS, K)
    allq = list(range(len(pos)))
    got = as_rows(nb.pairs)
    want = brute_pairs(pos, RADIUS, allq)
    assert_same_rows(by_query_then_j(got, allq), want)
    assert len(got) == len(want) > 0
    queries = [7, 3, 41, 3]  # any order, repeats allowed
    got = as_rows(nb.around(np.array(queries)))
    # Grouped by query in query order (the repeated 3 twice).
    counts = {q: len(brute_pairs(pos, RADIUS, [q])) for q in queries}
    assert [r[0] for r in got] == [q for q in queries for _ in range(counts[q])]
    expect = [r for q in queries for r in brute_pairs(pos, RADIUS, [q])]
    assert_same_rows(sorted(got), sorted(expect))
    offsets = nb.around(np.array(queries)).offset
    ii, jj = np.array([r[0] for r in got]), np.array([r[1] for r in got])
    np.testing.assert_allclose(offsets, pos[jj] - pos[ii])


def test_pairs_are_grouped_by_query_in_query_order():
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [9.0, 9.0]])
    nb = find_neighbors(pos, RADIUS, K)
    p = nb.around(np.array([2, 0]))
    assert p.i.tolist() == [2, 2, 0, 0]
    assert sorted(p.j[:2].tolist()) == [0, 1] and sorted(p.j[2:].tolist()) == [1, 2]
    assert nb.around(np.array([3])).i.size == 0  # robot 3 is alone


def test_boundary_distance_is_excluded():
    pos = np.array([[0.0, 0.0], [RADIUS, 0.0], [RADIUS - 1e-9, 0.0]])
    nb = find_neighbors(pos, RADIUS, K)
    assert nb.knn[0].tolist()[:2] == [2, -1]
    assert sorted(nb.around(np.array([0])).j.tolist()) == [2]


def world_scenes(sizes, seed=0):
    # All worlds share the same coordinates region: they overlap in space.
    rng = np.random.default_rng(seed)
    return [rng.uniform(-2.0, 2.0, size=(n, 2)) for n in sizes]


@pytest.mark.parametrize("sizes", [(10, 10, 10), (12, 5, 20), (8,)])
def test_stacked_worlds_answer_like_each_world(sizes):
    parts = [find_neighbors(p, RADIUS, K) for p in world_scenes(sizes)]
    stack = stack_neighbors(parts)
    starts = np.concatenate([[0], np.cumsum(sizes)])
    n = starts[-1]
    assert stack.positions.shape == (n, 2)
    for b, part in enumerate(parts):
        rows = slice(starts[b], starts[b + 1])
        want = np.where(part.knn >= 0, part.knn + starts[b], -1)
        np.testing.assert_array_equal(stack.knn[rows], want)
        np.testing.assert_array_equal(stack.knn_dist[rows], part.knn_dist)
    # Every pair stays inside its world, and is exactly that world's pair.
    world = np.searchsorted(starts, np.arange(n), side="right") - 1
    p = stack.pairs
    assert p.i.size > 0 and np.all(world[p.i] == world[p.j])
    want_rows = []
    for b, part in enumerate(parts):
        o = starts[b]
        want_rows += [(i + o, j + o, d) for i, j, d in as_rows(part.pairs)]
    assert_same_rows(as_rows(p), want_rows)


def test_stacked_around_keeps_query_order_across_worlds():
    sizes = (6, 6, 6)
    parts = [find_neighbors(p, RADIUS, K) for p in world_scenes(sizes, seed=3)]
    stack = stack_neighbors(parts)
    queries = np.array([13, 2, 3, 7, 13, 17, 0])
    got = stack.around(queries)
    want_i, want_j = [], []
    for q in queries:
        b, local = divmod(int(q), 6)
        part = parts[b].around(np.array([local]))
        want_i += (part.i + 6 * b).tolist()
        want_j += (part.j + 6 * b).tolist()
    assert got.i.tolist() == want_i and got.j.tolist() == want_j
    assert len(want_i) > 0
    empty = stack.around(np.array([], dtype=np.int64))
    assert empty.i.size == 0 and empty.offset.shape == (0, 2)
    with pytest.raises(IndexError):
        stack.around(np.array([18]))


def test_stack_refuses_mismatched_worlds():
    a = find_neighbors(np.zeros((3, 2)), 1.5, 4)
    with pytest.raises(ValueError, match="radius"):
        stack_neighbors([a, find_neighbors(np.zeros((3, 2)), 1.0, 4)])
    with pytest.raises(ValueError, match="radius and k"):
        stack_neighbors([a, find_neighbors(np.zeros((3, 2)), 1.5, 2)])
    with pytest.raises(ValueError, match="at least one"):
        stack_neighbors([])
