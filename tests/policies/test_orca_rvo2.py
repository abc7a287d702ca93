"""ORCA against RVO2, the C++ reference library (its ``pyrvo`` bindings).

RVO2 computes, in one ``doStep``, each agent's new velocity from its
neighbours' positions and velocities and its preferred velocity; with every
other agent a neighbour, both of segswarm's backends must give the same new
velocities on random scenes. RVO2 computes in single precision (its
``Vector2`` holds floats), so the tolerance is a float32 one: 2e-5 m/s where
no robots overlap, and 2e-4 m/s on scenes with overlapping pairs (there the
constraint of a pair is scaled by 1 / dt = 10, and so is RVO2's rounding).
Static obstacles are left out: segswarm's obstacle half-planes are the tangent
lines at the nearest points, not RVO2's polygon edges (docs/maps.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from segswarm.policies.orca import orca_velocities

pyrvo = pytest.importorskip("pyrvo")

RADIUS, MAX_SPEED, TAU, DT = 0.15, 1.0, 2.0, 0.1


def rvo2_velocities(pos, vel, pref):
    """RVO2's new velocities after one step, every agent a neighbour of all."""
    n = len(pos)
    sim = pyrvo.RVOSimulator(DT, 1e6, n, TAU, 1.0, RADIUS, MAX_SPEED)
    for i in range(n):
        sim.add_agent((float(pos[i, 0]), float(pos[i, 1])))
        sim.set_agent_velocity(i, (float(vel[i, 0]), float(vel[i, 1])))
        sim.set_agent_pref_velocity(i, (float(pref[i, 0]), float(pref[i, 1])))
    sim.do_step()
    out = np.empty((n, 2))
    for i in range(n):
        v = sim.get_agent_velocity(i)
        out[i] = (v.x(), v.y()) if callable(v.x) else (v.x, v.y)
    return out


def scenes(overlap: bool, count: int = 120, seed: int = 0):
    """Random scenes of 2-12 robots, with or without an overlapping pair."""
    rng = np.random.default_rng(seed)
    made = 0
    while made < count:
        n = int(rng.integers(2, 13))
        pos = rng.uniform(-2.0, 2.0, (n, 2))
        gaps = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
        np.fill_diagonal(gaps, np.inf)
        if (gaps.min() < 2 * RADIUS) != overlap or gaps.min() < 1e-3:
            continue
        made += 1
        yield pos, rng.uniform(-1, 1, (n, 2)), rng.uniform(-1.5, 1.5, (n, 2))


def _ours(pos, vel, pref, backend="numba", radius=RADIUS):
    n = len(pos)
    neighbors = np.array([[j for j in range(n) if j != i] for i in range(n)])
    return orca_velocities(
        pos,
        vel,
        pref,
        neighbors,
        radius=radius,
        max_speed=MAX_SPEED,
        time_horizon=TAU,
        dt=DT,
        backend=backend,
    )


@pytest.mark.parametrize("backend", ["numba", "numpy"])
@pytest.mark.parametrize(("overlap", "tolerance"), [(False, 2e-5), (True, 2e-4)])
def test_new_velocities_are_rvo2s(backend, overlap, tolerance):
    worst = moved = 0.0
    for pos, vel, pref in scenes(overlap):
        ours = _ours(pos, vel, pref, backend)
        worst = max(worst, float(np.abs(ours - rvo2_velocities(pos, vel, pref)).max()))
        moved = max(moved, float(np.abs(ours - pref).max()))
    assert worst <= tolerance
    assert moved > 0.5  # the constraints bind: ORCA moved velocities far from pref


def test_the_comparison_sees_a_small_change_of_the_robots():
    # A radius 1 cm off is far outside the tolerance: the test can fail.
    worst = max(
        float(
            np.abs(
                _ours(p, v, q, radius=RADIUS + 0.01) - rvo2_velocities(p, v, q)
            ).max()
        )
        for p, v, q in scenes(False, count=40)
    )
    assert worst > 100 * 2e-5
