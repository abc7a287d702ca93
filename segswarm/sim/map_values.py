"""Checked map values: numbers, points, radii and convex polygons.

The pieces a map is made of, read from untrusted input (a decoded JSON
document, or Python values) into floats. Every check raises :class:`MapError`
naming the field at fault (``where``: ``"map file 'x.json': obstacles[2].center"``
and the like), with the value cut short: a value is never converted before it
is known to be a number, so nothing escapes as a ``TypeError``,
``OverflowError`` or ``RecursionError``. The rules, alike for every field:

* a number is a real number: an int or a float (numpy's too), never a bool or
  a string (JSON ``true`` and ``"1"`` are refused), finite and of absolute
  value at most ``limit`` (the map file reader passes the world's range,
  :data:`segswarm.sim.world.MAX_COORDINATE`; ints too large for a float are
  refused, not overflowed);
* a point is a list (or tuple, or 1-d array) of exactly two numbers;
* a polygon is convex (:func:`convex_ccw`, linear in its vertices).
"""

from __future__ import annotations

import math
import reprlib
from typing import Any

import numpy as np


class MapError(ValueError):
    """A map that is malformed, or unusable with the config."""


class _Short(reprlib.Repr):
    """reprlib, with ints of more than 64 bits told by their size.

    ``repr`` of an int of more than 4300 digits raises ValueError (Python's
    limit on int-to-str conversion), and one of hundreds says nothing readable.
    """

    def repr_int(self, x: int, level: int) -> str:
        if x.bit_length() > 64:
            digits = int(x.bit_length() * math.log10(2)) + 1
            return f"<an int of about {digits} digits>"
        return super().repr_int(x, level)


_SHORT = _Short()
_SHORT.maxlevel = 3
_SHORT.maxlist = _SHORT.maxtuple = _SHORT.maxdict = 4
_SHORT.maxstring = _SHORT.maxother = 40


def shown(value: Any) -> str:
    """A short repr of ``value`` for messages (bounded in depth and length)."""
    return _SHORT.repr(value)


def items(value: Any) -> list[Any] | None:
    """``value``'s items if it is a list, a tuple or a 1-d or deeper array."""
    if isinstance(value, (list, tuple)):
        return list(value)
    if isinstance(value, np.ndarray) and value.ndim >= 1:
        return list(value)
    return None


def number(
    where: str, value: Any, limit: float = math.inf, *, low: float | None = None
) -> float:
    """``value`` as a float: a real number, finite, ``|value| <= limit`` (module doc).

    ``low``: the range's low end as messages give it (default ``-limit``; a
    radius gives 0, its sign checked after).

    Raises:
        MapError: naming ``where``.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise MapError(
            f"{where} must be a number (a JSON number, not a string or a "
            f"boolean): got {shown(value)}"
        )
    try:
        x = float(value)
    except OverflowError:  # an int beyond the float range: as far out as inf
        x = math.inf
    if not math.isfinite(x) or abs(x) > limit:
        lo = -limit if low is None else low
        span = "finite" if math.isinf(limit) else f"within [{lo:g}, {limit:g}]"
        raise MapError(f"{where} must be {span}: got {shown(value)}")
    return x


def point(where: str, value: Any, limit: float = math.inf) -> tuple[float, float]:
    """``value`` as a point (x, y): two numbers (:func:`number`), m.

    Raises:
        MapError: naming ``where`` (or the coordinate, ``where[0]``/``where[1]``).
    """
    xy = items(value)
    if xy is None or len(xy) != 2:
        raise MapError(f"{where} must be a point [x, y]: got {shown(value)}")
    return number(f"{where}[0]", xy[0], limit), number(f"{where}[1]", xy[1], limit)


def radius(where: str, value: Any, *, zero: bool, limit: float = math.inf) -> float:
    """``value`` as a radius: a number (:func:`number`), > 0 (or >= 0 if ``zero``).

    Raises:
        MapError: naming ``where``.
    """
    r = number(where, value, limit, low=0.0)
    if r < 0 or (r == 0 and not zero):
        raise MapError(f"{where} must be {'>= 0' if zero else '> 0'}: got {r:g}")
    return r


def convex_ccw(pts: np.ndarray, where: str) -> np.ndarray:
    """The vertices (k, 2) of a convex polygon, counter-clockwise; checked in O(k).

    A closed polygon is convex (and simple) exactly when every corner turns the
    same way, strictly, and the edges turn once round in all: the turning
    angles sum to 2 pi (a star's corners all turn one way too, but its edges
    wind round twice or more). Vertex numbers in messages are ``pts``' own.

    Raises:
        MapError: coinciding neighbouring vertices, a reflex or straight
            corner, self-intersection or zero area.
    """
    k = pts.shape[0]
    edge = np.roll(pts, -1, axis=0) - pts  # edge i runs from vertex i to i + 1
    same = np.flatnonzero(np.all(edge == 0.0, axis=1))
    if same.size:
        i = int(same[0])
        raise MapError(f"{where}: vertices {i} and {(i + 1) % k} coincide")
    prev = np.roll(edge, 1, axis=0)  # the edge into vertex i
    with np.errstate(over="ignore", invalid="ignore"):
        turn = prev[:, 0] * edge[:, 1] - prev[:, 1] * edge[:, 0]
        dot = prev[:, 0] * edge[:, 0] + prev[:, 1] * edge[:, 1]
        # The area about vertex 0 keeps its digits far from the origin.
        x, y = (pts - pts[0]).T
        area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    if not (np.all(np.isfinite(turn)) and np.all(np.isfinite(dot))):
        raise MapError(f"{where}: coordinates too large to check the polygon's shape")
    ccw = area > 0 if area != 0 else float(np.sum(np.sign(turn))) > 0
    bad = np.flatnonzero(turn <= 0 if ccw else turn >= 0)
    if bad.size:
        raise MapError(
            f"{where}: the polygon is not convex: vertex {int(bad[0])} is a reflex "
            "or straight corner, or edges cross (self-intersecting); list a convex "
            "polygon's vertices in order round it, or split it into convex parts"
        )
    winds = abs(float(np.sum(np.arctan2(turn, dot)))) / (2 * math.pi)
    if winds > 1.5:
        raise MapError(
            f"{where}: the polygon is self-intersecting (its edges wind round "
            f"{round(winds)} times, as a star's do)"
        )
    if abs(area) < 1e-12:
        raise MapError(f"{where}: the polygon has zero area")
    return pts if ccw else pts[::-1]
