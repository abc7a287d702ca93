"""Wilson intervals against hand-computed values; the tables from known rows."""

import json
import math

import pytest

from baselines.analysis import aggregate, fisher_p, markdown_tables, wilson_interval

Z = 2.5758293035489004


def test_wilson_interval_hand_computed():
    # k = 8, n = 10, z = 2.5758: centre = (0.8 + z²/20) / (1 + z²/10),
    # half = z / (1 + z²/10) * sqrt(0.8 * 0.2 / 10 + z² / 400).
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.40083, abs=1e-4)
    assert hi == pytest.approx(0.95988, abs=1e-4)


@pytest.mark.parametrize("n", [10, 50, 100])
def test_wilson_interval_closed_forms_at_zero_and_n(n):
    z2 = Z * Z
    assert wilson_interval(0, n) == pytest.approx((0.0, z2 / (n + z2)))
    assert wilson_interval(n, n) == pytest.approx((n / (n + z2), 1.0))


def test_wilson_interval_narrows_with_n_and_is_95_percent_with_z196():
    assert wilson_interval(50, 100)[1] - wilson_interval(50, 100)[0] < (
        wilson_interval(5, 10)[1] - wilson_interval(5, 10)[0]
    )
    lo, hi = wilson_interval(50, 100, z=1.959964)
    assert (lo, hi) == pytest.approx((0.4038, 0.5962), abs=1e-4)


def test_fisher_p_is_symmetric_and_small_for_big_gaps():
    assert fisher_p(45, 50, 5, 50) < 1e-10
    assert fisher_p(25, 50, 25, 50) == pytest.approx(1.0)
    assert fisher_p(10, 30, 20, 30) == pytest.approx(fisher_p(20, 30, 10, 30))
    assert math.isnan(fisher_p(1, 0, 1, 2))


def row(train, test, policy, success, episodes=50, rep=0, sensing="local"):
    fail = episodes - success
    return {
        "train_setup": train,
        "test_setup": test,
        "sensing": sensing,
        "policy": policy,
        "repetition": rep,
        "episodes": episodes,
        "success": success,
        "collision": 0,
        "lost": fail,
        "captured": 0,
        "timeout": 0,
        "mean_steps": 70.0,
        "mean_return": 0.0,
        "mean_segregated": 1.0,
        "explored_states": 100 if policy == "ddqn" else None,
        "train_fps": 400.0 if policy == "ddqn" else None,
        "outcomes": json.dumps([]),
    }


def test_aggregate_pools_repetitions_and_tables_flag_significance():
    rows = [
        row("5x2", "5x2", "ddqn", 40, rep=0),
        row("5x2", "5x2", "ddqn", 44, rep=1),
        row("5x1", "5x2", "ddqn", 10, rep=0),
        row("5x1", "5x2", "ddqn", 12, rep=1),
        row("-", "5x2", "goal", 41, rep=0),
    ]
    cells = aggregate(rows)
    fixed = cells[("5x2", "5x2", "local", "ddqn")]
    assert (fixed.success, fixed.episodes) == (84, 100)
    assert fixed.kind == "fixed"
    assert cells[("5x1", "5x2", "local", "ddqn")].kind == "extrapolation"
    text = markdown_tables(cells)
    assert "| 5x1 -> 5x2 | 84 [" in text
    assert "Fixed better" in text
