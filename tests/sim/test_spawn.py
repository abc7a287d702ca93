"""Spawn layouts and the validation of custom scenes."""

from __future__ import annotations

import math
import re
import time

import numpy as np
import pytest
from scipy.spatial import cKDTree

import segswarm
from segswarm.config import SegregationConfig
from segswarm.sim.spawn import (
    group_disc_radius,
    min_spawn_radius,
    scene_from_options,
    spawn,
)
from segswarm.sim.world import MAX_COORDINATE

R = 0.1
EPS = 1e-9


def _min_distance(pos: np.ndarray) -> float:
    dist, _ = cKDTree(pos).query(pos, k=2)
    return float(dist[:, 1].min())


def _pair_cfg(**kw) -> SegregationConfig:
    return SegregationConfig(n_groups=1, robots_per_group=2, robot_radius=R, **kw)


@pytest.mark.parametrize("layout", ["circle", "line"])
@pytest.mark.parametrize("groups", [1, 2, 3, 4, 8])
@pytest.mark.parametrize("robots", [2, 5, 10, 25, 125])
def test_default_layouts_keep_every_robot_spawn_spacing_apart(layout, groups, robots):
    cfg = SegregationConfig(n_groups=groups, robots_per_group=robots, layout=layout)
    for seed in range(3):
        scene = spawn(cfg, np.random.default_rng(seed))
        assert _min_distance(scene.positions) >= cfg.spawn_spacing - 1e-12


@pytest.mark.parametrize("groups", [2, 3, 8])
@pytest.mark.parametrize("robots", [2, 10, 125])
def test_smallest_valid_spawn_radius_keeps_robots_apart(groups, robots):
    low = min_spawn_radius(SegregationConfig(n_groups=groups, robots_per_group=robots))
    cfg = SegregationConfig(n_groups=groups, robots_per_group=robots, spawn_radius=low)
    for seed in range(5):
        scene = spawn(cfg, np.random.default_rng(seed))
        assert _min_distance(scene.positions) >= cfg.spawn_spacing - 1e-12


def test_smallest_valid_spawn_radius_by_hand():
    # 10 robots, spacing 0.3: lattice pitch 0.375, disc radius
    # 0.375 * (sqrt(10 sqrt(3) / (2 pi)) + 1) = 0.99761 m.
    rho = 0.375 * (math.sqrt(10 * math.sqrt(3) / (2 * math.pi)) + 1)
    assert group_disc_radius(10, 0.3) == pytest.approx(rho)
    two = SegregationConfig(n_groups=2, robots_per_group=10)
    four = SegregationConfig(n_groups=4, robots_per_group=10)
    # Two centres 2R apart, four on a square 2R sin(45 deg) apart.
    assert min_spawn_radius(two) == pytest.approx(rho + 0.15)
    assert min_spawn_radius(four) == pytest.approx((rho + 0.15) * math.sqrt(2))
    assert min_spawn_radius(SegregationConfig(n_groups=1, robots_per_group=10)) == 0
    line = SegregationConfig(n_groups=8, robots_per_group=10, layout="line")
    assert min_spawn_radius(line) == 0


def test_too_small_spawn_radius_names_the_field_and_the_smallest_value():
    cfg = SegregationConfig(n_groups=8, robots_per_group=10, spawn_radius=0.5)
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    with pytest.raises(ValueError, match="spawn_radius") as err:
        spawn(cfg, rng)
    assert rng.bit_generator.state == state  # nothing drawn
    shown = float(
        re.search(r"smallest valid spawn_radius is ([0-9.e+-]+) m", str(err.value))[1]
    )
    assert min_spawn_radius(cfg) <= shown <= min_spawn_radius(cfg) * (1 + 1e-5)
    ok = cfg.replace(spawn_radius=shown)
    assert _min_distance(spawn(ok, rng).positions) >= ok.spawn_spacing - 1e-12
    with pytest.raises(ValueError, match="spawn_radius"):
        spawn(cfg.replace(spawn_radius=min_spawn_radius(cfg) * (1 - 1e-9)), rng)


def test_line_layout_accepts_any_spawn_radius():
    cfg = SegregationConfig(
        n_groups=8, robots_per_group=10, layout="line", spawn_radius=0.1
    )
    scene = spawn(cfg, np.random.default_rng(0))
    assert _min_distance(scene.positions) >= cfg.spawn_spacing - 1e-12


def test_env_with_too_small_spawn_radius_fails_at_reset_and_stays_usable():
    env = segswarm.parallel_env(n_groups=8, robots_per_group=10, spawn_radius=0.5)
    with pytest.raises(ValueError, match=r"spawn_radius.*smallest valid"):
        env.reset(seed=0)
    assert env.episode_over
    # Custom positions do not use the layout's: its spawn_radius may be small.
    pos = np.stack(np.meshgrid(np.arange(10), np.arange(8)), -1).reshape(-1, 2) * 0.5
    obs, _ = env.reset(seed=0, options={"positions": pos})
    assert set(obs) == set(env.agents)


@pytest.mark.parametrize(
    ("distance", "ok"), [(2 * R - EPS, False), (2 * R, True), (2 * R + EPS, True)]
)
def test_two_robots_just_closer_than_a_diameter_are_rejected(distance, ok):
    cfg = _pair_cfg()
    opts = {"positions": [[0.0, 0.0], [distance, 0.0]]}
    if ok:
        scene, _ = scene_from_options(cfg, opts, np.random.default_rng(0))
        assert scene.positions[1, 0] == distance
    else:
        with pytest.raises(
            ValueError, match=r"options\['positions'\]: robots 0 and 1 overlap"
        ):
            scene_from_options(cfg, opts, np.random.default_rng(0))


def test_the_closest_pair_is_named():
    cfg = SegregationConfig(n_groups=1, robots_per_group=5, robot_radius=R)
    pos = [[0, 0], [1, 0], [0, 1], [1.15, 0.1], [3, 3]]  # 1-3: 0.18 m apart
    with pytest.raises(ValueError, match=r"robots 1 and 3 overlap \(distance 0\.18"):
        scene_from_options(cfg, {"positions": pos}, np.random.default_rng(0))


def test_coincident_robots_are_rejected():
    cfg = SegregationConfig(n_groups=1, robots_per_group=3, robot_radius=R)
    pos = [[5.0, 5.0], [0.0, 0.0], [5.0, 5.0]]
    with pytest.raises(ValueError, match=r"robots 0 and 2 overlap \(distance 0 "):
        scene_from_options(cfg, {"positions": pos}, np.random.default_rng(0))


@pytest.mark.parametrize("x", [1.2e9, -1.2e9, 1e300, MAX_COORDINATE * (1 + 1e-12)])
def test_positions_beyond_the_world_range_are_rejected(x):
    cfg = _pair_cfg()
    with pytest.raises(ValueError, match=r"positions.*\[-1e\+06, 1e\+06\] m"):
        scene_from_options(
            cfg, {"positions": [[0, 0], [x, 0]]}, np.random.default_rng(0)
        )
    with pytest.raises(ValueError, match=r"goals.*\[-1e\+06, 1e\+06\] m"):
        scene_from_options(cfg, {"goals": [[0, x]]}, np.random.default_rng(0))


def test_positions_at_the_world_range_work_in_the_env():
    env = segswarm.parallel_env(n_groups=1, robots_per_group=2, max_steps=5)
    m = MAX_COORDINATE
    env.reset(seed=0, options={"positions": [[m, -m], [m - 0.5, -m]]})
    env.step(dict.fromkeys(env.agents, 8))
    assert np.all(np.isfinite(env.state()))


@pytest.mark.parametrize(
    ("groups", "robots", "budget"), [(8, 1250, 1.0), (8, 12500, 10.0)]
)
def test_large_custom_scenes_validate_fast(groups, robots, budget):
    cfg = SegregationConfig(n_groups=groups, robots_per_group=robots)
    n = cfg.n_robots
    side = math.ceil(math.sqrt(n))
    pos = np.stack(np.meshgrid(np.arange(side), np.arange(side)), -1).reshape(-1, 2)
    pos = pos[:n] * 0.25
    t0 = time.perf_counter()
    scene, _ = scene_from_options(cfg, {"positions": pos}, np.random.default_rng(0))
    assert time.perf_counter() - t0 < budget
    assert scene.positions.shape == (n, 2)
    bad = pos.astype(float)
    bad[-1] = bad[0] + (0.15, 0.0)
    with pytest.raises(ValueError, match="overlap"):
        scene_from_options(cfg, {"positions": bad}, np.random.default_rng(0))
