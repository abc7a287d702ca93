"""Heterogeneous robots: per-group speeds and radii (``group_speeds``, ``group_radii``).

Default sizes: r2 = 1.5, dt = 0.1 s, 2 substeps; the circle layout puts the two
groups' starts and goals on opposite sides, so the groups cross head-on.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import segswarm
from segswarm.config import SegregationConfig
from segswarm.sim.contacts import touching_pairs
from segswarm.sim.metrics import group_goal_distance
from segswarm.sim.neighbors import find_neighbors
from segswarm.sim.world import World

FAST, SLOW = 1.0, 0.5


def cross(policy, speeds, radii=(0.1, 0.15), steps=400):
    """Run the scripted swarm; (arrival step per group, start distances, env)."""
    env = segswarm.parallel_env(n_groups=2, robots_per_group=5, n_learners=0,
                                scripted_policy=policy, group_speeds=speeds,
                                group_radii=radii)  # fmt: skip
    env.reset(seed=0)
    cfg = env.config
    d0 = group_goal_distance(env.positions, env.groups, env.goals)
    arrived = [None, None]
    top = np.asarray(speeds)[env.groups] * cfg.dt * (1 + 1e-9)
    moved = np.zeros(cfg.n_robots)
    for t in range(1, steps + 1):
        before = env.positions.copy()
        env.step({})
        step = np.linalg.norm(env.positions - before, axis=1)
        # No robot moves faster than its group's speed.
        assert np.all(step <= top), (t, step / top)
        moved = np.maximum(moved, step)
        g = group_goal_distance(env.positions, env.groups, env.goals)
        for k in range(2):
            if arrived[k] is None and g[k] < cfg.r2:
                arrived[k] = t
        if None not in arrived:
            break
    return arrived, d0, moved, env


@pytest.mark.parametrize("policy", ["goal-orca", "fl-orca"])
def test_a_fast_and_a_slow_group_cross_and_the_fast_one_arrives_first(policy):
    (fast, slow), d0, moved, env = cross(policy, (FAST, SLOW))
    cfg = env.config
    assert fast is not None and slow is not None  # both arrive
    assert env.collisions_so_far == 0
    # A group's mean distance to its goal falls by at most its speed * dt per
    # step: the slow group needs at least ceil((d0 - r2) / (0.5 * 0.1)) steps
    # (129 on this scene, d0 = 7.95 m).
    slow_bound = math.ceil((d0[1] - cfg.r2) / (SLOW * cfg.dt))
    fast_bound = math.ceil((d0[0] - cfg.r2) / (FAST * cfg.dt))
    assert slow_bound == 129 and fast_bound == 66
    assert slow >= slow_bound
    # The fast group takes at most 50 % longer than its straight-line bound
    # (detours round the slow group, flocking): it arrives 129 - 99 = 30 steps
    # (3 s) earlier at least.
    assert fast <= 1.5 * fast_bound
    assert slow - fast >= slow_bound - math.floor(1.5 * fast_bound) == 30
    # Each group did travel at its own speed.
    g = env.groups
    assert moved[g == 0].max() > 0.95 * FAST * cfg.dt
    assert moved[g == 1].max() > 0.95 * SLOW * cfg.dt


def test_equal_speeds_arrive_together():
    # The control: the same scene at one speed, the groups arrive within a few
    # steps of each other (the speed field is what separates them above).
    (a, b), *_ = cross("goal-orca", (FAST, FAST))
    assert a is not None and b is not None and abs(a - b) <= 5


def test_unset_fields_are_todays_scalars():
    cfg = SegregationConfig(n_groups=3)
    assert cfg.speeds_by_group == (1.0, 1.0, 1.0)
    assert cfg.radii_by_group == (0.1, 0.1, 0.1)
    assert not cfg.heterogeneous
    h = SegregationConfig(n_groups=2, group_speeds=[1.0, 0.5], group_radii=(0.1, 0.12))
    assert h.group_speeds == (1.0, 0.5) and h.max_speed == 1.0
    assert (h.max_robot_radius, h.min_robot_radius) == (0.12, 0.1)


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"group_speeds": (1.0,)}, r"group_speeds must have one entry per group"),
        ({"group_speeds": (1.0, 0.0)}, r"group_speeds\[1\] must be in \(0, 1000\]"),
        ({"group_radii": "ab"}, r"group_radii must be a tuple"),
        ({"group_radii": (0.1, -1.0)}, r"group_radii\[1\] must be in \(0, 10\]"),
        ({"group_speeds": (1.0, 3.0)}, r"max\(group_speeds\)\*dt/substeps"),
        ({"group_radii": (0.1, 0.3)}, r"r1 must be > 2\*max\(group_radii\)"),
        ({"group_radii": (0.1, 0.2)}, r"spawn_spacing must be in \[2\*max\(group_ra"),
        (
            {"group_radii": (0.1, 0.06), "substeps": 4, "collision_slop": 0.08},
            r"collision_slop must be in \[0, min\(group_radii\)",
        ),
    ],
)
def test_bad_group_fields_are_refused_naming_the_field(fields, match):
    with pytest.raises((ValueError, TypeError), match=match):
        SegregationConfig(n_groups=2, **fields)


def test_discs_of_different_radii_stop_at_the_sum_of_their_radii():
    # Radii 0.1 and 0.2 driven head-on at 1 m/s from 1 m apart: they stop at
    # centre distance 0.3 (to the slop), not 0.2 (two small discs) or 0.4.
    w = World(np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([0.1, 0.2]), 1e-3)
    touched = False
    for _ in range(10):
        touched |= w.step(np.array([[1.0, 0.0], [-1.0, 0.0]]), 0.1, 2).size > 0
    d = float(np.linalg.norm(w.positions[1] - w.positions[0]))
    assert touched and 0.3 - 1e-3 <= d <= 0.3 + 1e-3
    # The contact threshold is per pair: 0.25 apart touches (< 0.1 + 0.2)
    # with these radii, not with two discs of 0.1.
    pos = np.array([[0.0, 0.0], [0.25, 0.0]])
    nb = find_neighbors(pos, 1.5, 1)
    none = np.zeros((0, 2), dtype=np.intp)
    assert touching_pairs(none, nb, np.array([0.1, 0.2])).tolist() == [[0, 1]]
    assert touching_pairs(none, nb, 0.1).size == 0


def test_a_learner_moves_at_its_groups_speed():
    env = segswarm.parallel_env(n_groups=2, robots_per_group=5, n_learners=2,
                                learner_groups=(0, 1), group_speeds=(FAST, SLOW),
                                learner_avoidance="none")  # fmt: skip
    env.reset(seed=0)
    robots = env.learner_robots
    before = env.positions[robots].copy()
    env.step(dict.fromkeys(env.agents, env.config.n_sectors))  # straight to goal
    step = np.linalg.norm(env.positions[robots] - before, axis=1)
    np.testing.assert_allclose(step, [FAST * 0.1, SLOW * 0.1], rtol=1e-6)


def test_robots_are_drawn_at_their_groups_radius():
    pytest.importorskip("pygame")
    env = segswarm.parallel_env(
        n_groups=2,
        robots_per_group=2,
        n_learners=0,
        group_radii=(0.1, 0.15),
        render_mode="rgb_array",
    )
    pos = np.array([[-2.0, -1.0], [-1.0, -1.0], [1.0, 1.0], [2.0, 1.0]])
    env.reset(seed=0, options={"positions": pos})
    frame = env.render()
    r = env._renderer
    for i in range(4):
        g = int(env.groups[i])
        x, y = r._px(env.positions[i]).astype(int)
        # A point 0.125 m right of the centre: inside a 0.15 m disc, not 0.1.
        px, _ = r._px(env.positions[i] + [0.125, 0.0]).astype(int)
        inside = tuple(frame[y, px]) == tuple(frame[y, x])
        assert inside == (g == 1)


@pytest.mark.parametrize("policy", ["goal-orca", "fl-orca"])
def test_batched_vector_worlds_equal_lone_envs(policy):
    from segswarm.vector import SegregationVectorEnv

    kw = dict(n_groups=2, robots_per_group=5, max_steps=40, scripted_policy=policy,
              group_speeds=(FAST, SLOW), group_radii=(0.1, 0.14))  # fmt: skip
    venv = SegregationVectorEnv(2, **kw)
    assert venv._batched_policy  # the batched scripted policy, speeds stacked
    solo = [segswarm.parallel_env(**kw) for _ in range(2)]
    venv.reset(seed=3)
    for i, e in enumerate(solo):
        e.reset(seed=3 + i)
    rng = np.random.default_rng(0)
    for _ in range(30):
        acts = rng.integers(0, 9, size=2)
        venv.step(acts)
        for i, e in enumerate(solo):
            e.step({"learner_0": acts[i]})
            if not e.agents:  # the vector env resets a finished world
                e.reset()
            assert np.array_equal(venv.envs[i].positions, e.positions)


def test_orca_backends_agree_with_per_robot_radii_and_speed_limits():
    from segswarm.policies.orca import orca_velocities

    rng = np.random.default_rng(7)
    n, k = 24, 6
    radius = rng.uniform(0.08, 0.2, n)
    top = rng.uniform(0.4, 1.2, n)
    for _ in range(20):
        pos = rng.uniform(-1.5, 1.5, (n, 2))
        vel = rng.normal(0, 0.5, (n, 2))
        pref = rng.normal(0, 1.0, (n, 2))
        d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
        np.fill_diagonal(d, np.inf)
        nbrs = np.argsort(d, axis=1)[:, :k]
        args = (pos, vel, pref, nbrs, radius, top, 2.0, 0.1)
        a = orca_velocities(*args, backend="numba")
        b = orca_velocities(*args, backend="numpy")
        np.testing.assert_allclose(a, b, atol=1e-8)
        # Each robot keeps its own speed limit.
        assert np.all(np.linalg.norm(a, axis=1) <= top * (1 + 1e-9))


def test_orca_keeps_a_small_and_a_large_disc_apart():
    from segswarm.policies.orca import orca_velocities

    # Head-on at 1 m/s, 0.5 m apart, radii 0.1 and 0.2: the ORCA velocities,
    # integrated for 1 s, never bring the centres closer than 0.1 + 0.2.
    pos = np.array([[0.0, 0.0], [0.5, 0.01]])
    vel = np.array([[1.0, 0.0], [-1.0, 0.0]])
    radius = np.array([0.1, 0.2])
    nbrs = np.array([[1], [0]])
    closest = np.inf
    for _ in range(100):
        vel = orca_velocities(pos, vel, vel * 0 + [[1.0, 0], [-1.0, 0]], nbrs,
                              radius, 1.0, 2.0, 0.01)  # fmt: skip
        pos = pos + 0.01 * vel
        closest = min(closest, float(np.linalg.norm(pos[1] - pos[0])))
    assert closest >= 0.3 - 1e-6


# --- group_radii on maps ---------------------------------------------------------


@pytest.mark.parametrize("name", ["doorway", "corridor", "pillars", "cross"])
def test_group_radii_are_accepted_on_the_builtin_maps(name):
    from segswarm.sim.maps import _CACHE, resolve_map

    cfg = SegregationConfig(n_groups=3, robots_per_group=10, map=name,
                            group_radii=(0.1, 0.15, 0.12))  # fmt: skip
    # The map is the one built for robots of the largest radius.
    same = SegregationConfig(n_groups=3, robots_per_group=10, map=name,
                             robot_radius=0.15)  # fmt: skip
    # Built anew (the cache would hand back the same object for both keys).
    _CACHE.clear()
    built_for_radii = resolve_map(cfg)
    _CACHE.clear()
    assert built_for_radii == resolve_map(same)
    if name == "doorway":
        upper = resolve_map(cfg).obstacles[0].vertices  # the wall above the gap
        assert min(y for _, y in upper) == pytest.approx(0.5 * 12 * 0.15)


def _slit(tmp_path, gap):
    """A map file: a wall across the arena at x = 0 with a slit ``gap`` wide."""
    import json

    doc = {
        "obstacles": [
            {"type": "segment", "a": [0.0, gap / 2], "b": [0.0, 7.0]},
            {"type": "segment", "a": [0.0, -gap / 2], "b": [0.0, -7.0]},
        ],
        "starts": [[-5.0, -2.5], [-5.0, 2.5]],
        "goals": [[5.0, -2.5], [5.0, 2.5]],
        "bounds": [-8.0, -6.0, 8.0, 6.0],
    }
    path = tmp_path / "slit.json"
    path.write_text(json.dumps(doc))
    return str(path)


def test_group_radii_too_wide_for_a_map_are_refused_naming_the_field(tmp_path):
    # A 0.5 m slit: robots of radius 0.1 pass it, a robot of radius 0.3 (0.6 m
    # wide) cannot, so group 1 could never reach its goal.
    path = _slit(tmp_path, 0.5)
    big = dict(n_groups=2, robots_per_group=5, r1=0.7, spawn_spacing=0.6, map=path)
    SegregationConfig(**big)  # robot_radius 0.1
    SegregationConfig(**big, group_radii=(0.1, 0.1))
    with pytest.raises(ValueError, match=r"unreachable") as err:
        SegregationConfig(**big, group_radii=(0.1, 0.3))
    msg = str(err.value)
    assert f"map={path!r}" in msg and "2*max(group_radii)=0.6 m wide" in msg


def test_reset_positions_are_checked_with_each_robots_own_radius():
    env = segswarm.parallel_env(n_groups=2, robots_per_group=5, n_learners=0,
                                map="doorway", group_radii=(0.1, 0.15))  # fmt: skip
    env.reset(seed=0)
    pos = env.positions.copy()
    wall = env._episode.map.obstacles[0]  # x in [-0.1, 0.1], above the gap
    y = min(v[1] for v in wall.vertices) + 1.0
    # 0.12 m from the wall's face: clear for a robot of radius 0.1 (group 0),
    # touching for one of radius 0.15 (group 1).
    small, large = 0, 5
    assert env.groups[small] == 0 and env.groups[large] == 1
    pos[small] = (-0.22, y)
    env.reset(seed=0, options={"positions": pos})
    pos[small] = env.positions[small] - [2.0, 0.0]
    pos[large] = (-0.22, y)
    with pytest.raises(ValueError, match=r"robot 5 touches .*group_radii\[1\]=0.15"):
        env.reset(seed=0, options={"positions": pos})


def test_obstacle_gaps_use_each_robots_own_radius():
    from segswarm.sim.obstacles import Map, Segment, padded_gaps

    # A wall at x = 1; robots at x = 0 and x = 0.5 of radii 0.1 and 0.2.
    m = Map("wall", (Segment((1.0, -5.0), (1.0, 5.0), 0.0),))
    pos = np.array([[0.0, 0.0], [0.5, 1.0]])
    normals, gaps, valid = padded_gaps(pos, np.array([0.1, 0.2]), m, 2.0)
    assert valid.all()
    np.testing.assert_allclose(gaps[:, 0], [1.0 - 0.1, 0.5 - 0.2], atol=1e-12)
    np.testing.assert_allclose(normals[:, 0], [[-1.0, 0.0], [-1.0, 0.0]], atol=1e-12)
