"""Map files that used to escape with raw errors, or were accepted wrongly.

Each case is refused by a :class:`MapError` (a ValueError) naming the file and
the field, before anything is built; map files obey the bounds reset options
obey (:data:`MAX_COORDINATE`) and the layouts' rule that group spawn discs lie
``spawn_spacing`` apart.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import segswarm
from segswarm.cli import main
from segswarm.config import SegregationConfig
from segswarm.sim.layout import group_disc_radius
from segswarm.sim.map_values import MapError
from segswarm.sim.maps import load_map_file, parse_map
from segswarm.sim.obstacles import Circle, Map, polygon
from segswarm.sim.routes import plan_grid
from segswarm.sim.world import MAX_COORDINATE


def _cfg(**kw):
    base = {"n_groups": 2, "robots_per_group": 10, "n_learners": 0}
    base.update(kw)
    return SegregationConfig(**base)


def _write(tmp_path, doc, name="m.json"):
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return str(path)


def _circle(center, radius=1.0):
    return {"type": "circle", "center": center, "radius": radius}


def _refused(tmp_path, doc, field, name="m.json"):
    """The file is refused by load_map_file and by the config, naming ``field``."""
    path = _write(tmp_path, doc, name)
    with pytest.raises(MapError) as err:
        load_map_file(path)
    assert f"map file {path!r}" in str(err.value)
    assert field in str(err.value), str(err.value)
    with pytest.raises(ValueError, match=f"map file {path!r}"):
        _cfg(map=path)
    return str(err.value)


# --- 1: nesting --------------------------------------------------------------


def test_deeply_nested_file_is_a_map_error(tmp_path, capsys):
    deep = "[" * 100_000 + "]" * 100_000
    msg = _refused(tmp_path, deep, "too deeply")
    path = _write(tmp_path, '{"obstacles": ' + deep + "}", "d.json")
    with pytest.raises(MapError, match="too deeply"):
        load_map_file(path)
    with pytest.raises(SystemExit) as done:
        main(["record", "--map", path, "--out", str(tmp_path / "o.json")])
    assert done.value.code == 2
    err = capsys.readouterr().err
    assert "too deeply" in err and "Traceback" not in err
    assert "nests its arrays and objects too deeply" in msg


def test_unreadable_text_is_a_map_error(tmp_path):
    path = tmp_path / "b.json"
    path.write_bytes(b'{"obstacles": [\xff]}')
    with pytest.raises(MapError, match="not UTF-8"):
        load_map_file(path)
    # Past Python's int-from-str digit limit (4300): json.load raises ValueError.
    _refused(tmp_path, '{"obstacles": [' + "1" * 5000 + "]}", "thousands of digits")


# --- 2: huge ints --------------------------------------------------------------


def test_huge_ints_name_the_field(tmp_path):
    big = "1" + "0" * 400
    msg = _refused(
        tmp_path, '{"obstacles": [{"type": "circle", "center": [0, 0], "radius": '
        + big + "}]}", "obstacles[0].radius",
    )  # fmt: skip
    assert "about 401 digits" in msg
    _refused(
        tmp_path,
        '{"obstacles": [{"type": "circle", "center": [' + big + ', 0], "radius": 1}]}',
        "obstacles[0].center[0]",
    )
    # From Python too, past a float's range (float() would overflow).
    with pytest.raises(MapError, match=r"starts\[1\]\[1\]"):
        parse_map({"starts": [[0, 0], [0, -(10**400)]], "goals": [[1, 1], [2, 2]]})


# --- 3: types of the type -----------------------------------------------------


@pytest.mark.parametrize("kind", [["circle"], {"c": 1}, None, 3, "box"])
def test_an_unhashable_or_unknown_type_names_the_field(tmp_path, kind):
    doc = {"obstacles": [_circle([0, 0]), {**_circle([5, 5]), "type": kind}]}
    msg = _refused(tmp_path, doc, "obstacles[1].type must be 'circle'")
    assert "unhashable type" not in msg


# --- 4, 5: magnitudes ------------------------------------------------------------


@pytest.mark.parametrize(
    ("doc", "field"),
    [
        (
            {"obstacles": [{"type": "polygon", "vertices": [
                [1e200, 0], [1.1e200, 0], [1e200, 1e199]]}]},
            "obstacles[0] (polygon).vertices[0][0]",
        ),
        ({"obstacles": [_circle([0, 0])], "bounds": [-1e300, -1e300, 1e300, 1e300]},
         "bounds[0]"),
        ({"obstacles": [_circle([1e300, 0])]}, "obstacles[0].center[0]"),
        ({"obstacles": [_circle([0, 0], 1e300)]}, "obstacles[0].radius"),
        ({"obstacles": [{"type": "segment", "a": [0, 0], "b": [0, -2e6]}]},
         "obstacles[0].b[1]"),
        ({"starts": [[1e16, 0], [1e16, 5]], "goals": [[0, 0], [0, 5]]},
         "starts[0][0]"),
        ({"starts": [[-5, 0], [5, 0]], "goals": [[5, 0], [-5, 1e7]]}, "goals[1][1]"),
    ],
)  # fmt: skip
def test_numbers_beyond_the_world_range_name_the_field(tmp_path, doc, field):
    msg = _refused(tmp_path, doc, field)
    low = "0" if field.endswith("radius") else f"-{MAX_COORDINATE:g}"
    assert f"within [{low}, {MAX_COORDINATE:g}]" in msg


def test_a_spawn_disc_must_lie_in_the_world_range(tmp_path):
    rho = group_disc_radius(10, 0.3)
    edge = MAX_COORDINATE - rho / 2  # the start in range, its disc not
    path = _write(tmp_path, {"starts": [[edge, 0], [0, 0]], "goals": [[0, 5], [5, 5]]})
    load_map_file(path)  # each point is in range: the disc depends on the config
    with pytest.raises(ValueError, match=r"starts\[0\] .*spawn disc") as err:
        _cfg(map=path)
    assert f"map file {path!r}" in str(err.value)
    assert "world's range" in str(err.value)


def test_starts_at_the_edge_of_the_range_spawn_apart(tmp_path):
    # At 1e16 m robots spawned 0.0005 m apart (float64) and a learner
    # "collided" at step 2; at 1e7 m state() (float32) merged their x values.
    # Within the range, robots spawn spawn_spacing apart, state() keeps every
    # robot distinct and nobody collides.
    x = MAX_COORDINATE - group_disc_radius(10, 0.3) - 1.0
    doc = {"starts": [[x, 0], [-x, 0]], "goals": [[x - 50, 0], [-x + 50, 0]]}
    env = segswarm.parallel_env(
        n_groups=2, robots_per_group=10, n_learners=1, map=_write(tmp_path, doc)
    )
    for seed in range(5):
        env.reset(seed=seed)
        pos = env.positions
        gaps = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1))
        np.fill_diagonal(gaps, np.inf)
        assert gaps.min() >= env.config.spawn_spacing
        state = env.state()
        assert len({tuple(row) for row in state[:, :2].tolist()}) == len(pos)
        for _ in range(3):
            _, _, term, _, _ = env.step(dict.fromkeys(env.agents, 0))
        assert env.collisions_so_far == 0 and not any(term.values())
    env.close()


def test_a_thin_arena_gets_a_bounded_grid():
    # By area alone, 2e6 m by 1e-9 m is 0 cells a side; by side, 2e7 cells.
    m = Map("strip", (Circle((0.0, 5.0), 1.0),), bounds=(-1e6, 0.0, 1e6, 1e-9))
    grid = plan_grid(m, np.zeros((1, 2)), np.ones((1, 2)), 0.1)
    assert grid.free.size <= 1_200_000


# --- 6: groups sharing a start ------------------------------------------------


def test_groups_sharing_a_start_are_refused(tmp_path):
    doc = {"starts": [[-5, 0], [-5, 0]], "goals": [[5, 0], [5, 3]]}
    path = _write(tmp_path, doc)
    with pytest.raises(ValueError) as err:
        _cfg(map=path)
    msg = str(err.value)
    assert f"map file {path!r}" in msg and "groups 0 and 1" in msg
    assert "starts[0] and starts[1]" in msg and "spawn_spacing=0.3" in msg
    # The same with obstacles on the map, and with the third group too near.
    doc = {
        "obstacles": [_circle([0, 20])],
        "starts": [[-5, 0], [5, 0], [5, 1]],
        "goals": [[5, 5], [-5, 5], [-5, -5]],
    }
    with pytest.raises(ValueError, match=r"groups 1 and 2 start 1 m apart"):
        _cfg(n_groups=3, map=_write(tmp_path, doc, "b.json"))


def test_starts_just_far_enough_apart_spawn_clear(tmp_path):
    need = 2 * group_disc_radius(10, 0.3) + 0.3
    doc = {"starts": [[0, 0], [need * (1 + 1e-9), 0]], "goals": [[0, 9], [3, 9]]}
    env = segswarm.parallel_env(
        n_groups=2, robots_per_group=10, n_learners=0, map=_write(tmp_path, doc)
    )
    for seed in range(5):
        env.reset(seed=seed)
        pos = env.positions
        gaps = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1))
        np.fill_diagonal(gaps, np.inf)
        assert gaps.min() >= env.config.spawn_spacing
    env.close()
    doc["starts"][1][0] = need * (1 - 1e-9)
    with pytest.raises(ValueError, match="groups 0 and 1"):
        _cfg(map=_write(tmp_path, doc, "b.json"))


# --- 7: polygons ------------------------------------------------------------------


def _ngon(k, r=10.0, centre=(0.0, 0.0)):
    t = np.linspace(0, 2 * math.pi, k, endpoint=False)
    return np.stack([centre[0] + r * np.cos(t), centre[1] + r * np.sin(t)], 1)


def test_large_convex_polygons_are_accepted():
    for k in (500, 20_000):
        v = _ngon(k)
        p = polygon(v.tolist())
        assert len(p.vertices) == k
        assert np.array_equal(np.array(p.vertices), v)  # already counter-clockwise
        cw = polygon(v[::-1].tolist())
        assert np.array_equal(np.array(cw.vertices), v)  # stored counter-clockwise
    # Far out, within the range: the area is taken about a vertex, not the origin.
    p = polygon(_ngon(64, 0.5, (999_000.0, -999_000.0)), limit=MAX_COORDINATE)
    assert len(p.vertices) == 64


@pytest.mark.parametrize(
    ("vertices", "message"),
    [
        ([[0, 0], [1, 1], [1, 0], [0, 1]], "self-intersecting"),  # a bow tie
        # A pentagram: every corner turns left, its edges wind round twice.
        (_ngon(5)[[0, 2, 4, 1, 3]].tolist(), "wind round 2 times"),
        ([[0, 0], [2, 0], [1, 0.5], [2, 2], [0, 2]], "vertex 2 is a reflex"),
        ([[0, 0], [1, 0], [2, 0], [1, 1]], "vertex 1 is a reflex or straight"),
        ([[0, 0], [1, 0], [1, 0], [0, 1]], "vertices 1 and 2 coincide"),
        ([[0, 0], [1e-7, 0], [0, 1e-7]], "zero area"),
        ([[0, 0], [1, 0]], "at least 3"),
        ("abc", "at least 3"),
        ([[0, 0], [1, 0], [0, True]], r"vertices\[2\]\[1\] must be a number"),
        ([[0, 0], [1, 0], [0, 1, 2]], r"vertices\[2\] must be a point"),
    ],
)
def test_polygon_errors_name_the_vertex(vertices, message):
    with pytest.raises(MapError, match=message):
        polygon(vertices)


def test_a_polygon_past_the_float_products_is_refused_not_overflowed():
    with pytest.raises(MapError, match="too large"):
        polygon([[0, 0], [1e200, 0], [0, 1e200]])


# --- 8: numbers are JSON numbers --------------------------------------------------


@pytest.mark.parametrize(
    ("obstacle", "field"),
    [
        (_circle([True, 3]), "obstacles[0].center[0]"),
        (_circle(["1", "3"]), "obstacles[0].center[0]"),
        (_circle([1, None]), "obstacles[0].center[1]"),
        (_circle([1, 3], "1"), "obstacles[0].radius"),
        (_circle([1, 3], False), "obstacles[0].radius"),
        ({"type": "segment", "a": [0, 0], "b": [1, 0], "radius": [0.1]},
         "obstacles[0].radius"),
        ({"type": "polygon", "vertices": [[0, 0], [1, 0], ["0", 1]]},
         "obstacles[0] (polygon).vertices[2][0]"),
    ],
)  # fmt: skip
def test_numbers_must_be_json_numbers(tmp_path, obstacle, field):
    msg = _refused(tmp_path, {"obstacles": [obstacle]}, field)
    assert "must be a number (a JSON number, not a string or a boolean)" in msg


def test_other_fields_refuse_strings_and_booleans(tmp_path):
    starts = {"starts": [[-5, 0], [5, 0]], "goals": [[5, 0], [-5, 0]]}
    _refused(tmp_path, {**starts, "bounds": [-9, -9, "9", 9]}, "bounds[2]")
    _refused(tmp_path, {**starts, "bounds": [-9, -9, 9, 9, 9]}, "bounds must be")
    _refused(tmp_path, {"starts": [[-5, False], [5, 0]], "goals": [[1, 1], [2, 2]]},
             "starts[0][1]")  # fmt: skip
    _refused(tmp_path, {"starts": "ab", "goals": "cd"}, "starts must be")
    _refused(tmp_path, {"comment": 3}, "'comment' must be a string")
    _refused(tmp_path, {"obstacles": [_circle([0, 0])], 1: 2}, "unknown key")
    doc = {**starts, "bounds": [-4, -9, 9, 9]}
    _refused(tmp_path, doc, "starts[0] (-5, 0) lies outside 'bounds'")
    # numpy numbers from Python are numbers; numpy booleans are not.
    m = parse_map({"obstacles": [_circle(np.array([1.0, 2.0]), np.float32(0.5))]})
    assert m.obstacles == (Circle((1.0, 2.0), 0.5),)
    with pytest.raises(MapError, match=r"center\[0\]"):
        parse_map({"obstacles": [_circle([np.bool_(True), 2.0])]})


# --- an env that raised is usable; nothing half-built -----------------------------


def test_a_refused_map_leaves_nothing_behind(tmp_path):
    path = tmp_path / "m.json"
    path.write_text(json.dumps({"obstacles": [_circle(["1", 3])]}))
    with pytest.raises(ValueError, match=r"center\[0\]"):
        _cfg(map=str(path))
    # Fixed in place: read afresh (a refused file is not cached).
    path.write_text(json.dumps({"obstacles": [_circle([0, 3])]}))
    env = segswarm.parallel_env(n_groups=2, robots_per_group=5, map=str(path))
    env.reset(seed=0)
    far = np.full((10, 2), 2 * MAX_COORDINATE)
    with pytest.raises(ValueError, match="options"):
        env.reset(seed=1, options={"positions": far})
    env.reset(seed=0)
    env.step(dict.fromkeys(env.agents, 0))
    assert env.step_count == 1
    env.close()
