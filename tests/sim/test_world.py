"""The pymunk world and the neighbour search."""

from __future__ import annotations

import pickle

import numpy as np
import pymunk
import pytest

from segswarm.config import SegregationConfig
from segswarm.sim import world as world_module
from segswarm.sim.neighbors import find_neighbors
from segswarm.sim.speculation import near_pairs
from segswarm.sim.world import MAX_COORDINATE, World

R = 0.1
DT = 0.1
SLOP = 1e-3


def _max_overlap(pos: np.ndarray) -> float:
    """Deepest pairwise overlap, in radii (negative: nobody touches)."""
    d = np.sqrt(((pos[:, None] - pos[None]) ** 2).sum(-1))
    np.fill_diagonal(d, np.inf)
    return float((2 * R - d.min()) / R)


def _accepted_speeds(substeps: int) -> list[float]:
    """Speeds up to the fastest one the config accepts at these substeps."""
    limit = 0.5 * R * substeps / DT
    SegregationConfig(speed=limit, substeps=substeps, dt=DT, robot_radius=R)
    with pytest.raises(ValueError, match="substeps"):
        SegregationConfig(speed=limit * 1.01, substeps=substeps, dt=DT, robot_radius=R)
    return sorted({s for s in (0.1, 0.5, 1.0, 2.5) if s < limit} | {limit})


@pytest.mark.parametrize("substeps", [1, 2, 3, 5, 10])
def test_free_robot_moves_exactly_its_command(substeps):
    rng = np.random.default_rng(substeps)
    w = World(np.array([[0.0, 0.0], [50.0, 50.0]]), R, SLOP)
    for _ in range(30):
        v = rng.uniform(-1, 1, size=(2, 2))
        before = w.positions.copy()
        w.step(v, DT, substeps)
        assert np.abs(w.positions - before - v * DT).max() < 1e-12
        assert np.array_equal(w.velocities, v)


def test_free_motion_exact_at_the_coordinate_bound():
    start = np.array([[MAX_COORDINATE, -MAX_COORDINATE], [-MAX_COORDINATE, 0.0]])
    w = World(start, R, SLOP)
    v = np.array([[-0.7, 0.3], [1.0, -1.0]])
    for k in range(1, 21):
        w.step(v, DT, 2)
        # float64 spacing at 1e6 m is 1.2e-10 m.
        assert np.abs(w.positions - start - k * v * DT).max() < 1e-8


@pytest.mark.parametrize("substeps", range(1, 11))
def test_head_on_robots_neither_sink_in_nor_pass(substeps):
    h = DT / substeps
    for speed in _accepted_speeds(substeps):
        # Starting gaps that put the first contact at every phase of a substep
        # and in every substep of a control step.
        phases = np.arange(2 * substeps, 3 * substeps)[:, None] + np.linspace(0, 1, 5)
        for gap in (2 * speed * h * phases).ravel():
            half = R + gap / 2
            w = World(np.array([[-half, 0.0], [half, 0.0]]), R, SLOP)
            v = np.array([[speed, 0.0], [-speed, 0.0]])
            for _ in range(int(gap / (2 * speed * DT)) + 20):
                w.step(v, DT, substeps)
                assert _max_overlap(w.positions) <= 0.05, (speed, gap)
                assert w.positions[0, 0] < w.positions[1, 0], (speed, gap)
            # Pushed together for 2 s: they rest touching, within the slop.
            d = np.linalg.norm(w.positions[1] - w.positions[0])
            assert 2 * R - SLOP <= d <= 2 * R


def test_contact_pair_reported_while_pushed_together():
    w = World(np.array([[0.0, 0.0], [0.25, 0.0]]), R, SLOP)
    push = np.array([[1.0, 0.0], [-1.0, 0.0]])
    assert w.step(push, DT, 2).tolist() == [[0, 1]]
    for _ in range(5):
        assert w.step(push, DT, 2).tolist() == [[0, 1]]
        # Contacts win: neither moves although both are commanded to.
        assert np.abs(w.velocities).max() < 1e-9
    assert w.step(np.zeros((2, 2)), DT, 2).tolist() == [[0, 1]]
    assert w.step(-push, DT, 2).shape == (0, 2)


def test_glancing_collision_is_reported():
    # Driven past each other with centres passing 0.115 m apart (< 2r): they
    # collide and slide apart. The impulse that stops them overlapping can
    # leave them a hair apart, so the contact is reported all the same.
    w = World(np.array([[0.0, 0.0], [0.3, 0.0]]), R, SLOP)
    a = np.pi / 8
    v = np.array([[np.cos(a), np.sin(a)], [-np.cos(a), -np.sin(a)]])
    seen = [w.step(v, DT, 2).tolist() for _ in range(4)]
    assert [[0, 1]] in seen
    assert _max_overlap(w.positions) < 0
    assert w.step(v, DT, 2).shape == (0, 2)  # past each other: no contact


def test_near_miss_is_not_a_contact():
    # Robot 1 passes robot 0 on a line 0.205 m away (> 2r): never a contact,
    # though the pass may nudge it where its line of centres says "closing".
    w = World(np.array([[0.0, 0.0], [0.3, 0.205]]), R, SLOP)
    v = np.array([[0.0, 0.0], [-2.0, 0.0]])
    for _ in range(3):
        assert w.step(v, DT, 4).shape == (0, 2)
    assert w.positions[1, 0] < -0.2
    assert abs(w.positions[1, 1] - 0.205) < 0.01


def test_no_contact_when_apart():
    w = World(np.array([[0.0, 0.0], [1.0, 0.0]]), R, SLOP)
    assert w.step(np.zeros((2, 2)), DT, 2).shape == (0, 2)


def test_contacts_are_frictionless_and_inelastic():
    # Robot 1 runs at 45 degrees into resting robot 0. Impulses act along the
    # line of centres only: momentum is kept, robot 1 keeps its velocity across
    # that line, and along it the pair stops closing in on each other faster
    # than their gap allows (no bounce: nor do they fly apart).
    n = np.array([1.0, -1.0]) / np.sqrt(2)  # from robot 1 to robot 0
    gap = 0.01
    w = World(np.array([[0.0, 0.0], -(2 * R + gap) * n]), R, SLOP)
    w.step(np.array([[0.0, 0.0], [1.0, 0.0]]), DT, 1)
    v0, v1 = w.velocities
    t = np.array([n[1], -n[0]])
    np.testing.assert_allclose(v0 + v1, [1.0, 0.0], atol=1e-12)
    assert v1 @ t == pytest.approx(np.array([1.0, 0.0]) @ t, abs=1e-12)
    assert v0 @ t == pytest.approx(0.0, abs=1e-12)
    closing = (v1 - v0) @ n
    assert 0.0 <= closing <= (gap + SLOP) / DT
    assert np.linalg.norm(w.positions[1] - w.positions[0]) >= 2 * R - SLOP


def test_robot_driven_into_a_crowd_does_not_tunnel():
    # A hexagonal block of resting robots, 0.25 m apart, and one robot driven
    # at the fastest accepted speed into the middle of its face.
    i, j = np.meshgrid(np.arange(6), np.arange(-3, 4))
    block = (
        np.stack([(i + 0.5 * (j % 2)).ravel(), j.ravel() * np.sqrt(3) / 2], 1) * 0.25
    )
    pos = np.concatenate([[[-0.5, 0.0]], block])
    front = int(np.flatnonzero((block[:, 1] == 0) & (block[:, 0] == 0))[0]) + 1
    w = World(pos, R, SLOP)
    v = np.zeros_like(pos)
    v[0] = (2.5, 0.0)
    for _ in range(30):
        w.step(v, DT, 5)
        assert _max_overlap(w.positions) <= 0.05
        assert w.positions[0, 0] < w.positions[front, 0]


def test_squeezed_crowd_keeps_its_robots_apart():
    # 100 robots all driven towards one point for 3 s.
    i, j = np.meshgrid(np.arange(-6, 7), np.arange(-6, 7))
    pts = np.stack([(i + 0.5 * j).ravel(), j.ravel() * np.sqrt(3) / 2], 1) * 0.3
    pos = pts[np.argsort((pts**2).sum(1), kind="stable")[:100]] + 0.01
    w = World(pos, R, SLOP)
    for _ in range(30):
        p = w.positions
        w.step(-p / np.linalg.norm(p, axis=1, keepdims=True), DT, 2)
        assert _max_overlap(w.positions) <= 0.05


def test_pickle_round_trip_continues_identically():
    rng = np.random.default_rng(0)
    pos = np.stack(np.meshgrid(np.arange(5), np.arange(5)), -1).reshape(-1, 2) * 0.3
    w = World(pos.astype(float), R, SLOP)
    for _ in range(3):
        w.step(rng.uniform(-1, 1, size=(25, 2)), DT, 2)
    copy = pickle.loads(pickle.dumps(w))
    assert np.array_equal(copy.positions, w.positions)
    for _ in range(5):
        v = rng.uniform(-1, 1, size=(25, 2))
        assert np.array_equal(copy.step(v, DT, 2), w.step(v, DT, 2))
        assert np.array_equal(copy.positions, w.positions)
        assert np.array_equal(copy.velocities, w.velocities)


def test_static_obstacle_stops_a_robot_and_is_not_reported():
    w = World(np.array([[0.0, 0.0], [3.0, 0.0]]), R, SLOP)
    wall = pymunk.Segment(w.space.static_body, (0.5, -1.0), (0.5, 1.0), 0.0)
    w.space.add(wall)
    for _ in range(10):
        pairs = w.step(np.array([[1.0, 0.0], [0.0, 0.0]]), DT, 2)
        assert pairs.shape == (0, 2)
    # Only pymunk stops it at a wall: it may sink in by one substep of motion.
    assert 0.5 - R - 1.0 * DT / 2 <= w.positions[0, 0] <= 0.5 - R + 1e-9 + 1.0 * DT / 2
    assert abs(w.velocities[0, 0]) < 0.5
    # Obstacles survive pickling (pymunk does not pickle its contact cache, so
    # a copy may differ from the original in the last digits).
    copy = pickle.loads(pickle.dumps(w))
    copy.step(np.array([[1.0, 0.0], [0.0, 0.0]]), DT, 2)
    assert copy.positions[0, 0] <= 0.5 - R + 1.0 * DT / 2


def test_worlds_reuse_their_batch_buffers(monkeypatch):
    made = []

    class Counting(pymunk.batch.Buffer):
        def __init__(self) -> None:
            made.append(self)
            super().__init__()

    monkeypatch.setattr(world_module.pb, "Buffer", Counting)
    for _ in range(20):
        w = World(np.array([[0.0, 0.0], [0.25, 0.0]]), R, SLOP)
        w.step(np.array([[1.0, 0.0], [-1.0, 0.0]]), DT, 2)
        pickle.loads(pickle.dumps(w)).step(np.zeros((2, 2)), DT, 2)
    assert made == []


@pytest.mark.parametrize("spread", [1.0, 10.0, 1e5])
def test_near_pairs_match_brute_force(spread):
    rng = np.random.default_rng(int(spread))
    pos = rng.uniform(-spread, spread, size=(400, 2))
    pos[:50] = pos[0] + rng.uniform(-0.3, 0.3, size=(50, 2))  # a dense clump
    i, j = near_pairs(pos, 0.4)
    d = np.sqrt(((pos[:, None] - pos[None]) ** 2).sum(-1))
    bi, bj = np.nonzero(np.triu(d < 0.4, k=1))
    assert sorted(zip(i.tolist(), j.tolist(), strict=True)) == sorted(
        zip(bi.tolist(), bj.tolist(), strict=True)
    )


def test_worlds_of_zero_and_one_robot_step():
    assert World(np.zeros((0, 2)), R, SLOP).step(np.zeros((0, 2)), DT, 2).shape == (
        0,
        2,
    )
    w = World(np.zeros((1, 2)), R, SLOP)
    assert w.step(np.ones((1, 2)), DT, 2).shape == (0, 2)
    np.testing.assert_allclose(w.positions, [[0.1, 0.1]], atol=1e-15)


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


def test_robot_contacts_reads_robot_pairs_with_points_in_arbiter_order():
    from segswarm.sim.speculation import robot_contacts

    rng = np.random.default_rng(0)
    robot_ids = rng.choice(np.arange(1000, 2000), size=12, replace=False).astype(
        np.uintp
    )
    other_ids = np.array([5, 2500, 1500], dtype=np.uintp)  # obstacles, not robots
    other_ids = other_ids[~np.isin(other_ids, robot_ids)]
    order = np.argsort(robot_ids).astype(np.intp)
    rows, want = [], []
    for _ in range(60):
        a_is_robot, b_is_robot = rng.random(2) < 0.8
        ia, ib = rng.choice(12, size=2, replace=False)
        a = robot_ids[ia] if a_is_robot else rng.choice(other_ids)
        b = robot_ids[ib] if b_is_robot else rng.choice(other_ids)
        points = int(rng.integers(0, 3))
        rows.append((a, b, points))
        if a_is_robot and b_is_robot and points:
            want.append((min(ia, ib), max(ia, ib)))
    arbiters = np.array(rows, dtype=np.uintp)
    got = robot_contacts(arbiters, robot_ids[order], order)
    assert got.tolist() == [list(p) for p in want]
    assert robot_contacts(arbiters[:0], robot_ids[order], order).shape == (0, 2)
