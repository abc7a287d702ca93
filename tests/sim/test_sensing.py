"""Sensing against hand-built scenes and against a brute-force reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

import segswarm

Q = 8


def far_positions(n):
    return np.stack([50.0 + 5.0 * np.arange(n), np.full(n, 50.0)], axis=1)


def scene_env(placed, *, sensing="local", n_groups=2, rpg=5):
    """Learner = robot 0 (group 0) at the origin; `placed` = [(group, dist, deg)]."""
    n = n_groups * rpg
    env = segswarm.parallel_env(
        n_groups=n_groups, robots_per_group=rpg, sensing=sensing
    )
    pos = far_positions(n)
    groups = np.repeat(np.arange(n_groups), rpg)
    pos[0] = (0.0, 0.0)
    free = {g: [i for i in range(1, n) if groups[i] == g] for g in range(n_groups)}
    used = []
    for g, dist, deg in placed:
        i = free[g].pop(0)
        a = math.radians(deg)
        pos[i] = (dist * math.cos(a), dist * math.sin(a))
        used.append(i)
    obs, _ = env.reset(
        seed=0, options={"positions": pos, "groups": groups, "learner_robots": [0]}
    )
    return env, obs["learner_0"], pos, groups


def test_hand_built_scene_counts():
    # 10 deg, 0.3 m: sector floor((10 + 180) / 45) = 4 of region 1.
    # -170 deg, 1.0 m: sector 0 of region 2, another group: -1.
    # 100 deg, 1.2 m own + 110 deg, 1.0 m other: both sector 6 of region 2, net 0.
    _, obs, _, _ = scene_env(
        [(0, 0.3, 10), (1, 1.0, -170), (0, 1.2, 100), (1, 1.0, 110)]
    )
    expect = np.zeros(2 * Q, dtype=np.float32)
    expect[4] = 1
    expect[Q + 0] = -1
    assert np.array_equal(obs, expect)


@pytest.mark.parametrize(
    ("deg", "sector"),
    [(0, 4), (90, 6), (-90, 2), (180, 0), (-135, 1), (45, 5), (-45, 3), (135, 7)],
)
def test_sector_boundaries_belong_to_upper_sector(deg, sector):
    # A robot exactly on the boundary -pi + j*2pi/q is in sector j; +pi wraps to 0.
    _, obs, _, _ = scene_env([(0, 1.0, deg)])
    assert obs[Q + sector] == 1 and obs.sum() == 1


def test_radius_boundaries():
    # dist == r1 is in the ring; dist == r2 is not sensed; just inside r2 is.
    _, obs, _, _ = scene_env([(0, 0.5, 30), (1, 1.5, -60), (1, 1.4999, -100)])
    expect = np.zeros(2 * Q, dtype=np.float32)
    expect[Q + 4] = 1  # 30 deg -> sector floor(210/45)=4, ring
    expect[Q + 1] = -1  # -100 deg -> sector floor(80/45)=1, ring
    assert np.array_equal(obs, expect)


def test_global_counts_everyone():
    _env, obs, _pos, _groups = scene_env([(0, 0.3, 10), (1, 2.5, 0)], sensing="global")
    # Every other robot is counted: 9 robots, 4 own-group (+1) and 5 others (-1).
    assert obs[:Q].sum() == 1 and obs[4] == 1
    assert obs[Q:].sum() == (4 - 1) - 5
    # The far robots (x, y >= 50) lie at angles in (0, 90) degrees: sectors 4, 5.
    assert obs[Q + 4] + obs[Q + 5] == obs[Q:].sum()


def reference_obs(pos, groups, me, r1, r2, q, global_sensing):
    """Plain-Python sensor: one robot at a time, math.atan2, explicit rules."""
    out = [0.0] * (2 * q)
    for j in range(len(pos)):
        if j == me:
            continue
        dx, dy = pos[j][0] - pos[me][0], pos[j][1] - pos[me][1]
        d = math.hypot(dx, dy)
        if not global_sensing and d >= r2:
            continue
        region = 0 if d < r1 else 1
        ang = math.atan2(dy, dx)
        sector = int((ang + math.pi) // (2 * math.pi / q)) % q
        out[region * q + sector] += 1 if groups[j] == groups[me] else -1
    return np.array(out, dtype=np.float32)


@pytest.mark.parametrize("sensing", ["local", "global"])
@pytest.mark.parametrize("seed", range(8))
def test_matches_brute_force_on_random_scenes(seed, sensing):
    rng = np.random.default_rng(seed)
    m, r = 3, 6
    n = m * r
    env = segswarm.parallel_env(
        n_groups=m, robots_per_group=r, n_learners=4, sensing=sensing
    )
    # Rejection-sample a dense scene with no overlaps.
    pos = []
    while len(pos) < n:
        p = rng.uniform(-2, 2, size=2)
        if all(np.hypot(*(p - o)) > 0.21 for o in pos):
            pos.append(p)
    pos = np.array(pos)
    groups = rng.permutation(np.repeat(np.arange(m), r))
    learners = rng.choice(n, size=4, replace=False)
    obs, _ = env.reset(
        seed=seed,
        options={"positions": pos, "groups": groups, "learner_robots": learners},
    )
    for k, rob in enumerate(learners):
        ref = reference_obs(pos, groups, rob, 0.5, 1.5, Q, sensing == "global")
        assert np.array_equal(obs[f"learner_{k}"], ref)


def _scene(seed, n, m, spread):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-spread, spread, size=(n, 2))
    if n > 3:
        pos[1] = pos[0]  # a tie: two robots at one point
        pos[3] = pos[2] + [0.3, 0.0]  # exactly on a distance boundary of r1
    groups = rng.integers(0, m, size=n).astype(np.int64)
    goals = rng.uniform(-10, 10, size=(m, 2))
    learners = rng.choice(n, size=min(n, 3), replace=False).astype(np.int64)
    return pos, groups, goals, learners


@pytest.mark.parametrize("global_sensing", [False, True])
@pytest.mark.parametrize(
    ("seed", "n", "m", "spread"),
    [
        (0, 30, 3, 2.0),
        (1, 80, 8, 4.0),
        (2, 12, 2, 300.0),
        (3, 1, 1, 1.0),
        (4, 200, 4, 1.0),
    ],
)
def test_sense_step_is_the_separate_searches_bit_for_bit(
    seed, n, m, spread, global_sensing
):
    from segswarm.sim.metrics import group_goal_distance
    from segswarm.sim.neighbors import find_neighbors
    from segswarm.sim.sensing import learner_sensor, sense_step

    pos, groups, goals, learners = _scene(seed, n, m, spread)
    r1, r2, k, q = 0.3, 0.9, 10, 8
    nb, goal_d, group_d, sensor = sense_step(
        pos, groups, goals, learners, r1, r2, k, q, global_sensing=global_sensing
    )
    ref_nb = find_neighbors(pos, r2, k)
    np.testing.assert_array_equal(nb.knn, ref_nb.knn)
    np.testing.assert_array_equal(nb.knn_dist, ref_nb.knn_dist)
    to_goal = pos[learners] - goals[groups[learners]]
    np.testing.assert_array_equal(
        goal_d, np.sqrt(to_goal[:, 0] ** 2 + to_goal[:, 1] ** 2)
    )
    np.testing.assert_array_equal(group_d, group_goal_distance(pos, groups, goals))
    ref = learner_sensor(learners, groups, ref_nb, r1, q, global_sensing=global_sensing)
    np.testing.assert_array_equal(sensor.counts, ref.counts)
    np.testing.assert_array_equal(sensor.has_mate, ref.has_mate)
    np.testing.assert_array_equal(sensor.other_sectors, ref.other_sectors)
    # The search it returns answers queries as the separate one does.
    a, b = nb.pairs, ref_nb.pairs
    for field in ("i", "j", "dist", "offset"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
