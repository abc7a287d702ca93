"""Outcome columns, counts and rates of the results tables."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines.scoring.outcomes import (
    FAILURE_COLUMNS,
    OUTCOME_COLUMNS,
    outcome_counts,
    outcome_rates,
)
from segswarm.sim.outcomes import Outcome


def test_outcome_columns_follow_the_codes():
    assert OUTCOME_COLUMNS == (
        "success",
        "collision",
        "lost",
        "captured",
        "timeout",
        "obstacle",
    )
    assert OUTCOME_COLUMNS[1:] == FAILURE_COLUMNS
    assert [Outcome[c.upper()] for c in OUTCOME_COLUMNS] == list(Outcome)[1:]


@pytest.mark.parametrize("outcome", list(Outcome)[1:], ids=lambda o: o.label)
def test_one_episode_of_each_outcome_is_counted_in_its_column(outcome):
    counts = outcome_counts([outcome])
    assert counts == {c: int(c == outcome.label) for c in OUTCOME_COLUMNS}
    rates = outcome_rates([outcome, Outcome.SUCCESS])
    lost = outcome in (Outcome.LOST, Outcome.CAPTURED)
    assert rates["lost_rate"] == (0.5 if lost else 0.0)
    assert rates["captured_rate"] == (0.5 if outcome is Outcome.CAPTURED else 0.0)
    assert rates["collision_rate"] == (0.5 if outcome is Outcome.COLLISION else 0.0)
    assert rates["timeout_rate"] == (0.5 if outcome is Outcome.TIMEOUT else 0.0)
    assert rates["obstacle_rate"] == (0.5 if outcome is Outcome.OBSTACLE else 0.0)
    assert rates["success_rate"] == (1.0 if outcome is Outcome.SUCCESS else 0.5)


def test_rates_of_a_mixed_batch_and_of_nothing():
    codes = np.array([[1, 5], [5, 5], [3, 4], [2, 1]])  # team outcomes, any shape
    assert outcome_counts(codes) == {
        "success": 2,
        "collision": 1,
        "lost": 1,
        "captured": 1,
        "timeout": 3,
        "obstacle": 0,
    }
    rates = outcome_rates(codes)
    assert rates["lost_rate"] == 2 / 8  # timeouts are not losses
    assert rates["timeout_rate"] == 3 / 8
    assert all(math.isnan(v) for v in outcome_rates([]).values())
    assert outcome_counts([0, 0])["success"] == 0  # running: in no column
