"""Tests for the vectorised ORCA solver (segswarm.policies.orca)."""

from __future__ import annotations

import numpy as np
import pytest

from segswarm.policies.orca import orca_half_planes, orca_velocities, solve_lp
from tests.policies.orca_brute_force import bf_minimax, bf_projection

RADIUS = 0.1
MARGIN = 0.05
TAU = 3.0
DT = 0.1
VMAX = 1.0


# --------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------


def _pref_towards(
    pos: np.ndarray, goals: np.ndarray, vmax: float, dt: float = DT
) -> np.ndarray:
    d = goals - pos
    dist = np.linalg.norm(d, axis=1)
    speed = np.minimum(vmax, dist / dt)
    scale = np.where(dist > 1e-12, speed / np.maximum(dist, 1e-12), 0.0)
    return d * scale[:, None]


def _knn(pos: np.ndarray, k: int, max_dist: float) -> np.ndarray:
    n = len(pos)
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
    d[np.arange(n), np.arange(n)] = np.inf
    kk = min(k, n - 1)
    idx = np.argsort(d, axis=1, kind="stable")[:, :kk]
    near = np.take_along_axis(d, idx, axis=1) <= max_dist
    out = np.full((n, k), -1, dtype=np.int64)
    out[:, :kk] = np.where(near, idx, -1)
    return out


def _min_pair_dist(pos: np.ndarray, mask: np.ndarray | None = None) -> float:
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
    np.fill_diagonal(d, np.inf)
    if mask is not None:
        d = np.where(mask, d, np.inf)
    return float(d.min())


def _simulate(
    pos: np.ndarray,
    goals: np.ndarray,
    steps: int,
    neighbors_fn,
    responsibility: float | np.ndarray = 0.5,
    static: np.ndarray | None = None,
    dt: float = DT,
) -> tuple[np.ndarray, float, np.ndarray]:
    """Euler simulation; returns final positions, min distance, arrival step."""
    pos = pos.astype(float).copy()
    n = len(pos)
    vel = np.zeros_like(pos)
    static = np.zeros(n, dtype=bool) if static is None else static
    min_dist = _min_pair_dist(pos)
    arrived = np.full(n, -1)
    for step in range(steps):
        pref = _pref_towards(pos, goals, VMAX, dt)
        pref[static] = 0.0
        nbrs = neighbors_fn(pos)
        v = orca_velocities(
            pos, vel, pref, nbrs, RADIUS + MARGIN, VMAX, TAU, dt, responsibility
        )
        assert np.all(np.isfinite(v))
        assert np.all(np.linalg.norm(v, axis=1) <= VMAX + 1e-9)
        v[static] = 0.0
        vel = v
        pos = pos + v * dt
        min_dist = min(min_dist, _min_pair_dist(pos))
        at_goal = np.linalg.norm(pos - goals, axis=1) < 0.1
        arrived = np.where((arrived < 0) & at_goal, step, arrived)
    return pos, min_dist, arrived


def _all_neighbors(pos: np.ndarray) -> np.ndarray:
    n = len(pos)
    return np.array([[j for j in range(n) if j != i] for i in range(n)])


def _violations(point, direction, valid, v):
    """Signed violation det(d, p - v) for every line; -inf for invalid."""
    rel = point - v[:, None, :]
    viol = direction[..., 0] * rel[..., 1] - direction[..., 1] * rel[..., 0]
    return np.where(valid, viol, -np.inf)


# --------------------------------------------------------------------------
# simulations
# --------------------------------------------------------------------------


def test_two_robots_head_on():
    pos = np.array([[-2.0, 0.0], [2.0, 1e-3]])
    goals = pos[::-1].copy()
    final, min_dist, arrived = _simulate(pos, goals, 100, _all_neighbors)
    assert min_dist >= 2 * RADIUS
    assert np.all(np.linalg.norm(final - goals, axis=1) < 0.1)
    assert np.all(arrived >= 0)


def test_two_robots_exactly_symmetric_is_deterministic_and_safe():
    # With perfect symmetry ORCA (like RVO2) has no reason to pick a side and
    # the pair may stall on the axis; it must still never touch, and behave
    # identically on every run (no RNG).
    pos = np.array([[-2.0, 0.0], [2.0, 0.0]])
    goals = pos[::-1].copy()
    a = _simulate(pos, goals, 100, _all_neighbors)
    b = _simulate(pos, goals, 100, _all_neighbors)
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1] >= 2 * RADIUS


def test_four_way_crossing():
    # Slightly staggered start distances: a configuration with exact 4-fold
    # rotational symmetry stalls in the middle (a known ORCA deadlock).
    pos = np.array([[-3.0, 1e-3], [3.05, 0.0], [0.0, -3.1], [0.0, 3.15]])
    goals = -pos
    final, min_dist, arrived = _simulate(pos, goals, 150, _all_neighbors)
    assert min_dist >= 2 * RADIUS
    assert np.all(arrived >= 0)
    assert np.all(np.linalg.norm(final - goals, axis=1) < 0.1)


def test_antipodal_circle_50():
    # dt = 0.05: with dt = 0.1 and a 0.05 m margin the jam in the middle makes
    # many LPs infeasible and the minimax fallback lets robots touch (min
    # distance ~0.16 m); halving the control period keeps them apart.
    n = 50
    dt = 0.05
    theta = 2 * np.pi * np.arange(n) / n + 1e-3 * np.sin(np.arange(n))
    pos = 5.0 * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    goals = -pos
    steps = int(60.0 / dt)
    final, min_dist, arrived = _simulate(
        pos, goals, steps, lambda p: _knn(p, 10, 1.5), dt=dt
    )
    assert min_dist >= 2 * RADIUS
    assert np.all(arrived >= 0), f"{np.sum(arrived < 0)} robots did not arrive"
    assert np.all(np.linalg.norm(final - goals, axis=1) < 0.1)


def test_static_obstacle_responsibility_one():
    # Robot 0 crosses; robot 1 is a static, non-reacting obstacle in its path.
    pos = np.array([[-2.0, 0.0], [0.0, 0.01]])
    goals = np.array([[2.0, 0.0], [0.0, 0.01]])
    static = np.array([False, True])
    resp = np.array([[1.0], [0.5]])
    final, min_dist, _ = _simulate(
        pos, goals, 100, _all_neighbors, responsibility=resp, static=static
    )
    np.testing.assert_allclose(final[1], pos[1])
    assert min_dist >= 2 * RADIUS
    assert np.linalg.norm(final[0] - goals[0]) < 0.1


def test_responsibility_one_vs_half_against_static_neighbour():
    # One ORCA step of a robot driving straight at a static robot 1 m ahead:
    # with responsibility 1 its new velocity alone is safe for tau seconds,
    # with 0.5 it only does half the job (it relies on the other robot).
    pos = np.array([[0.0, 0.0], [1.0, 0.02]])
    vel = np.array([[1.0, 0.0], [0.0, 0.0]])
    nbrs = np.array([[1], [0]])
    r = RADIUS + MARGIN
    d = {}
    for resp in (0.5, 1.0):
        v = orca_velocities(pos, vel, vel, nbrs, r, VMAX, TAU, DT, resp)
        d[resp] = _min_dist_within(pos[1:] - pos[:1], -v[:1], TAU)[0]
    assert d[1.0] >= 2 * r * (1 - 1e-9)
    assert d[0.5] < 2 * r


# --------------------------------------------------------------------------
# half-plane properties
# --------------------------------------------------------------------------


def _min_dist_within(rel_pos, rel_vel, horizon):
    """Minimum of |rel_pos + rel_vel * t| over t in [0, horizon]."""
    vv = np.einsum("ij,ij->i", rel_vel, rel_vel)
    t = np.clip(-np.einsum("ij,ij->i", rel_pos, rel_vel) / np.maximum(vv, 1e-300),
                0.0, horizon)  # fmt: skip
    return np.linalg.norm(rel_pos + rel_vel * t[:, None], axis=1)


@pytest.mark.parametrize("resp", [0.5, 1.0])
def test_half_planes_guarantee_no_collision_within_horizon(resp):
    rng = np.random.default_rng(7)
    n_pairs = 400
    r = 0.3
    tau = 2.0
    # Non-overlapping pairs with random velocities.
    pa = rng.uniform(-3, 3, (n_pairs, 2))
    ang = rng.uniform(0, 2 * np.pi, n_pairs)
    dist = rng.uniform(2 * r + 0.05, 4.0, n_pairs)
    pb = pa + dist[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    va = rng.uniform(-2, 2, (n_pairs, 2))
    vb = rng.uniform(-2, 2, (n_pairs, 2)) if resp == 0.5 else np.zeros((n_pairs, 2))
    pos = np.concatenate([pa, pb])
    vel = np.concatenate([va, vb])
    idx = np.arange(n_pairs)
    nbrs = np.concatenate([idx + n_pairs, idx])[:, None]
    point, direction, valid = orca_half_planes(pos, vel, nbrs, r, tau, 0.1, resp)
    assert valid.all()
    np.testing.assert_allclose(np.linalg.norm(direction, axis=-1), 1.0)
    pref = rng.uniform(-3, 3, (2 * n_pairs, 2))
    new_v = solve_lp(point, direction, valid, pref, 100.0)
    if resp == 1.0:
        new_v[n_pairs:] = 0.0  # the obstacle does not react
    # Each robot's own velocity is permitted by its half-plane ...
    own = _violations(point, direction, valid, new_v)[:, 0]
    movers = slice(None) if resp == 0.5 else slice(0, n_pairs)
    assert np.all(own[movers] <= 1e-9)
    # ... and together they are collision-free for tau seconds.
    d = _min_dist_within(pb - pa, new_v[n_pairs:] - new_v[:n_pairs], tau)
    assert np.all(d >= 2 * r * (1 - 1e-6))
    # The constraint is tight: the current velocities collided within tau.
    d_old = _min_dist_within(pb - pa, vb - va, tau)
    collided = d_old < 2 * r
    assert collided.sum() > 20


def test_overlapping_robots_separate_in_one_step():
    pos = np.array([[0.0, 0.0], [0.15, 0.05]])
    vel = np.zeros((2, 2))
    nbrs = np.array([[1], [0]])
    dt = 0.1
    v = orca_velocities(pos, vel, vel, nbrs, 0.2, 10.0, 2.0, dt)
    new = pos + v * dt
    assert np.linalg.norm(new[1] - new[0]) >= 0.4 - 1e-9


def test_coincident_robots_no_nan_and_separate():
    pos = np.array([[1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [3.0, 3.0]])
    vel = np.zeros((4, 2))
    nbrs = np.array([[1, 2, -1], [0, 2, 3], [0, 1, -1], [2, -1, -1]])
    point, direction, valid = orca_half_planes(pos, vel, nbrs, 0.1, 2.0, 0.1)
    assert np.all(np.isfinite(point)) and np.all(np.isfinite(direction))
    np.testing.assert_array_equal(valid, nbrs >= 0)
    v = orca_velocities(pos, vel, vel, nbrs, 0.1, 1.0, 2.0, 0.1)
    assert np.all(np.isfinite(v))
    # Deterministic split of the coincident pair 0/1 along x.
    v2 = orca_velocities(pos[:2], vel[:2], vel[:2], np.array([[1], [0]]), 0.1, 1.0,
                         2.0, 0.1)  # fmt: skip
    assert v2[0, 0] < 0.0 < v2[1, 0]
    np.testing.assert_allclose(v2[:, 1], 0.0, atol=1e-12)
    np.testing.assert_array_equal(
        v, orca_velocities(pos, vel, vel, nbrs, 0.1, 1.0, 2.0, 0.1)
    )


def test_padding_and_self_neighbors_are_ignored():
    rng = np.random.default_rng(3)
    pos = rng.uniform(-2, 2, (20, 2))
    vel = rng.uniform(-1, 1, (20, 2))
    pref = rng.uniform(-1, 1, (20, 2))
    nbrs = _knn(pos, 5, 10.0)
    base = orca_velocities(pos, vel, pref, nbrs, 0.1, 1.0, 3.0, 0.1)
    padded = np.concatenate(
        [nbrs[:, :2], np.full((20, 2), -1), np.arange(20)[:, None], nbrs[:, 2:]],
        axis=1,
    )
    np.testing.assert_allclose(
        orca_velocities(pos, vel, pref, padded, 0.1, 1.0, 3.0, 0.1), base, atol=1e-12
    )


# --------------------------------------------------------------------------
# linear program vs brute force
# --------------------------------------------------------------------------


def _random_lp_cases(seed: int, n_cases: int, m_max: int = 12):
    rng = np.random.default_rng(seed)
    m_each = rng.integers(1, m_max + 1, n_cases)
    ang = rng.uniform(0, 2 * np.pi, (n_cases, m_max))
    direction = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    point = rng.uniform(-1.5, 1.5, (n_cases, m_max, 2))
    valid = np.arange(m_max)[None, :] < m_each[:, None]
    pref = rng.uniform(-2.5, 2.5, (n_cases, 2))
    speed = rng.uniform(0.5, 2.0, n_cases)
    return point, direction, valid, pref, speed


def test_lp_matches_brute_force():
    point, direction, valid, pref, speed = _random_lp_cases(seed=11, n_cases=600)
    # Garbage in the padding must not matter.
    point = np.where(valid[..., None], point, 1e3)
    out = solve_lp(point, direction, valid, pref, speed)
    assert np.all(np.isfinite(out))
    assert np.all(np.linalg.norm(out, axis=1) <= speed + 1e-9)
    maxviol = _violations(point, direction, valid, out).max(axis=1)
    n_feasible = n_infeasible = 0
    for c in range(len(pref)):
        m = int(valid[c].sum())
        p, d = point[c, :m], direction[c, :m]
        t_in = bf_minimax(p, d, speed[c], inscribed=True)  # >= true minimax
        t_out = bf_minimax(p, d, speed[c], inscribed=False)  # <= true minimax
        best = bf_projection(p, d, pref[c], speed[c])
        if t_in < -1e-6:
            assert best is not None
        if t_out > 1e-6:
            assert best is None
        if best is not None:
            n_feasible += 1
            assert maxviol[c] <= 1e-6, c
            gap = np.linalg.norm(out[c] - pref[c]) - np.linalg.norm(best - pref[c])
            assert gap <= 1e-6, (c, gap)
            np.testing.assert_allclose(out[c], best, atol=1e-5)
        else:
            n_infeasible += 1
            assert maxviol[c] > 0.0, c  # feasibility detection agrees
            assert maxviol[c] <= t_in + 1e-6, (c, maxviol[c], t_in)
    assert n_feasible > 100 and n_infeasible > 100


def test_lp_rows_are_independent_and_order_of_rows_irrelevant():
    point, direction, valid, pref, speed = _random_lp_cases(seed=5, n_cases=60)
    out = solve_lp(point, direction, valid, pref, speed)
    perm = np.random.default_rng(0).permutation(60)
    out_p = solve_lp(point[perm], direction[perm], valid[perm], pref[perm], speed[perm])
    np.testing.assert_allclose(out_p, out[perm], atol=1e-12)
    for c in range(0, 60, 7):
        m = int(valid[c].sum())
        single = solve_lp(point[c : c + 1, :m], direction[c : c + 1, :m],
                          valid[c : c + 1, :m], pref[c : c + 1], speed[c])  # fmt: skip
        np.testing.assert_allclose(single[0], out[c], atol=1e-12)


def test_lp_invalid_lines_ignored():
    cases = _random_lp_cases(seed=2, n_cases=200, m_max=8)
    point, direction, valid, pref, speed = cases
    base = solve_lp(point, direction, valid, pref, speed)
    rng = np.random.default_rng(9)
    garbage_p = rng.normal(0, 5, (200, 5, 2))
    ga = rng.uniform(0, 2 * np.pi, (200, 5))
    garbage_d = np.stack([np.cos(ga), np.sin(ga)], axis=-1)
    # Interleave garbage lines (marked invalid) before, between and after.
    no = np.zeros((200, 5), bool)

    def interleave(garbage, real):
        parts = [garbage[:, :2], real[:, :4], garbage[:, 2:], real[:, 4:]]
        return np.concatenate(parts, axis=1)

    p2 = interleave(garbage_p, point)
    d2 = interleave(garbage_d, direction)
    v2 = interleave(no, valid)
    np.testing.assert_allclose(solve_lp(p2, d2, v2, pref, speed), base, atol=1e-12)


def test_lp_no_lines_clips_to_speed():
    pref = np.array([[3.0, 4.0], [0.3, 0.4], [0.0, 0.0]])
    out = solve_lp(np.zeros((3, 0, 2)), np.zeros((3, 0, 2)), np.zeros((3, 0), bool),
                   pref, 1.0)  # fmt: skip
    np.testing.assert_allclose(out, [[0.6, 0.8], [0.3, 0.4], [0.0, 0.0]])


def test_lp_parallel_lines():
    # Strip between two antiparallel lines (feasible) and an empty strip.
    d = np.array([[[1.0, 0.0], [-1.0, 0.0], [1.0, 0.0]]])
    p_ok = np.array([[[0.0, -0.5], [0.0, 0.5], [0.0, -0.2]]])  # -0.2 <= y <= 0.5
    out = solve_lp(p_ok, d, np.ones((1, 3), bool), np.array([[0.3, -2.0]]), 1.0)
    np.testing.assert_allclose(out, [[0.3, -0.2]], atol=1e-12)
    p_bad = np.array([[[0.0, 0.5], [0.0, -0.5], [0.0, 0.6]]])  # y >= 0.6, y <= -0.5
    out = solve_lp(p_bad, d, np.ones((1, 3), bool), np.array([[0.3, -2.0]]), 1.0)
    # Minimax: y = 0.05 balances both violations at 0.55.
    np.testing.assert_allclose(out[0, 1], 0.05, atol=1e-9)
    viol = _violations(p_bad, d, np.ones((1, 3), bool), out)
    np.testing.assert_allclose(viol.max(), 0.55, atol=1e-9)
