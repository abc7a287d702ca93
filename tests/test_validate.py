"""The shared field checks (segswarm._validate)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from segswarm._validate import (
    check_choice,
    check_float,
    check_int,
    check_seed,
    check_type,
    reject_unknown,
)


def test_check_int_bounds_and_types():
    assert check_int("n", 3, 1, 5) == 3 and check_int("n", 1, 1, 5) == 1
    assert check_int("n", 10**9, 1) == 10**9
    with pytest.raises(ValueError, match=r"n must be \[1, 5\]: got 6"):
        check_int("n", 6, 1, 5)
    with pytest.raises(ValueError, match="n must be >= 1: got 0"):
        check_int("n", 0, 1)
    with pytest.raises(TypeError, match="n must be an int: got bool True"):
        check_int("n", True, 0, 5)
    with pytest.raises(TypeError, match=r"got float 2\.0"):
        check_int("n", 2.0, 0, 5)


@pytest.mark.parametrize(
    ("value", "low_open", "high_open", "ok"),
    [
        (0.0, True, False, False),
        (0.0, False, False, True),
        (1.0, True, False, True),
        (1.0, True, True, False),
        (0.5, True, True, True),
        (float("nan"), False, False, False),
        (float("inf"), False, False, False),
    ],
)
def test_check_float_interval_ends(value, low_open, high_open, ok):
    args = ("x", value, 0.0, 1.0)
    kw = {"low_open": low_open, "high_open": high_open}
    if ok:
        assert check_float(*args, **kw) == value
    else:
        with pytest.raises(ValueError, match="x must be in"):
            check_float(*args, **kw)


def test_check_float_messages_and_types():
    with pytest.raises(ValueError, match=r"x must be in \(0, 1\]: got 2"):
        check_float("x", 2, 0.0, 1.0)
    with pytest.raises(
        ValueError, match=r"x must be in \[-inf, 1\]|x must be in \(-inf, 1\]"
    ):
        check_float("x", 5.0, None, 1.0)
    assert isinstance(check_float("x", 1, 0.0, 2.0), float)
    with pytest.raises(TypeError, match="a real number"):
        check_float("x", "1.0", 0.0, 2.0)
    with pytest.raises(TypeError, match="bool"):
        check_float("x", False, None, None)


def test_check_choice():
    assert check_choice("mode", "a", ("a", "b")) == "a"
    with pytest.raises(ValueError, match=r"mode must be one of \('a', 'b'\): got 'c'"):
        check_choice("mode", "c", ("a", "b"))
    with pytest.raises(TypeError, match="mode must be a str"):
        check_choice("mode", 1, ("a", "b"))


def test_check_type_allows_bool_only_when_asked():
    check_type("flag", True, (bool,), "a bool")
    with pytest.raises(TypeError, match="got bool"):
        check_type("n", True, (int,), "an int")


def test_check_seed():
    assert check_seed(None) is None and check_seed(0) == 0
    assert check_seed(np.int64(7)) == 7 and type(check_seed(np.int64(7))) is int
    for bad in (-1, True, 1.5, "3"):
        with pytest.raises(ValueError, match="seed must be a non-negative int"):
            check_seed(bad)


@dataclass(frozen=True)
class Cfg:
    n_groups: int = 1
    robot_radius: float = 0.1


def test_reject_unknown_names_the_nearest_field():
    reject_unknown(Cfg, {"n_groups": 2})
    with pytest.raises(
        TypeError, match="unknown Cfg field 'n_grops'; did you mean 'n_groups'"
    ):
        reject_unknown(Cfg, {"n_grops": 2})
    with pytest.raises(
        TypeError, match=r"unknown Cfg field 'zzz' \(valid: n_groups, robot_radius\)"
    ):
        reject_unknown(Cfg, {"zzz": 2})
