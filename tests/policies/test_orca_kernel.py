"""The compiled ORCA kernel agrees with the vectorised numpy reference."""

from __future__ import annotations

import numpy as np
import pytest

from segswarm.policies.orca import orca_half_planes, orca_velocities


def random_scene(seed, n=60, k=10, spread=3.0):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-spread, spread, size=(n, 2))
    vel = rng.uniform(-1, 1, size=(n, 2))
    pref = rng.uniform(-1.2, 1.2, size=(n, 2))
    d = np.sqrt(((pos[:, None] - pos[None]) ** 2).sum(-1))
    np.fill_diagonal(d, np.inf)
    order = np.argsort(d, axis=1)[:, :k]
    nbrs = np.where(np.take_along_axis(d, order, 1) < 1.5, order, -1)
    resp = np.where(rng.uniform(size=(n, k)) < 0.2, 1.0, 0.5)
    return pos, vel, pref, nbrs, resp


def max_violation(v, point, direction, valid):
    det = direction[..., 0] * (point[..., 1] - v[:, None, 1]) - direction[..., 1] * (
        point[..., 0] - v[:, None, 0]
    )
    return np.where(valid, det, -np.inf).max(axis=1)


@pytest.mark.parametrize("seed", range(30))
def test_kernel_matches_numpy(seed):
    pos, vel, pref, nbrs, resp = random_scene(seed, spread=1.0 + seed % 4)
    args = (pos, vel, pref, nbrs, 0.15, 1.0, 3.0, 0.1, resp)
    a = orca_velocities(*args, backend="numba")
    b = orca_velocities(*args, backend="numpy")
    point, direction, valid = orca_half_planes(pos, vel, nbrs, 0.15, 3.0, 0.1, resp)
    va = max_violation(a, point, direction, valid)
    vb = max_violation(b, point, direction, valid)
    feasible = vb <= 1e-9
    # Every scene mixes both cases, so both comparisons below really run.
    assert feasible.sum() >= 2 and (~feasible).sum() >= 6
    # Feasible LPs have a unique optimum: the same velocity.
    assert np.allclose(a[feasible], b[feasible], atol=1e-8)
    # Infeasible ones: the same minimax violation (the point may differ on ties).
    assert np.allclose(va[~feasible], vb[~feasible], atol=1e-7)
    assert np.all(np.linalg.norm(a, axis=1) <= 1.0 + 1e-9)


def test_dense_scene_exercises_fallback():
    pos, vel, pref, nbrs, resp = random_scene(123, n=80, spread=1.2)
    args = (pos, vel, pref, nbrs, 0.15, 1.0, 3.0, 0.1, resp)
    point, direction, valid = orca_half_planes(pos, vel, nbrs, 0.15, 3.0, 0.1, resp)
    b = orca_velocities(*args, backend="numpy")
    infeasible = max_violation(b, point, direction, valid) > 1e-9
    assert infeasible.sum() >= 5  # the fallback really runs in this scene
    a = orca_velocities(*args, backend="numba")
    va = max_violation(a, point, direction, valid)
    vb = max_violation(b, point, direction, valid)
    assert np.allclose(va, vb, atol=1e-7)


def test_bad_backend():
    pos, vel, pref, nbrs, resp = random_scene(0, n=4, k=3)
    with pytest.raises(ValueError, match="backend"):
        orca_velocities(pos, vel, pref, nbrs, 0.15, 1.0, 3.0, 0.1, resp, backend="cuda")


@pytest.mark.parametrize("seed", range(8))
def test_the_env_fast_path_is_the_checked_call_bit_for_bit(seed):
    from segswarm.policies.orca import swarm_velocities

    pos, vel, pref, nbrs, resp = random_scene(seed, spread=1.0 + seed % 4)
    n = pos.shape[0]
    radii = np.random.default_rng(seed).uniform(0.1, 0.2, n)
    speeds = np.full(n, 1.0)
    want = orca_velocities(pos, vel, pref, nbrs, radii, 1.0, 3.0, 0.1, resp)
    got = swarm_velocities(pos, vel, pref, nbrs, radii, speeds, 3.0, 0.1, resp)
    assert got.tobytes() == want.tobytes()
