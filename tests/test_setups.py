"""The setup notation: ``10r×3g`` = 10 robots per group x 3 groups."""

from __future__ import annotations

import warnings

import pytest

from segswarm.setups import (
    GROUPS_ROBOTS,
    SetupNotationWarning,
    format_setup,
    parse_setup,
    parse_setup_key,
    setup_key,
)
from segswarm.tasks import get_task
from segswarm.tasks import parse_setup as task_parse_setup


@pytest.mark.parametrize(
    "text", ["10r×3g", "10rx3g", "10R X 3G", "3g×10r", "3gx10r", "10r*3g", "10r 3g"]
)
def test_tagged_spellings_name_the_same_setup_without_warning(text: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert parse_setup(text) == (10, 3)
        assert parse_setup(text, legacy_order=GROUPS_ROBOTS) == (10, 3)


def test_display_and_key_round_trip() -> None:
    assert format_setup(10, 3) == "10r×3g"
    assert setup_key(10, 3) == "10x3"
    for r, g in [(5, 1), (10, 8), (125, 2)]:
        assert parse_setup(format_setup(r, g)) == (r, g)
        assert parse_setup_key(setup_key(r, g)) == (r, g)
        assert parse_setup_key(format_setup(r, g)) == (r, g)


def test_untagged_input_warns_and_reads_in_the_legacy_order() -> None:
    # Experiments wrote robots x groups; bench --sizes wrote groups x robots.
    with pytest.warns(SetupNotationWarning, match=r"read as 5r×2g"):
        assert parse_setup("5x2") == (5, 2)
    with pytest.warns(SetupNotationWarning, match=r"read as 10r×8g"):
        assert parse_setup("8x10", legacy_order=GROUPS_ROBOTS) == (10, 8)


def test_stored_keys_parse_silently() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert parse_setup_key("5x2") == (5, 2)
        assert task_parse_setup("10x3") == (10, 3)


@pytest.mark.parametrize("text", ["5x", "r5g2", "10r×3r", "0r×2g", "5x2x1", ""])
def test_malformed_setups_are_refused_with_the_notation(text: str) -> None:
    with pytest.raises(ValueError, match=r"r×|names|at least|ROBOTSr"):
        parse_setup(text, legacy_order=None)


def test_untagged_refused_where_no_legacy_order() -> None:
    with pytest.raises(ValueError, match=r"ROBOTSr×GROUPSg"):
        parse_setup("5x2", legacy_order=None)


def test_task_scores_found_by_display_name() -> None:
    task = get_task(next(iter(__import__("segswarm").TASKS)))
    key = task.setups[0]
    r, g = parse_setup_key(key)
    assert task.env_fields(setup=format_setup(r, g)) == task.env_fields(setup=key)
    assert str(task.normalised(format_setup(r, g), 0.5)) == str(
        task.normalised(key, 0.5)
    )
