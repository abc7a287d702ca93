"""The map file format: JSON map documents read into a :class:`Map` and back.

A map file (format in ``docs/maps.md``) is a JSON object::

    {
      "obstacles": [
        {"type": "circle", "center": [0.0, 1.0], "radius": 0.5},
        {"type": "segment", "a": [-2.0, 3.0], "b": [2.0, 3.0], "radius": 0.05},
        {"type": "polygon", "vertices": [[1, -1], [2, -1], [2, 0], [1, 0]]}
      ],
      "starts": [[-5.0, 0.0], [5.0, 0.0]],
      "goals": [[5.0, 0.0], [-5.0, 0.0]],
      "bounds": [-8.0, -6.0, 8.0, 6.0],
      "comment": "free text"
    }

:func:`parse_map` checks the document's shape and values alone, whatever it
holds: every key known, every number a finite JSON number (not a bool, not a
string) within the world's range, :data:`segswarm.sim.world.MAX_COORDINATE`
(the bound ``reset`` options obey; radii too), radii positive (a segment's
may be 0), segments of distinct ends, polygons convex, ``starts`` and
``goals`` given together, of one length, inside ``bounds`` when both are
given. What depends on the config (the number of groups, spawn discs clear of
obstacles and of each other, goals reachable) is checked by
:func:`segswarm.sim.maps.check_map`. Every error is a :class:`MapError` naming
the file and the field, such as
``map file 'x.json': obstacles[2].center[0] must be within [-1e+06, 1e+06]``.
"""

from __future__ import annotations

import json
import os
from typing import Any

from segswarm.sim.map_values import MapError, items, number, point, radius, shown
from segswarm.sim.obstacles import Circle, Map, Obstacle, Segment, polygon
from segswarm.sim.world import MAX_COORDINATE

MAP_KEYS = ("obstacles", "starts", "goals", "bounds", "comment")
"""The keys of a map document."""

_FIELDS = {
    "circle": ("center", "radius"),
    "segment": ("a", "b", "radius"),
    "polygon": ("vertices",),
}
_OPTIONAL = {"segment": ("radius",)}


def _keys(where: str, doc: dict[Any, Any], valid: tuple[str, ...]) -> None:
    unknown = sorted((k for k in doc if k not in valid), key=str)
    if unknown:
        raise MapError(
            f"{where}: unknown key(s) {shown(unknown)} (valid: {', '.join(valid)})"
        )


def _obstacle(where: str, ob: Any) -> Obstacle:
    if not isinstance(ob, dict) or "type" not in ob:
        raise MapError(f"{where} must be an object with a 'type'")
    kind = ob["type"]
    if not isinstance(kind, str) or kind not in _FIELDS:
        raise MapError(
            f"{where}.type must be 'circle', 'segment' or 'polygon': got {shown(kind)}"
        )
    fields = _FIELDS[kind]
    _keys(f"{where} ({kind})", ob, ("type", *fields))
    missing = [f for f in fields if f not in ob and f not in _OPTIONAL.get(kind, ())]
    if missing:
        raise MapError(f"{where} ({kind}) takes {list(fields)}: missing {missing}")
    lim = MAX_COORDINATE
    if kind == "circle":
        return Circle(
            point(f"{where}.center", ob["center"], lim),
            radius(f"{where}.radius", ob["radius"], zero=False, limit=lim),
        )
    if kind == "segment":
        a = point(f"{where}.a", ob["a"], lim)
        b = point(f"{where}.b", ob["b"], lim)
        if a == b:
            raise MapError(f"{where}: a segment needs distinct ends a and b")
        r = radius(f"{where}.radius", ob.get("radius", 0.0), zero=True, limit=lim)
        return Segment(a, b, r)
    return polygon(ob["vertices"], f"{where} (polygon)", limit=lim)


def _points(where: str, value: Any) -> tuple[tuple[float, float], ...]:
    given = items(value)
    if not given:
        raise MapError(f"{where} must be a non-empty list of points [x, y]")
    return tuple(point(f"{where}[{i}]", p, MAX_COORDINATE) for i, p in enumerate(given))


def _bounds(where: str, value: Any) -> tuple[float, float, float, float]:
    given = items(value)
    if given is None or len(given) != 4:
        raise MapError(f"{where} must be [xmin, ymin, xmax, ymax]: got {shown(value)}")
    x0, y0, x1, y1 = (
        number(f"{where}[{j}]", v, MAX_COORDINATE) for j, v in enumerate(given)
    )
    if not (x0 < x1 and y0 < y1):
        raise MapError(
            f"{where} must be [xmin, ymin, xmax, ymax] with min < max: got "
            f"[{x0:g}, {y0:g}, {x1:g}, {y1:g}]"
        )
    return x0, y0, x1, y1


def parse_map(data: Any, name: str = "map") -> Map:
    """A :class:`Map` from a decoded map document, its shape and values checked.

    Raises:
        MapError: naming ``name`` and the field at fault (module doc).
    """
    if not isinstance(data, dict):
        raise MapError(f"{name}: a map is a JSON object with an 'obstacles' list")
    _keys(name, data, MAP_KEYS)
    if "comment" in data and not isinstance(data["comment"], str):
        raise MapError(f"{name}: 'comment' must be a string")
    raw = data.get("obstacles", [])
    if not isinstance(raw, list):
        raise MapError(f"{name}: 'obstacles' must be a list")
    obstacles = tuple(
        _obstacle(f"{name}: obstacles[{i}]", ob) for i, ob in enumerate(raw)
    )
    if ("starts" in data) != ("goals" in data):
        raise MapError(f"{name}: give 'starts' and 'goals' together (or neither)")
    starts = goals = None
    if "starts" in data:
        starts = _points(f"{name}: starts", data["starts"])
        goals = _points(f"{name}: goals", data["goals"])
        if len(starts) != len(goals):
            raise MapError(
                f"{name}: 'starts' and 'goals' must have the same length: got "
                f"{len(starts)} and {len(goals)}"
            )
    bounds = _bounds(f"{name}: bounds", data["bounds"]) if "bounds" in data else None
    if bounds is not None and starts is not None and goals is not None:
        x0, y0, x1, y1 = bounds
        for key, pts in (("starts", starts), ("goals", goals)):
            for i, (x, y) in enumerate(pts):
                if not (x0 <= x <= x1 and y0 <= y <= y1):
                    raise MapError(
                        f"{name}: {key}[{i}] ({x:g}, {y:g}) lies outside 'bounds' "
                        f"[{x0:g}, {y0:g}, {x1:g}, {y1:g}] (the area routes are "
                        "planned in)"
                    )
    return Map(name, obstacles, starts, goals, bounds)


def load_map_file(path: str | os.PathLike[str]) -> Map:
    """Read and parse a JSON map file (:func:`parse_map`; see ``check_map``).

    Raises:
        MapError: the file cannot be read, is not UTF-8 JSON (or nests its
            arrays and objects too deeply to read), or is not a valid map.
    """
    name = os.fspath(path)
    try:
        with open(name, encoding="utf-8") as fh:
            data = json.load(fh)
    except OSError as exc:
        raise MapError(f"map file {name!r} cannot be read: {exc.strerror}") from None
    except RecursionError:
        raise MapError(
            f"map file {name!r} nests its arrays and objects too deeply to read"
        ) from None
    except UnicodeDecodeError as exc:
        raise MapError(f"map file {name!r} is not UTF-8 text: {exc.reason}") from None
    except json.JSONDecodeError as exc:
        raise MapError(f"map file {name!r} is not valid JSON: {exc}") from None
    except ValueError:  # an int literal past Python's int-from-str digit limit
        raise MapError(
            f"map file {name!r} holds a number of thousands of digits: numbers must "
            f"lie within [-{MAX_COORDINATE:g}, {MAX_COORDINATE:g}]"
        ) from None
    return parse_map(data, f"map file {name!r}")


def map_to_json(m: Map) -> dict[str, Any]:
    """The map document of ``m`` (what :func:`parse_map` reads back)."""
    obs: list[dict[str, Any]] = []
    for ob in m.obstacles:
        if isinstance(ob, Circle):
            obs.append(
                {"type": "circle", "center": list(ob.center), "radius": ob.radius}
            )
        elif isinstance(ob, Segment):
            obs.append(
                {
                    "type": "segment",
                    "a": list(ob.a),
                    "b": list(ob.b),
                    "radius": ob.radius,
                }
            )
        else:
            obs.append({"type": "polygon", "vertices": [list(v) for v in ob.vertices]})
    out: dict[str, Any] = {"obstacles": obs}
    if m.starts is not None and m.goals is not None:
        out["starts"] = [list(p) for p in m.starts]
        out["goals"] = [list(p) for p in m.goals]
    if m.bounds is not None:
        out["bounds"] = list(m.bounds)
    return out
