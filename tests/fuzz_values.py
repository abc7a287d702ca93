"""Shared pieces of the fuzz tests: values of every type, and the one property.

Each fuzz test feeds these to one entry point (config, reset, step, the vector
env, the command line) and asserts :func:`succeeds_or_names`: the call works,
or it raises ValueError/TypeError whose message names what was wrong.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
from hypothesis import HealthCheck, event, settings
from hypothesis import strategies as st

# Fast enough for the whole fuzz suite to stay well under a minute on 2 cores;
# SEGSWARM_FUZZ_EXAMPLES=5000 fuzzes for longer.
EXAMPLES = int(os.environ.get("SEGSWARM_FUZZ_EXAMPLES", "150"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
# For properties that step several worlds per example.
FUZZ_SLOW = settings(FUZZ, max_examples=max(1, EXAMPLES // 2))

numpy_scalars = st.one_of(
    st.integers(-(2**63), 2**63 - 1).map(np.int64),
    st.integers(-3, 100).map(np.int32),
    st.integers(0, 2**64 - 1).map(np.uint64),
    st.integers(0, 255).map(np.uint8),
    st.floats(allow_nan=True, allow_infinity=True).map(np.float64),
    st.floats(width=32, allow_nan=True, allow_infinity=True).map(np.float32),
    st.floats(-5, 5, width=16).map(np.float16),
    st.booleans().map(np.bool_),
)

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-3, 100),
    st.integers(-(2**80), 2**80),
    st.floats(-5, 5),
    st.floats(allow_nan=True, allow_infinity=True),
    st.complex_numbers(max_magnitude=5, allow_nan=False),
    st.text(max_size=4),
    st.binary(max_size=2),
    numpy_scalars,
)

# Anything a caller might pass: scalars, containers of them, arrays.
_anything = st.one_of(
    scalars,
    st.lists(scalars, max_size=3),
    st.tuples(scalars, scalars),
    st.lists(st.lists(st.integers(-2, 5), max_size=3), max_size=3),
    st.dictionaries(st.text(max_size=3), scalars, max_size=2),
    st.frozensets(st.integers(0, 3), max_size=2),
    st.builds(np.array, st.lists(st.integers(-2, 5), max_size=4)),
    st.builds(np.array, st.lists(st.floats(allow_nan=True), max_size=4)),
    st.builds(np.zeros, st.tuples(st.integers(0, 3), st.integers(0, 3))),
)


def pick(*choices: st.SearchStrategy[Any]) -> st.SearchStrategy[Any]:
    """One of ``choices``, each as likely (a repeated one is likelier).

    Unlike st.one_of, which flattens nested one_ofs into one list of
    branches (and drops repeats), so that one_of(valid, anything) would
    mostly draw from anything's dozens of branches.
    """
    return st.sampled_from(choices).flatmap(lambda strategy: strategy)


anything = pick(_anything)


def some(
    near: st.SearchStrategy[Any], valid: st.SearchStrategy[Any] | None = None
) -> st.SearchStrategy[Any]:
    """Valid values (if given), values near the valid ones, or anything at all.

    Roughly: half valid, a quarter near, a quarter anything (without ``valid``:
    three quarters near).
    """
    first = near if valid is None else valid
    return pick(first, first, near, anything)


def near_int_list(lo, hi, size):
    """Lists of ints close to a valid (size,) array in [lo, hi]."""
    ints = st.integers(lo - 1, hi + 1)
    return st.one_of(
        st.lists(ints, min_size=size - 1, max_size=size + 1),
        st.lists(ints, min_size=size, max_size=size).map(np.array),
        st.lists(ints, min_size=size, max_size=size).map(
            lambda v: np.array(v, dtype=float)
        ),
        st.lists(st.integers(0, hi), min_size=size, max_size=size).map(
            lambda v: np.array(v, dtype=np.uint8)
        ),
        st.lists(st.booleans(), min_size=size, max_size=size),
    )


def succeeds_or_names(
    call: Callable[[], Any], names: Iterable[str]
) -> tuple[bool, Any]:
    """Run ``call``: it works, or raises ValueError/TypeError naming a name.

    Returns:
        (True, its result), or (False, the exception).
    """
    try:
        out = call()
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        assert any(n in msg for n in names), f"{msg!r} names none of {list(names)}"
        event(f"raised {type(exc).__name__}")  # --hypothesis-show-statistics
        return False, exc
    event("worked")
    return True, out


def plain(value: Any) -> bool:
    """True if ``value`` holds only plain Python values (no numpy types)."""
    if isinstance(value, dict):
        return all(isinstance(k, str) and plain(v) for k, v in value.items())
    if isinstance(value, tuple):
        return all(plain(v) for v in value)
    return value is None or type(value) in (bool, int, float, str)
