"""ORCA with static obstacles: both backends against each other and brute force."""

from __future__ import annotations

import numpy as np
import pytest

from segswarm.policies.orca import (
    obstacle_half_planes,
    orca_half_planes,
    orca_velocities,
)
from tests.policies.orca_brute_force import bf_minimax, bf_projection

RADIUS = 0.15
TAU = 3.0
TAU_OBST = 1.0
DT = 0.1
VMAX = 1.0


def _our_obstacle_lines(normal, gap):
    """v . n >= c as a directed line (permitted side: its left), built here.

    c = -gap / TAU_OBST (-gap / DT when overlapping): the robot may not close
    on the obstacle's tangent line faster than it can without touching within
    the horizon. The point is shifted along the line to show that any point
    on it works.
    """
    c = np.where(gap >= 0, -gap / TAU_OBST, -gap / DT)
    tangent = np.stack([normal[:, 1], -normal[:, 0]], axis=1)
    point = c[:, None] * normal + 0.37 * tangent
    return point, tangent


def _scene(rng):
    n = int(rng.integers(1, 5))
    k_obs = int(rng.integers(1, 5))
    pos = rng.uniform(-1.5, 1.5, (n, 2))
    vel = rng.uniform(-1, 1, (n, 2)) * 0.7
    pref = rng.uniform(-1.5, 1.5, (n, 2))
    nbrs = np.array([[j for j in range(n) if j != i] + [-1] for i in range(n)])
    ang = rng.uniform(0, 2 * np.pi, (n, k_obs))
    normals = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    # Some gaps negative (overlapping: a strong push out), so that crowded
    # scenes and opposed obstacles make infeasible programs.
    gaps = rng.uniform(-0.08, 0.6, (n, k_obs))
    valid = rng.uniform(size=(n, k_obs)) < 0.85
    valid[:, 0] = True  # every robot has at least one line
    return pos, vel, pref, nbrs, (normals, gaps, valid)


def _solve(scene, backend):
    pos, vel, pref, nbrs, obs = scene
    return orca_velocities(
        pos, vel, pref, nbrs, RADIUS, VMAX, TAU, DT,
        backend=backend, obstacles=obs, obstacle_horizon=TAU_OBST,
    )  # fmt: skip


def test_obstacle_orca_matches_brute_force_and_backends_agree():
    rng = np.random.default_rng(2015)
    feasible = infeasible = 0
    for _ in range(520):
        scene = _scene(rng)
        pos, vel, pref, nbrs, (normals, gaps, valid) = scene
        out = _solve(scene, "numba")
        np.testing.assert_allclose(_solve(scene, "numpy"), out, rtol=0, atol=1e-8)
        assert np.all(np.linalg.norm(out, axis=1) <= VMAX + 1e-9)
        ap, ad, av = orca_half_planes(pos, vel, nbrs, RADIUS, TAU, DT)
        for i in range(pos.shape[0]):
            op, od = _our_obstacle_lines(normals[i][valid[i]], gaps[i][valid[i]])
            p = np.concatenate([ap[i][av[i]], op])
            d = np.concatenate([ad[i][av[i]], od])
            best = bf_projection(p, d, pref[i], VMAX)
            viol = d[:, 0] * (p[:, 1] - out[i, 1]) - d[:, 1] * (p[:, 0] - out[i, 0])
            if best is not None:
                feasible += 1
                assert viol.max(initial=-np.inf) <= 1e-6
                np.testing.assert_allclose(out[i], best, atol=1e-5)
            else:
                infeasible += 1
                t_in = bf_minimax(p, d, VMAX, inscribed=True)
                t_out = bf_minimax(p, d, VMAX, inscribed=False)
                assert t_out > -1e-9  # brute force agrees it is infeasible
                assert 0.0 < viol.max() <= t_in + 1e-6
    assert feasible > 300 and infeasible > 100, (feasible, infeasible)


def test_obstacle_half_planes_permit_exactly_the_safe_side():
    # A wall 0.5 m below a robot (normal +y, gap 0.5): it may move down at
    # most 0.5 m per obstacle horizon; an overlap of 0.02 m must leave in dt.
    normals = np.array([[[0.0, 1.0], [1.0, 0.0]]])
    gaps = np.array([[0.5, -0.02]])
    point, direction, ok = obstacle_half_planes(
        normals, gaps, np.ones((1, 2), bool), TAU_OBST, DT
    )
    assert ok.all()

    def permitted(line, v):
        p, d = point[0, line], direction[0, line]
        return d[0] * (p[1] - v[1]) - d[1] * (p[0] - v[0]) <= 1e-12

    assert permitted(0, (0.0, -0.5)) and not permitted(0, (0.0, -0.51))
    assert permitted(0, (3.0, -0.5))  # sliding along the wall is free
    assert permitted(1, (0.2, 0.0)) and not permitted(1, (0.19, 5.0))


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_no_obstacles_is_plain_orca(backend):
    rng = np.random.default_rng(3)
    pos, vel, pref, nbrs, _ = _scene(rng)
    plain = orca_velocities(pos, vel, pref, nbrs, RADIUS, VMAX, TAU, DT,
                            backend=backend)  # fmt: skip
    empty = (np.zeros((len(pos), 0, 2)), np.zeros((len(pos), 0)),
             np.zeros((len(pos), 0), bool))  # fmt: skip
    with_none = orca_velocities(pos, vel, pref, nbrs, RADIUS, VMAX, TAU, DT,
                                backend=backend, obstacles=empty)  # fmt: skip
    assert np.array_equal(plain, with_none)
