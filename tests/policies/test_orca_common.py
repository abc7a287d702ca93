"""ORCA's edge branches in both backends, against hand-worked velocities.

Every scene here puts robots at rest (velocity 0) with radius r = 0.1 (combined
radius 0.2), dt = 0.1 s, tau = 3 s and speed limit 1, so each constraint can be
worked out by hand from the construction in ``segswarm/policies/orca.py``:
overlapping robots get the line through ``v + resp * u`` with
``u = (comb / dt - |w|) * w / |w|`` and ``w = -rel_pos / dt``.
"""

from __future__ import annotations

import numpy as np
import pytest

from segswarm.policies.orca import orca_velocities
from segswarm.policies.orca_common import (
    COINCIDENT_SEP,
    COINCIDENT_SQ,
    check_orca_inputs,
)

BACKENDS = ("numba", "numpy")
R, SPEED, TAU, DT = 0.1, 1.0, 3.0, 0.1


def velocities(pos, pref=None, nbrs=None, resp=0.5, backend="numba"):
    pos = np.asarray(pos, dtype=float)
    n = pos.shape[0]
    pref = np.zeros((n, 2)) if pref is None else np.asarray(pref, dtype=float)
    if nbrs is None:  # everyone sees everyone else
        nbrs = [[j for j in range(n) if j != i] for i in range(n)]
    return orca_velocities(
        pos, np.zeros((n, 2)), pref, np.asarray(nbrs), R, SPEED, TAU, DT, resp,
        backend=backend,
    )  # fmt: skip


@pytest.mark.parametrize("backend", BACKENDS)
def test_coincident_robots_split_by_index(backend):
    # Robot 0 takes robot 1 to lie COINCIDENT_SEP towards +x: w = (-sep/dt, 0),
    # the line is x = -(comb/dt - sep/dt)/2, and robot 0 (wanting to stay
    # still) stops on it; robot 1 mirrors it.
    v = velocities([[0.0, 0.0], [0.0, 0.0]], backend=backend)
    expected = (0.2 - 1e-6) / (2 * DT)  # 0.999995
    np.testing.assert_allclose(v, [[-expected, 0.0], [expected, 0.0]], atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_coincidence_threshold(backend):
    # 1e-13 apart (squared 1e-26 < 1e-24): coincident, so robot 0 moves to -x
    # although robot 1 lies on its -x side. 1e-11 apart (squared 1e-22): not
    # coincident, robot 0 moves away from robot 1, to +x, by
    # (comb/dt - 1e-11/dt)/2 = 1 - 5e-11.
    v = velocities([[0.0, 0.0], [-1e-13, 0.0]], backend=backend)
    assert v[0, 0] == pytest.approx(-0.999995, abs=1e-9)
    v = velocities([[0.0, 0.0], [-1e-11, 0.0]], backend=backend)
    np.testing.assert_allclose(v, [[1 - 5e-11, 0.0], [-(1 - 5e-11), 0.0]], atol=1e-12)


def test_coincidence_constants_bracket_the_threshold_cases():
    assert (1e-13) ** 2 < COINCIDENT_SQ < (1e-11) ** 2
    assert COINCIDENT_SEP == 1e-6


@pytest.mark.parametrize("backend", BACKENDS)
def test_overlapping_pair_separates_in_one_period(backend):
    # 0.1 apart, combined radius 0.2: w = (-1, 0), u = (comb/dt - 1) * (-1, 0)
    # = (-1, 0); half of it each: 0.5 m/s apart for 0.1 s closes the 0.1 m gap.
    v = velocities([[0.0, 0.0], [0.1, 0.0]], backend=backend)
    np.testing.assert_allclose(v, [[-0.5, 0.0], [0.5, 0.0]], atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_overlap_against_a_non_reacting_neighbour_takes_all_of_it(backend):
    resp = np.array([[1.0], [0.5]])  # robot 0 takes all, robot 1 half
    v = velocities([[0.0, 0.0], [0.1, 0.0]], resp=resp, backend=backend)
    np.testing.assert_allclose(v, [[-1.0, 0.0], [0.5, 0.0]], atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_parallel_lines_feasible_strip(backend):
    # Neighbours 0.5 m to either side, at rest, outside the combined radius:
    # cut-off circle branch, lines x <= (0.5 - 0.2)/(2 tau) = 0.05 and
    # x >= -0.05 (antiparallel). The second line is met while the first one
    # holds: the parallel case of the 1-D LP, feasible. Closest point of the
    # strip to the preferred (-0.3, -0.2): (-0.05, -0.2).
    pos = [[0.0, 0.0], [0.5, 0.0], [-0.5, 0.0]]
    pref = [[-0.3, -0.2], [0.0, 0.0], [0.0, 0.0]]
    nbrs = [[1, 2], [-1, -1], [-1, -1]]
    v = velocities(pos, pref, nbrs, backend=backend)
    np.testing.assert_allclose(v[0], [-0.05, -0.2], atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_parallel_lines_infeasible_use_the_minimax_fallback(backend):
    # Squeezed between two overlapping neighbours: lines x <= -0.5 and
    # x >= 0.5, antiparallel and disjoint. The fallback minimises the larger
    # violation: 0.5 for both at x = 0, whatever y (within the speed disc).
    pos = [[0.0, 0.0], [0.1, 0.0], [-0.1, 0.0]]
    nbrs = [[1, 2], [-1, -1], [-1, -1]]
    v = velocities(pos, nbrs=nbrs, backend=backend)
    assert v[0, 0] == pytest.approx(0.0, abs=1e-12)
    assert np.linalg.norm(v[0]) <= SPEED + 1e-12
    violation = max(v[0, 0] - (-0.5), 0.5 - v[0, 0])
    assert violation == pytest.approx(0.5, abs=1e-12)


SCENES = {
    "coincident": ([[0.0, 0.0], [0.0, 0.0]], None, None),
    "near-coincident": ([[0.0, 0.0], [-1e-11, 0.0]], None, None),
    "overlap": ([[0.0, 0.0], [0.1, 0.0]], None, None),
    "strip": (
        [[0.0, 0.0], [0.5, 0.0], [-0.5, 0.0]],
        [[-0.3, -0.2], [0.1, 0.4], [0.0, -0.7]],
        [[1, 2], [0, 2], [1, 0]],
    ),
    "squeezed": ([[0.0, 0.0], [0.1, 0.0], [-0.1, 0.0]], None, [[1, 2], [0, 2], [1, 0]]),
}


@pytest.mark.parametrize("scene", sorted(SCENES))
def test_backends_agree_on_edge_scenes(scene):
    pos, pref, nbrs = SCENES[scene]
    a = velocities(pos, pref, nbrs, backend="numba")
    b = velocities(pos, pref, nbrs, backend="numpy")
    np.testing.assert_allclose(a, b, atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"time_horizon": 0.0}, "time_horizon and dt must be positive"),
        ({"dt": -1.0}, "time_horizon and dt must be positive"),
        ({"neighbors": np.array([[1], [2]])}, "neighbour index out of range"),
        ({"radius": np.array([0.1, 0.1, 0.1])}, "radius must be a scalar"),
        ({"responsibility": np.ones((2, 3))}, "responsibility must be a scalar"),
        ({"neighbors": np.array([1, 0])}, "neighbors must have shape"),
        ({"positions": np.zeros((2, 3))}, "shape"),
    ],
)
def test_both_backends_reject_the_same_inputs(backend, change, match):
    args = {
        "positions": np.array([[0.0, 0.0], [1.0, 0.0]]),
        "velocities": np.zeros((2, 2)),
        "pref_velocities": np.zeros((2, 2)),
        "neighbors": np.array([[1], [0]]),
        "radius": 0.1,
        "max_speed": 1.0,
        "time_horizon": 3.0,
        "dt": 0.1,
        "responsibility": 0.5,
    }
    args.update(change)
    with pytest.raises(ValueError, match=match):
        orca_velocities(**args, backend=backend)


def test_check_orca_inputs_normalises():
    inp = check_orca_inputs(
        [[0, 0], [1, 0]], [[0, 0], [0, 0]], [[1], [-1]], 0.1, 3, 0.1, 0.5
    )
    assert inp.radius.tolist() == [0.1, 0.1]
    assert inp.responsibility.shape == (2, 1) and inp.responsibility.tolist() == [
        [0.5],
        [0.5],
    ]
    assert inp.neighbors.dtype == np.int64 and inp.positions.dtype == np.float64
    assert check_orca_inputs(
        np.zeros((3, 2)), np.zeros((3, 2)), [], 0.1, 3, 0.1, 0.5
    ).neighbors.shape == (3, 0)
