"""Fuzzing map files: whatever a file holds, it is a map or a MapError.

Random JSON trees, documents near a valid map with wrong types in every field,
and numbers of every magnitude (huge ints, 1e300, subnormals, NaN, inf) go to
the map file reader (:func:`load_map_file`, :func:`parse_map`) and the config
checks (:func:`check_map`). Nothing but :class:`MapError` may escape (no
TypeError, OverflowError, RecursionError, numpy error), its message naming the
file; a map that is accepted holds finite numbers within the world's range and
reads back from its own document.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from typing import Any

from hypothesis import event, given, settings
from hypothesis import strategies as st

from segswarm.config import SegregationConfig
from segswarm.sim.map_file import MAP_KEYS, load_map_file, map_to_json, parse_map
from segswarm.sim.map_values import MapError
from segswarm.sim.maps import check_map
from segswarm.sim.world import MAX_COORDINATE
from tests.fuzz_values import EXAMPLES, FUZZ, pick

# Each accepted example plans a route grid: fewer of those.
FUZZ_CHECKED = settings(FUZZ, max_examples=max(1, EXAMPLES // 5))

NAME = "map file 'fuzz.json'"
FIELDS = ("type", "center", "radius", "a", "b", "vertices")

json_scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5),
)
json_trees = st.recursive(
    json_scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(
            st.one_of(st.sampled_from(MAP_KEYS + FIELDS), st.text(max_size=4)),
            inner,
            max_size=4,
        ),
    ),
    max_leaves=16,
)

# Magnitudes at and past every edge: the world's range, a float's range
# (ints of hundreds of digits), subnormals, signed zeros, NaN and inf.
edges = st.sampled_from(
    [
        MAX_COORDINATE,
        -MAX_COORDINATE,
        MAX_COORDINATE * (1 + 1e-15),
        1e7,
        1e16,
        1e200,
        -1e300,
        10**400,
        -(10**400),
        5e-324,
        1e-300,
        0.0,
        -0.0,
        math.nan,
        math.inf,
        -math.inf,
    ]
)
wrong = st.one_of(
    st.booleans(),
    st.none(),
    st.sampled_from(["1", "", "nan", "0x10"]),
    st.lists(st.integers(-3, 3), max_size=3),
    st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
)
small = st.one_of(st.floats(-20, 20), st.integers(-20, 20))
numbers = pick(small, small, small, edges, wrong)
radii = pick(st.floats(0.01, 3), st.floats(0.01, 3), st.floats(0.01, 3), edges, wrong)
valid_points = st.lists(small, min_size=2, max_size=2)
points = pick(
    valid_points,
    valid_points,
    valid_points,
    st.lists(numbers, min_size=2, max_size=2),
    st.lists(numbers, max_size=3),
    wrong,
    json_trees,
)


def _ngon(k: int, r: float, x: float, y: float, turn: float) -> list[list[float]]:
    step = 2 * math.pi / k
    return [
        [x + r * math.cos(turn + i * step), y + r * math.sin(turn + i * step)]
        for i in range(k)
    ]


convex = st.builds(
    _ngon,
    st.integers(3, 12),
    st.floats(0.05, 5),
    st.floats(-20, 20),
    st.floats(-20, 20),
    st.floats(0, 7),
)
vertices = pick(
    convex,
    convex,
    convex.map(lambda v: v[::-1]),  # clockwise
    st.lists(points, min_size=3, max_size=6),
    st.lists(st.lists(st.floats(-20, 20), min_size=2, max_size=2), max_size=6),
    wrong,
    json_trees,
)
kinds = pick(
    st.sampled_from(["circle", "segment", "polygon"]),
    st.sampled_from(["circle", "segment", "polygon"]),
    st.sampled_from(["circle", "segment", "polygon"]),
    st.sampled_from(["Circle", "box", ""]),
    wrong,
)


@st.composite
def obstacles(draw: st.DrawFn) -> Any:
    """An obstacle, now and then with a wrong value, a missing or an unknown key."""
    ob = {
        "type": draw(kinds),
        "center": draw(points),
        "radius": draw(radii),
        "a": draw(points),
        "b": draw(points),
        "vertices": draw(vertices),
    }
    keep = {
        "circle": ("type", "center", "radius"),
        "segment": ("type", "a", "b", "radius"),
        "polygon": ("type", "vertices"),
    }.get(ob["type"] if isinstance(ob["type"], str) else "", tuple(ob))
    out = {k: ob[k] for k in keep if draw(st.integers(0, 9)) > 0}
    if draw(st.integers(0, 9)) == 0:
        out[draw(st.sampled_from((*FIELDS, "centre", "r")))] = draw(json_trees)
    return out


def point_lists(size: int) -> st.SearchStrategy[Any]:
    return pick(
        st.lists(valid_points, min_size=size, max_size=size),
        st.lists(valid_points, min_size=size, max_size=size),
        st.lists(points, min_size=size - 1, max_size=size + 1),
        wrong,
    )


@st.composite
def documents(draw: st.DrawFn) -> Any:
    """A map document near a valid one, its every field now and then wrong."""
    doc: dict[str, Any] = {}
    if draw(st.booleans()):
        doc["obstacles"] = draw(pick(st.lists(obstacles(), max_size=4), wrong))
    if draw(st.booleans()):
        doc["starts"] = draw(point_lists(2))
        doc["goals"] = draw(point_lists(2))
    if draw(st.integers(0, 3)) == 0:
        doc["bounds"] = draw(pick(st.lists(numbers, min_size=4, max_size=4), wrong))
    if draw(st.integers(0, 4)) == 0:
        doc[draw(st.sampled_from((*MAP_KEYS, "walls")))] = draw(json_trees)
    return doc


def _numbers(value: Any) -> list[float]:
    """Every number in a decoded document."""
    if isinstance(value, dict):
        return [x for v in value.values() for x in _numbers(v)]
    if isinstance(value, list):
        return [x for v in value for x in _numbers(v)]
    return [value] if isinstance(value, float) else []


def parsed_or_map_error(doc: Any) -> Any:
    """parse_map: a map within the world's range, or a MapError naming the file."""
    try:
        m = parse_map(doc, NAME)
    except MapError as exc:
        assert str(exc).startswith(NAME), str(exc)
        event("refused")
        return None
    event("parsed")
    back = map_to_json(m)
    assert all(math.isfinite(x) and abs(x) <= MAX_COORDINATE for x in _numbers(back)), (
        back
    )
    assert parse_map(json.loads(json.dumps(back)), NAME) == m
    return m


@FUZZ
@given(doc=json_trees)
def test_any_json_tree_is_a_map_or_a_map_error(doc):
    parsed_or_map_error(doc)


@FUZZ
@given(doc=documents())
def test_near_valid_documents_are_a_map_or_a_map_error(doc):
    parsed_or_map_error(doc)


@FUZZ
@given(
    text=st.one_of(
        documents().map(json.dumps),
        json_trees.map(json.dumps),
        st.integers(1, 3000).map(lambda n: "[" * n + "]" * n),
        st.integers(1, 3000).map(lambda n: '{"obstacles": ' + "[" * n),
        st.integers(300, 6000).map(lambda n: '{"obstacles": [' + "9" * n + "]}"),
        st.text(max_size=20),
    ),
    binary=st.booleans(),
)
def test_any_file_is_a_map_or_a_map_error(text, binary):
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "fuzz.json")
        with open(path, "wb") as fh:
            fh.write(text.encode("utf-8") + (b"\xff" if binary else b""))
        try:
            load_map_file(path)
        except MapError as exc:
            assert str(exc).startswith(f"map file {path!r}"), str(exc)
            event("refused")
            return
        event("read")


_CFG = SegregationConfig(n_groups=2, robots_per_group=3, n_learners=0)


@FUZZ_CHECKED
@given(doc=documents())
def test_maps_that_parse_are_checked_or_refused_by_a_map_error(doc):
    m = parsed_or_map_error(doc)
    if m is None:
        return
    try:
        check_map(m, _CFG)
    except MapError as exc:
        assert str(exc).startswith(NAME), str(exc)
        event("unusable")
        return
    event("usable")
