"""Wilson intervals and Fisher's test against hand-computed values."""

import math

import pytest

from baselines.scoring.stats import ALPHA, Z99, fisher_p, wilson_interval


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


# -- repetition level -------------------------------------------------------------

import itertools  # noqa: E402

import numpy as np  # noqa: E402
from scipy import stats as sps  # noqa: E402

from baselines.scoring.stats import (  # noqa: E402
    holm,
    iqm,
    min_signed_rank_p,
    performance_profile,
    probability_of_improvement,
    probability_of_improvement_ci,
    sign_test_p,
    signed_rank_p,
    stratified_bootstrap_ci,
)


def test_iqm_is_the_mean_of_the_middle_half():
    # 8 values: two cut at each end, the middle four 2, 2, 3, 3.
    assert iqm([5, 1, 9, 3, 2, 100, 2, 3]) == pytest.approx((2 + 3 + 3 + 5) / 4)
    # 12 values over (4 repetitions, 3 tasks): flattened, 3 cut at each end.
    grid = np.arange(12.0).reshape(4, 3)[::-1]
    assert iqm(grid) == pytest.approx(np.mean(np.arange(3, 9)))
    assert iqm([0.4]) == pytest.approx(0.4)
    with pytest.raises(ValueError, match="NaN"):
        iqm([0.1, math.nan])


def _exact_bootstrap_means(x):
    n = len(x)
    resamples = itertools.product(range(n), repeat=n)
    return np.array([np.mean([x[i] for i in c]) for c in resamples])


def test_bootstrap_interval_matches_the_enumerated_bootstrap_distribution():
    x = [0.1, 0.4, 0.5, 0.9]
    exact = _exact_bootstrap_means(x)  # all 4^4 equally likely resamples
    lo, hi = stratified_bootstrap_ci(x, lambda s: float(s.mean()), reps=40_000)
    assert lo == pytest.approx(np.percentile(exact, 2.5), abs=0.02)
    assert hi == pytest.approx(np.percentile(exact, 97.5), abs=0.02)
    # Reproducible, and a constant sample has a point interval.
    assert stratified_bootstrap_ci(x, reps=300, seed=3) == stratified_bootstrap_ci(
        x, reps=300, seed=3
    )
    assert stratified_bootstrap_ci([0.7] * 5) == pytest.approx((0.7, 0.7))


def test_bootstrap_resamples_within_each_task():
    # Task 0 holds only 0s and 1s... of its own: a resample that mixed columns
    # would give task-0 columns values from task 1. With the statistic "max of
    # column 0 minus min of column 1", stratification keeps it <= 1 - 10 < 0.
    scores = np.array([[0.0, 10.0], [1.0, 11.0], [0.5, 12.0]])
    seen = []

    def stat(s):
        seen.append(s.copy())
        return float(s[:, 0].max() - s[:, 1].min())

    stratified_bootstrap_ci(scores, stat, reps=200)
    for s in seen:
        assert set(s[:, 0]) <= {0.0, 1.0, 0.5}
        assert set(s[:, 1]) <= {10.0, 11.0, 12.0}


def test_probability_of_improvement_hand_cases():
    assert probability_of_improvement([1, 1], [0, 0]) == 1.0
    assert probability_of_improvement([0, 0], [1, 1]) == 0.0
    assert probability_of_improvement([0.5], [0.5]) == 0.5
    # x = (0.9, 0.3), y = (0.5, 0.3, 0.1): pairs won 2+... by hand:
    # 0.9 beats all three (3); 0.3 loses to 0.5, ties 0.3, beats 0.1 (1.5).
    assert probability_of_improvement([0.9, 0.3], [0.5, 0.3, 0.1]) == pytest.approx(
        4.5 / 6
    )
    # Two tasks: the mean of the per-task values (1 and 0.25).
    x = [[0.9, 0.1], [0.8, 0.2]]
    y = [[0.1, 0.3], [0.2, 0.15]]
    assert probability_of_improvement(x, y) == pytest.approx((1.0 + 0.25) / 2)
    # It is the Mann-Whitney U over N K.
    rng = np.random.default_rng(1)
    a, b = rng.random(7), rng.random(5)
    u = sps.mannwhitneyu(a, b).statistic
    assert probability_of_improvement(a, b) == pytest.approx(u / 35)
    lo, hi = probability_of_improvement_ci(a, b, reps=500)
    assert 0 <= lo <= probability_of_improvement(a, b) <= hi <= 1


def test_performance_profile_counts_scores_strictly_above():
    prof = performance_profile([[0.0, 0.5], [1.0, 0.25]], [-1, 0, 0.25, 0.5, 1])
    assert prof.tolist() == [1.0, 0.75, 0.5, 0.25, 0.0]


def _brute_force_signed_rank(d, alternative):
    d = np.asarray([v for v in d if v != 0], dtype=float)
    ranks = sps.rankdata(np.abs(d))
    t_obs = ranks[d > 0].sum()
    ts = [
        sum(r for r, s in zip(ranks, signs, strict=True) if s)
        for signs in itertools.product((0, 1), repeat=len(d))
    ]
    ts = np.array(ts)
    ge = np.mean(ts >= t_obs - 1e-9)
    le = np.mean(ts <= t_obs + 1e-9)
    return {"greater": ge, "less": le, "two-sided": min(1.0, 2 * min(ge, le))}[
        alternative
    ]


@pytest.mark.parametrize("alternative", ["greater", "less", "two-sided"])
@pytest.mark.parametrize(
    "d",
    [
        [0.1, 0.2, 0.3],
        [0.05, -0.1, 0.2, 0.3, 0.15, -0.02, 0.4, 0.25, 0.35, 0.12],
        [0.1, 0.1, -0.1, 0.2, 0.0, 0.3, -0.2, 0.2],  # ties and a zero
        [-0.5, -0.4, 0.1],
    ],
)
def test_signed_rank_p_equals_the_enumerated_sign_flip_distribution(d, alternative):
    assert signed_rank_p(d, alternative) == pytest.approx(
        _brute_force_signed_rank(d, alternative), abs=1e-12
    )


def test_signed_rank_p_agrees_with_scipy_exact_without_ties():
    d = [0.05, -0.1, 0.2, 0.3, 0.15, -0.02, 0.4, 0.25, 0.35, 0.12]
    for alt in ("greater", "less", "two-sided"):
        ref = sps.wilcoxon(d, alternative=alt, method="exact").pvalue
        assert signed_rank_p(d, alt) == pytest.approx(ref, abs=1e-12)


def test_signed_rank_floors_with_few_repetitions():
    # Every one of 3 repetitions better: still p = 1/8 one-sided, 1/4 two-sided.
    assert signed_rank_p([0.3, 0.2, 0.4]) == pytest.approx(0.125)
    assert signed_rank_p([0.3, 0.2, 0.4], "two-sided") == pytest.approx(0.25)
    assert min_signed_rank_p(3) == 0.125
    assert min_signed_rank_p(3, "two-sided") == 0.25
    assert min_signed_rank_p(10) == pytest.approx(1 / 1024)
    assert signed_rank_p([0.1] * 10) == pytest.approx(1 / 1024)
    assert signed_rank_p([0.0, 0.0]) == 1.0
    with pytest.raises(ValueError, match="alternative"):
        signed_rank_p([0.1], "bigger")


def test_sign_test_is_a_binomial_tail():
    # 8 of 10 positive: P(K >= 8 | n=10, 1/2) = (45 + 10 + 1) / 1024.
    d = [1, 1, 1, 1, 1, 1, 1, 1, -1, -1, 0]
    assert sign_test_p(d) == pytest.approx(56 / 1024)


def test_holm_textbook_example():
    # Holm (1979)-style worked example: m = 4, sorted 0.005, 0.01, 0.03, 0.04
    # -> 4 x 0.005, 3 x 0.01, max(0.03, 2 x 0.03), max(0.06, 1 x 0.04).
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    # Capped at 1, monotone in the sorted order, NaN left out of m.
    assert holm([0.5, 0.6]) == pytest.approx([1.0, 1.0])
    out = holm([0.02, math.nan, 0.01])
    assert out[0] == pytest.approx(0.02) and out[2] == pytest.approx(0.02)
    assert math.isnan(out[1])
    # m = 1: unchanged.
    assert holm([0.003]) == pytest.approx([0.003])


def test_batched_iqm_bootstrap_equals_the_one_by_one_computation():
    rng = np.random.default_rng(5)
    scores = rng.random((7, 3))
    fast = stratified_bootstrap_ci(scores, iqm, reps=300, seed=2)
    slow = stratified_bootstrap_ci(scores, lambda s: iqm(s), reps=300, seed=2)
    assert fast == pytest.approx(slow, abs=1e-12)


def test_equal_rate_differences_tie_despite_float_rounding():
    # 12/20 - 11/20 and 13/20 - 12/20 differ in the last bits as floats.
    x = np.array([12, 13, 9, 15]) / 20
    y = np.array([11, 12, 10, 12]) / 20
    # Exact: d = 1, 1, -1, 3 (/20): |d| ranks 2, 2, 2, 4; T+ = 8 of 10.
    # Sign patterns with positive rank sum >= 8: {2,2,4} x3 choices + all = 4.
    assert signed_rank_p(x - y) == pytest.approx(4 / 16)
