"""Wilson intervals and Fisher's test against hand-computed values."""

import math

import pytest

from baselines.stats import ALPHA, Z99, fisher_p, wilson_interval


def test_wilson_interval_hand_computed():
    # k = 8, n = 10, z = 2.5758: centre = (0.8 + z²/20) / (1 + z²/10),
    # half = z / (1 + z²/10) * sqrt(0.8 * 0.2 / 10 + z² / 400).
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.40083, abs=1e-4)
    assert hi == pytest.approx(0.95988, abs=1e-4)


@pytest.mark.parametrize("n", [10, 50, 100])
def test_wilson_interval_closed_forms_at_zero_and_n(n):
    z2 = Z99 * Z99
    assert wilson_interval(0, n) == pytest.approx((0.0, z2 / (n + z2)))
    assert wilson_interval(n, n) == pytest.approx((n / (n + z2), 1.0))


def test_wilson_interval_narrows_with_n_and_is_95_percent_with_z196():
    assert wilson_interval(50, 100)[1] - wilson_interval(50, 100)[0] < (
        wilson_interval(5, 10)[1] - wilson_interval(5, 10)[0]
    )
    lo, hi = wilson_interval(50, 100, z=1.959964)
    assert (lo, hi) == pytest.approx((0.4038, 0.5962), abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_fisher_p_is_symmetric_and_small_for_big_gaps():
    assert fisher_p(45, 50, 5, 50) < 1e-10
    assert fisher_p(25, 50, 25, 50) == pytest.approx(1.0)
    assert fisher_p(10, 30, 20, 30) == pytest.approx(fisher_p(20, 30, 10, 30))
    assert math.isnan(fisher_p(1, 0, 1, 2))
    # 8/10 vs 2/10: the two-sided hypergeometric tail, by hand.
    assert fisher_p(8, 10, 2, 10) == pytest.approx(0.02301, abs=1e-4)
    assert ALPHA == 0.01
