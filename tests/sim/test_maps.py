"""Maps: geometry, validation, built-in maps (solvable), spawning on maps."""

from __future__ import annotations

import json
import math
from collections import deque

import numpy as np
import pytest

from segswarm.config import SegregationConfig
from segswarm.sim.maps import (
    BUILTIN_MAPS,
    MapError,
    load_map_file,
    map_centres,
    map_to_json,
    parse_map,
    resolve_map,
)
from segswarm.sim.obstacles import (
    Circle,
    Map,
    Polygon,
    Segment,
    obstacle_distance,
    polygon,
)
from segswarm.sim.spawn import group_disc_radius, spawn


def _cfg(**kw):
    base = {"n_groups": 2, "robots_per_group": 10, "n_learners": 0}
    base.update(kw)
    return SegregationConfig(**base)


# --- geometry, hand-worked ---------------------------------------------------


def test_signed_distance_hand_worked():
    m = Map(
        "t",
        (
            Circle((0.0, 0.0), 1.0),
            Segment((3.0, 0.0), (5.0, 0.0), 0.5),
            Polygon(((10.0, 0.0), (12.0, 0.0), (12.0, 2.0), (10.0, 2.0))),
        ),
    )
    pts = np.array(
        [
            [0.0, 2.5],  # circle: 1.5 outside
            [0.0, 0.25],  # circle: 0.75 inside
            [4.0, 1.0],  # capsule side: 1 - 0.5
            [6.0, 0.0],  # capsule end: 1 - 0.5
            [9.0, 1.0],  # square: 1 left of its edge
            [13.0, 3.0],  # square corner: sqrt(2)
            [10.5, 1.0],  # square inside: 0.5 from the left edge
        ]
    )
    d, k = obstacle_distance(m, pts)
    np.testing.assert_allclose(
        d, [1.5, -0.75, 0.5, 0.5, 1.0, math.sqrt(2), -0.5], atol=1e-12
    )
    assert k.tolist() == [0, 0, 1, 1, 2, 2, 2]


def test_polygon_checks():
    with pytest.raises(MapError, match="self-intersecting"):
        polygon([[0, 0], [1, 1], [1, 0], [0, 1]])  # a bow tie
    with pytest.raises(MapError, match="not convex"):
        polygon([[0, 0], [2, 0], [1, 0.5], [2, 2], [0, 2]])  # an arrow
    with pytest.raises(MapError, match="at least 3"):
        polygon([[0, 0], [1, 0]])
    with pytest.raises(MapError, match="coincide"):
        polygon([[0, 0], [1, 0], [1, 0], [0, 1]])
    with pytest.raises(MapError, match=r"zero area|not convex"):
        polygon([[0, 0], [1, 0], [2, 0]])
    # Clockwise input is stored counter-clockwise (positive area).
    p = polygon([[0, 0], [0, 1], [1, 1], [1, 0]])
    v = np.array(p.vertices)
    area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    assert area == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ({"obstacles": [], "walls": []}, "unknown key"),
        ({"obstacles": [{"type": "box"}]}, "type must be"),
        ({"obstacles": [{"type": "circle", "center": [0, 0]}]}, "missing"),
        ({"obstacles": [{"type": "circle", "center": [0, 0], "radius": -1}]}, "> 0"),
        ({"obstacles": [{"type": "segment", "a": [0, 0], "b": [0, 0]}]}, "distinct"),
        ({"obstacles": [], "starts": [[0, 0]]}, "together"),
        ({"obstacles": [], "bounds": [1, 0, 0, 1]}, "bounds"),
        (
            {"obstacles": [{"type": "circle", "center": [0, "x"], "radius": 1}]},
            "center.1.",
        ),
    ],
)
def test_parse_errors_name_the_entry(doc, message):
    with pytest.raises(MapError, match=message):
        parse_map(doc)


def _write(tmp_path, doc, name="m.json"):
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return str(path)


def test_user_map_file(tmp_path):
    doc = {
        "obstacles": [
            {"type": "circle", "center": [0.0, 0.0], "radius": 0.8},
            {"type": "segment", "a": [-1.0, 3.0], "b": [1.0, 3.0], "radius": 0.05},
            {"type": "polygon", "vertices": [[1, -4], [2, -4], [2, -3], [1, -3]]},
        ],
        "starts": [[-5.0, 0.0], [5.0, 0.0]],
        "goals": [[5.0, 0.0], [-5.0, 0.0]],
    }
    cfg = _cfg(map=_write(tmp_path, doc))
    m = resolve_map(cfg)
    assert len(m.obstacles) == 3
    centres, goals = map_centres(m, cfg)
    assert centres.tolist() == doc["starts"] and goals.tolist() == doc["goals"]
    assert parse_map(map_to_json(m), m.name) == m  # the format round-trips


def test_user_map_errors(tmp_path):
    starts = {"starts": [[-5.0, 0.0], [5.0, 0.0]], "goals": [[5.0, 0.0], [-5.0, 0.0]]}
    inside = {"obstacles": [{"type": "circle", "center": [5.0, 0.0], "radius": 0.5}]}
    with pytest.raises(ValueError, match="start"):  # group 1 starts on it
        _cfg(map=_write(tmp_path, {**inside, **starts}, "a.json"))
    goal_in = {
        "obstacles": [{"type": "circle", "center": [0.0, 4.0], "radius": 0.5}],
        "starts": [[-5.0, 0.0], [5.0, 0.0]],
        "goals": [[0.0, 4.0], [-5.0, 0.0]],
    }
    with pytest.raises(ValueError, match=r"goal .* inside"):
        _cfg(map=_write(tmp_path, goal_in, "b.json"))
    # Group 0's goal walled in by a closed square of capsules.
    box = [[3.0, -1.0], [7.0, -1.0], [7.0, 1.0], [3.0, 1.0]]
    walls = [
        {"type": "segment", "a": box[i], "b": box[(i + 1) % 4], "radius": 0.05}
        for i in range(4)
    ]
    closed = {"obstacles": walls, "starts": [[-5.0, 0.0], [-5.0, 4.0]],
              "goals": [[5.0, 0.0], [5.0, 4.0]]}  # fmt: skip
    with pytest.raises(ValueError, match="unreachable"):
        _cfg(map=_write(tmp_path, closed, "c.json"))
    with pytest.raises(ValueError, match="2 groups"):
        _cfg(n_groups=3, map=_write(tmp_path, {"obstacles": [], **starts}, "d.json"))
    with pytest.raises(ValueError, match="no map file"):
        _cfg(map=str(tmp_path / "missing.json"))
    with pytest.raises(ValueError, match="did you mean 'doorway'"):
        _cfg(map="dorway")
    with pytest.raises(ValueError, match="at most 4 groups"):
        _cfg(map="cross", n_groups=5)
    bad = tmp_path / "e.json"
    bad.write_text("{not json")
    with pytest.raises(MapError, match="not valid JSON"):
        load_map_file(bad)


# --- built-in maps -------------------------------------------------------------


def _bfs_reachable(m, start, goal, robot_radius, cell=0.1):
    """Independent planner: 4-connected BFS on cells a robot fits in."""
    verts = m.packed[0]
    pts = np.concatenate([np.array([start, goal]), verts])
    lo = pts.min(axis=0) - 3.0
    hi = pts.max(axis=0) + 3.0
    xs = np.arange(lo[0], hi[0], cell)
    ys = np.arange(lo[1], hi[1], cell)
    xx, yy = np.meshgrid(xs, ys, indexing="ij")
    # Clearance from first principles: point-to-hull distance per obstacle.
    clear = np.full(xx.shape, np.inf)
    for ob in m.obstacles:
        v = np.array(ob.vertices)
        if len(v) == 1:
            d = np.hypot(xx - v[0, 0], yy - v[0, 1])
        else:
            d = np.full(xx.shape, np.inf)
            edges = len(v) if len(v) >= 3 else 1
            inside = (
                np.ones(xx.shape, bool) if len(v) >= 3 else np.zeros(xx.shape, bool)
            )
            for e in range(edges):
                a, b = v[e], v[(e + 1) % len(v)]
                ab = b - a
                t = np.clip(
                    ((xx - a[0]) * ab[0] + (yy - a[1]) * ab[1]) / (ab @ ab), 0, 1
                )
                d = np.minimum(
                    d, np.hypot(xx - a[0] - t * ab[0], yy - a[1] - t * ab[1])
                )
                inside &= ab[0] * (yy - a[1]) - ab[1] * (xx - a[0]) >= 0
            d = np.where(inside, -d, d)
        clear = np.minimum(clear, d - ob.radius)
    free = clear > robot_radius

    def idx(p):
        return round((p[0] - xs[0]) / cell), round((p[1] - ys[0]) / cell)

    s, g = idx(start), idx(goal)
    assert free[s] and free[g]
    seen = np.zeros_like(free)
    seen[s] = True
    todo = deque([s])
    while todo:
        i, j = todo.popleft()
        if (i, j) == g:
            return True
        for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            inside = 0 <= a < free.shape[0] and 0 <= b < free.shape[1]
            if inside and free[a, b] and not seen[a, b]:
                seen[a, b] = True
                todo.append((a, b))
    return False


CASES = [(name, m) for name in BUILTIN_MAPS if name != "empty" for m in (2, 3, 4)]


@pytest.mark.parametrize(("name", "m"), CASES)
def test_builtin_maps_are_solvable_and_spawn_clear(name, m):
    cfg = _cfg(map=name, n_groups=m)
    world_map = resolve_map(cfg)
    assert world_map.obstacles
    if name == "pillars":
        assert len(world_map.obstacles) >= 20
        assert all(isinstance(o, Circle) for o in world_map.obstacles)
    centres, goals = map_centres(world_map, cfg)
    for g in range(m):
        assert _bfs_reachable(world_map, centres[g], goals[g], cfg.robot_radius), g
    # No robot starts inside or touching an obstacle (several draws).
    for seed in range(3):
        scene = spawn(cfg, np.random.default_rng(seed))
        d, _ = obstacle_distance(world_map, scene.positions)
        assert d.min() > cfg.robot_radius
        np.testing.assert_array_equal(scene.goals, goals)
    # The start discs hold their groups.
    rho = group_disc_radius(cfg.robots_per_group, cfg.spawn_spacing)
    d, _ = obstacle_distance(world_map, centres)
    assert d.min() > rho + cfg.robot_radius


def test_builtin_maps_are_fixed():
    # Built twice (cache cleared) the same: a map is part of the task.
    from segswarm.sim.maps import clear_map_cache

    a = resolve_map(_cfg(map="pillars"))
    clear_map_cache()
    assert resolve_map(_cfg(map="pillars")) == a


def test_empty_map_is_the_layout():
    cfg = _cfg()
    assert resolve_map(cfg).empty
    with_map = spawn(cfg, np.random.default_rng(4))
    plain = spawn(_cfg(map="empty"), np.random.default_rng(4))
    np.testing.assert_array_equal(with_map.positions, plain.positions)


def test_reset_positions_on_an_obstacle_are_refused():
    import segswarm

    env = segswarm.parallel_env(n_groups=2, robots_per_group=10, n_learners=0,
                                map="doorway")  # fmt: skip
    scene_cfg = env.unwrapped.config if hasattr(env, "unwrapped") else env.config
    pos = spawn(scene_cfg, np.random.default_rng(0)).positions
    pos[3] = (0.0, 3.0)  # inside the doorway's upper wall
    with pytest.raises(ValueError, match="robot 3 touches obstacles"):
        env.reset(seed=0, options={"positions": pos})


# --- the learner's obstacle sensor ---------------------------------------------


def test_sector_obstacle_distance_hand_worked():
    from segswarm.sim.obstacles import OBSTACLE_RAYS, sector_obstacle_distance

    # A thin wall x = 1 (capsule radius 0.05), robot at the origin, q = 8,
    # r2 = 1.5: a ray at angle a meets it at 0.95 / cos(a) where cos(a) > 0.
    m = Map("wall", (Segment((1.0, -10.0), (1.0, 10.0), 0.05),))
    verts, starts, radii = m.packed
    q, r2 = 8, 1.5
    got = sector_obstacle_distance(
        np.zeros((1, 2)), verts, starts, radii, q, r2, OBSTACLE_RAYS
    )[0]
    want = np.ones(q)
    for j in range(q):
        for s in range(OBSTACLE_RAYS):
            a = -np.pi + (j + (s + 0.5) / OBSTACLE_RAYS) * 2 * np.pi / q
            if np.cos(a) > 0:
                want[j] = min(want[j], min(0.95 / np.cos(a), r2) / r2)
    np.testing.assert_allclose(got, want, atol=1e-7)
    assert (want[[3, 4]] < 0.7).all() and (want[[0, 1, 6, 7]] == 1.0).all()


def test_obstacle_observation_in_the_env():
    import segswarm

    kw = {"n_groups": 2, "robots_per_group": 5, "observation": "paper+obstacles"}
    env = segswarm.parallel_env(**kw)
    obs, _ = env.reset(seed=3)
    (o,) = obs.values()
    assert o.shape == (3 * 8,) and (o[16:] == 1.0).all()  # empty map: nothing
    plain = segswarm.parallel_env(n_groups=2, robots_per_group=5)
    (p,) = plain.reset(seed=3)[0].values()
    np.testing.assert_array_equal(o[:16], p)  # the paper part is unchanged
    env = segswarm.parallel_env(**kw, map="doorway")
    obs, _ = env.reset(seed=3)
    space = env.observation_space("learner_0")
    assert all(space.contains(v) for v in obs.values())
