"""Segregation, mixing and integrity against hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

from segswarm.config import SegregationConfig
from segswarm.sim.metrics import (
    group_goal_distance,
    integrity,
    is_segregated,
    mean_group_distances,
    mixing,
    pairwise_segregation,
    segregated_pairs,
)
from segswarm.sim.neighbors import find_neighbors
from segswarm.sim.spawn import spawn


def test_mean_group_distances_by_hand():
    pos = np.array([[0, 0], [1, 0], [10, 0], [11, 0]], dtype=float)
    groups = np.array([0, 0, 1, 1])
    d = mean_group_distances(pos, groups, 2)
    # d_00 = d_11 = 1 (i != j); d_01 = mean(10, 11, 9, 10) = 10.
    assert d == pytest.approx(np.array([[1.0, 10.0], [10.0, 1.0]]))
    assert is_segregated(pos, groups, 2)


def test_interleaved_groups_are_not_segregated():
    pos = np.array([[0, 0], [2, 0], [1, 0], [3, 0]], dtype=float)
    groups = np.array([0, 0, 1, 1])
    d = mean_group_distances(pos, groups, 2)
    # d_00 = d_11 = 2; d_01 = (1 + 3 + 1 + 1) / 4 = 1.5 < 2.
    assert d[0, 1] == pytest.approx(1.5) and d[0, 0] == pytest.approx(2.0)
    assert not is_segregated(pos, groups, 2)


def test_pairwise_fraction():
    # Groups 0 and 1 far apart; group 2 interleaved with group 1.
    pos = np.array([[0, 0], [1, 0], [20, 0], [22, 0], [21, 0], [23, 0]], dtype=float)
    groups = np.array([0, 0, 1, 1, 2, 2])
    seg = segregated_pairs(mean_group_distances(pos, groups, 3))
    assert seg[0, 1] and seg[0, 2] and not seg[1, 2]
    assert pairwise_segregation(seg) == pytest.approx(2 / 3)


def test_mixing_and_integrity_by_hand():
    # Robot 0 (g0) has neighbours 1 (g0) and 2 (g1) within r1; robot 3 (g1) is alone.
    pos = np.array([[0, 0], [0.3, 0], [0, 0.3], [10, 10]], dtype=float)
    groups = np.array([0, 0, 1, 1])
    nb = find_neighbors(pos, 1.5, 10)
    # Within r1: 0 -> {1, 2}: 1/2 other; 1 -> {0, 2}: 1/2; 2 -> {0, 1}: 2/2.
    assert mixing(nb.pairs, groups, 0.5) == pytest.approx((0.5 + 0.5 + 1.0) / 3)
    # Robots 0, 1 have a mate within r2; robots 2, 3 have none.
    assert integrity(nb.pairs, groups) == pytest.approx(0.5)


def test_group_goal_distance():
    pos = np.array([[0, 0], [0, 2], [5, 5], [5, 7]], dtype=float)
    groups = np.array([0, 0, 1, 1])
    goals = np.array([[0, 1], [5, 5]], dtype=float)
    assert group_goal_distance(pos, groups, goals) == pytest.approx([1.0, 1.0])


@pytest.mark.parametrize("layout", ["circle", "line"])
@pytest.mark.parametrize("m", [1, 2, 3, 4, 8])
@pytest.mark.parametrize("r", [5, 10, 15, 20, 25])
def test_every_layout_starts_segregated(layout, m, r):
    cfg = SegregationConfig(n_groups=m, robots_per_group=r, layout=layout)
    for seed in range(3):
        scene = spawn(cfg, np.random.default_rng(seed))
        if m > 1:
            assert is_segregated(scene.positions, scene.groups, m)
        d = np.sqrt(((scene.positions[:, None] - scene.positions[None]) ** 2).sum(-1))
        np.fill_diagonal(d, np.inf)
        assert d.min() >= cfg.spawn_spacing - 1e-9  # no overlap, spacing kept
        nb = find_neighbors(scene.positions, cfg.r2, cfg.max_neighbors)
        assert integrity(nb.pairs, scene.groups) == 1.0  # nobody starts lost
        assert np.bincount(scene.groups).tolist() == [r] * m
