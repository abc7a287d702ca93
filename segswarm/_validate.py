"""Field validation shared by the task config and the policies' configs.

Each check raises :class:`TypeError` for a wrong type (a bool is never an int)
and :class:`ValueError`, naming the field and its valid range, for a bad value;
:func:`reject_unknown` names the nearest valid key of a misspelt one. numpy
integer and floating scalars pass where a Python int or float does (never
``np.bool_``), and the checks return plain Python values, which is what the
configs store.

>>> check_int("n_groups", 3, 1, 64)
3
>>> check_float("speed", np.float32(0.5), 0.0, 1e3)
0.5
>>> check_float("speed", 0.0, 0.0, 1e3)
Traceback (most recent call last):
...
ValueError: speed must be in (0, 1000]: got 0.0
"""

from __future__ import annotations

import difflib
import math
import os
from collections.abc import Mapping
from dataclasses import fields
from typing import Any

import numpy as np


def shown(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters, for error messages."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_type(name: str, value: Any, kinds: tuple[type, ...], label: str) -> None:
    """Raise a TypeError unless ``value`` is one of ``kinds`` (``label`` names them).

    ``int`` in ``kinds`` also admits numpy integers, ``float`` numpy floating
    scalars; a bool (Python or numpy) passes only if ``bool`` is in ``kinds``.
    """
    # bool is an int subclass: `n_groups=True` is a mistake, not 1.
    if isinstance(value, (bool, np.bool_)) and bool not in kinds:
        raise TypeError(f"{name} must be {label}: got bool {shown(value)}")
    extra: tuple[type, ...] = ()
    if int in kinds:
        extra += (np.integer,)
    if float in kinds:
        extra += (np.floating,)
    if not isinstance(value, kinds + extra):
        raise TypeError(
            f"{name} must be {label}: got {type(value).__name__} {shown(value)}"
        )


def check_int(name: str, value: Any, low: int, high: int | None = None) -> int:
    """Validate an integer field in [low, high] and return it."""
    check_type(name, value, (int,), "an int")
    if value < low or (high is not None and value > high):
        rng = f"[{low}, {high}]" if high is not None else f">= {low}"
        raise ValueError(f"{name} must be {rng}: got {shown(int(value))}")
    return int(value)


def check_float(
    name: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = True,
    high_open: bool = False,
    low_name: str = "",
    high_name: str = "",
) -> float:
    """Validate a finite real field in the given interval and return it as float.

    ``low_name`` / ``high_name`` name a bound that comes from another field
    (``"2*robot_radius"``), so that the message names that field too.
    """
    check_type(name, value, (int, float), "a real number")
    try:
        v = float(value)
    except OverflowError:  # an int beyond float's range: out of any interval
        v = math.inf
    lo_bad = low is not None and (v <= low if low_open else v < low)
    hi_bad = high is not None and (v >= high if high_open else v > high)
    if not math.isfinite(v) or lo_bad or hi_bad:
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        lo = f"{low_name}={lo}" if low_name else lo
        hi = f"{high_name}={hi}" if high_name else hi
        lb = "(" if low_open or low is None else "["
        hb = ")" if high_open or high is None else "]"
        raise ValueError(f"{name} must be in {lb}{lo}, {hi}{hb}: got {shown(value)}")
    return v


def check_choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    """Validate a string field against its allowed values."""
    check_type(name, value, (str,), "a str")
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}: got {shown(value)}")
    return str(value)


def check_map_name(name: str, value: Any, builtin: tuple[str, ...]) -> str:
    """Validate a map field: a built-in map name or the path of a ``.json`` file.

    Only the name is checked here; the map itself (its obstacles, and whether
    the config's groups fit it) is checked where it is built.
    """
    check_type(name, value, (str,), "a built-in map name or a path to a .json file")
    if value in builtin:
        return str(value)
    if not value.endswith(".json"):
        near = difflib.get_close_matches(value, builtin, n=1)
        hint = f"; did you mean {near[0]!r}?" if near else ""
        raise ValueError(
            f"{name} must be one of {builtin} or a path to a .json map file: got "
            f"{shown(value)}{hint}"
        )
    if not os.path.isfile(value):
        raise ValueError(f"{name}: no map file at {shown(value)}")
    return str(value)


def check_seed(seed: Any, name: str = "seed") -> int | None:
    """Validate a ``reset`` seed: a non-negative int (numpy ints too) or None.

    Always a ValueError, a wrong type included: callers have long matched it.
    """
    if seed is None:
        return None
    if (
        isinstance(seed, (bool, np.bool_))
        or not isinstance(seed, (int, np.integer))
        or seed < 0
    ):
        raise ValueError(
            f"{name} must be a non-negative int or None: got {shown(seed)}"
        )
    return int(seed)


def reject_unknown(cls: type, kwargs: Mapping[str, Any]) -> None:
    """Raise a TypeError naming the nearest valid key for any unknown key."""
    names = [f.name for f in fields(cls) if f.init]
    for key in kwargs:
        if key not in names:
            near = difflib.get_close_matches(key, names, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise TypeError(
                f"unknown {cls.__name__} field {key!r}{hint} "
                f"(valid: {', '.join(names)})"
            )


__all__ = [
    "check_choice",
    "check_float",
    "check_int",
    "check_map_name",
    "check_seed",
    "check_type",
    "reject_unknown",
    "shown",
]
