"""The statistics every results table uses, at two levels.

**Episode level (descriptive).** A cell's episodes pooled over its
repetitions:

- **99% confidence interval**: the Wilson score interval with z = 2.5758 (the
  0.995 normal quantile) on a pooled count of successes.
- Fisher's exact test (two-sided, on the 2x2 table of two policies' successes
  and failures) is kept for heuristics, whose episodes are independent. It is
  *not* a test of a learner: the episodes of one trained learner share that
  learner, so a learner's pooled episodes are over-dispersed (by a factor of
  about 7 in the paper-small grid) and an episode-level test overstates.

**Repetition level (inference).** The unit is the training repetition (one
seed, one trained learner); each repetition contributes one score, its success
rate on its test episodes. Following Agarwal et al. 2021 ("Deep reinforcement
learning at the edge of the statistical precipice", NeurIPS), with a
``scores`` array of shape (repetitions, tasks):

- :func:`iqm`: the interquartile mean, the mean of the middle 50 % of all
  scores (:func:`scipy.stats.trim_mean` with 25 % cut from each end);
- :func:`stratified_bootstrap_ci`: percentile intervals (95 % by default) of
  any such statistic, resampling repetitions with replacement *within* each
  task (the stratified bootstrap);
- :func:`probability_of_improvement`: P(X > Y), the chance that a random
  repetition of X beats a random repetition of Y on a random task (ties count
  one half);
- :func:`performance_profile`: the fraction of scores above each threshold;
- :func:`signed_rank_p`: an exact, paired Wilcoxon signed-rank test across
  repetitions (see its docstring for why this test);
- :func:`holm`: Holm's step-down adjustment over a family of p-values.

These are implemented here with numpy and scipy rather than with the
``rliable`` package: ``rliable`` 1.2.0 installs (it pulls ``arch``,
``statsmodels``, ``pandas`` and ``seaborn``), but with the resolver's choice of
``arch`` 7.2 and ``pandas`` 3 it fails at import (``arch`` calls
``pandas.util._decorators.deprecate_kwarg`` with the pandas-2 signature), and
it has neither a paired test nor Holm's correction. The definitions follow
``rliable``'s (``metrics.aggregate_iqm``, ``library.StratifiedBootstrap``,
``metrics.probability_of_improvement``, ``library.create_performance_profile``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TypeAlias

import numpy as np
from scipy import stats

Z99 = 2.5758293035489004  # normal quantile 0.995: a two-sided 99% interval
ALPHA = 0.01
LEVEL = 0.95  # the repetition-level intervals: 95%
BOOTSTRAP_REPS = 2000

Scores: TypeAlias = np.ndarray | Sequence[float] | Sequence[Sequence[float]]


def wilson_interval(successes: int, n: int, z: float = Z99) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (99% by default).

    Args:
        successes: k.
        n: Trials (0 gives (0, 1)).
        z: Normal quantile of the two-sided level.

    Returns:
        (low, high) in [0, 1].
    """
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def fisher_p(k1: int, n1: int, k2: int, n2: int) -> float:
    """Two-sided Fisher's exact test p-value of k1/n1 vs k2/n2 (episode level)."""
    if n1 == 0 or n2 == 0:
        return float("nan")
    _, p = stats.fisher_exact([[k1, n1 - k1], [k2, n2 - k2]])
    return float(p)


# -- repetition level: aggregates -------------------------------------------------


def _matrix(scores: Scores) -> np.ndarray:
    """``scores`` as a float (repetitions, tasks) array (a 1-D input: one task)."""
    arr = np.asarray(scores, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(
            f"scores must be (repetitions, tasks) with both >= 1: got shape {arr.shape}"
        )
    if np.isnan(arr).any():
        raise ValueError("scores must not contain NaN")
    return arr


def iqm(scores: Scores) -> float:
    """Interquartile mean of all scores: the mean after cutting 25 % at each end.

    ``scipy.stats.trim_mean(x, 0.25)`` over the flattened scores: of n values,
    ``floor(n / 4)`` are cut from each end of the sorted list.

    >>> iqm([1.0, 2.0, 3.0, 4.0, 100.0, 0.0, 2.0, 3.0])
    2.5
    """
    return float(stats.trim_mean(_matrix(scores).ravel(), 0.25))


def mean(scores: Scores) -> float:
    """Mean of all scores (a statistic of the same signature as :func:`iqm`)."""
    return float(_matrix(scores).mean())


def _iqm_rows(a: np.ndarray) -> np.ndarray:
    """:func:`iqm` of each row of ``a`` (the same cut as ``trim_mean``)."""
    cut = int(0.25 * a.shape[1])
    return np.sort(a, axis=1)[:, cut : a.shape[1] - cut].mean(axis=1)


def _mean_rows(a: np.ndarray) -> np.ndarray:
    return a.mean(axis=1)


# Statistics computed for every resample at once (the same values, faster).
_BATCHED: dict[Callable[..., float], Callable[[np.ndarray], np.ndarray]] = {
    iqm: _iqm_rows,
    mean: _mean_rows,
}


def stratified_bootstrap_ci(
    scores: Scores,
    statistic: Callable[[np.ndarray], float] = iqm,
    *,
    level: float = LEVEL,
    reps: int = BOOTSTRAP_REPS,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile interval of ``statistic`` by the stratified bootstrap.

    Each of ``reps`` resamples draws, for every task (column) independently, as
    many repetitions as it has, with replacement, from that task's own
    repetitions; the interval holds the middle ``level`` of the resampled
    statistics. With one task it is the ordinary percentile bootstrap. The
    generator is seeded, so the interval is reproducible.

    Args:
        scores: (repetitions, tasks), or 1-D for one task.
        statistic: (repetitions, tasks) array -> float (default :func:`iqm`).
        level: Coverage of the two-sided interval, in (0, 1).
        reps: Bootstrap resamples (>= 1).
        seed: Seed of the resampling.

    Returns:
        (low, high).
    """
    arr = _matrix(scores)
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1): got {level}")
    if reps < 1:
        raise ValueError(f"reps must be >= 1: got {reps}")
    rng = np.random.default_rng(seed)
    n, m = arr.shape
    idx = rng.integers(0, n, size=(reps, n, m))
    resampled = np.take_along_axis(
        np.broadcast_to(arr, (reps, n, m)), idx, axis=1
    )  # resampled[b, i, t] = arr[idx[b, i, t], t]
    batched = _BATCHED.get(statistic)
    if batched is not None:
        values = batched(resampled.reshape(reps, n * m))
    else:
        values = np.array([statistic(s) for s in resampled])
    tail = 100 * (1 - level) / 2
    lo, hi = np.percentile(values, [tail, 100 - tail])
    return float(lo), float(hi)


def probability_of_improvement(
    x: Scores,
    y: Scores,
) -> float:
    """P(X > Y) of Agarwal et al. 2021, averaged over tasks.

    For task t with repetitions x_1..x_N of X and y_1..y_K of Y, the
    Mann-Whitney U statistic over N K: (1 / (N K)) sum_i sum_j S(x_i, y_j),
    S = 1 if x_i > y_j, 1/2 if equal, 0 otherwise; then the mean over tasks.

    >>> probability_of_improvement([0.9, 0.8], [0.5, 0.8])
    0.875
    """
    a, b = _matrix(x), _matrix(y)
    if a.shape[1] != b.shape[1]:
        raise ValueError(f"x and y need the same tasks: {a.shape[1]} vs {b.shape[1]}")
    diff = a[:, None, :] - b[None, :, :]  # (N, K, tasks)
    s = (diff > 0) + 0.5 * (diff == 0)
    return float(s.mean(axis=(0, 1)).mean())


def probability_of_improvement_ci(
    x: Scores,
    y: Scores,
    *,
    level: float = LEVEL,
    reps: int = BOOTSTRAP_REPS,
    seed: int = 0,
) -> tuple[float, float]:
    """Stratified-bootstrap interval of :func:`probability_of_improvement`.

    X's and Y's repetitions are resampled independently, each within its tasks.
    """
    a, b = _matrix(x), _matrix(y)
    rng = np.random.default_rng(seed)
    values = np.empty(reps)
    for r in range(reps):
        ia = rng.integers(0, a.shape[0], size=a.shape)
        ib = rng.integers(0, b.shape[0], size=b.shape)
        values[r] = probability_of_improvement(
            np.take_along_axis(a, ia, axis=0), np.take_along_axis(b, ib, axis=0)
        )
    tail = 100 * (1 - level) / 2
    lo, hi = np.percentile(values, [tail, 100 - tail])
    return float(lo), float(hi)


def performance_profile(
    scores: Scores,
    thresholds: np.ndarray | Sequence[float],
) -> np.ndarray:
    """Fraction of all scores strictly above each threshold tau.

    >>> performance_profile([0.2, 0.5, 0.5, 0.9], [0.0, 0.5, 0.9]).tolist()
    [1.0, 0.25, 0.0]
    """
    arr = _matrix(scores).ravel()
    taus = np.asarray(thresholds, dtype=np.float64)
    return np.asarray((arr[None, :] > taus[:, None]).mean(axis=1))


# -- repetition level: tests ---------------------------------------------------------


def min_signed_rank_p(n: int, alternative: str = "greater") -> float:
    """The smallest p-value an exact signed-rank test of n pairs can give.

    1 / 2^n one-sided, 2 / 2^n two-sided (every difference of one sign, no
    ties): with 3 repetitions 0.125 and 0.25, so no test at p <= 0.01; one-sided
    it takes n >= 7 (1/128 = 0.0078), and n >= 10 leaves room for Holm's
    correction over a family of up to 10 comparisons (1/1024 <= 0.01 / 10).
    """
    if n < 1:
        return 1.0
    return min(1.0, (1.0 if alternative != "two-sided" else 2.0) / 2.0**n)


def signed_rank_p(
    differences: np.ndarray | Sequence[float], alternative: str = "greater"
) -> float:
    """Exact Wilcoxon signed-rank p-value of paired differences (one per repetition).

    Why this test: a repetition's difference d_r is its learner's success rate
    minus the compared policy's on the *same* seeded episodes, so the pairs
    share the episodes' difficulty and the test is paired. The repetitions are
    few (3 to 30) and their success rates are bounded and often bimodal (a
    seed that fails to learn), so a t-test's normality is not credible; the
    signed-rank test assumes only that, under the null, each d_r is symmetric
    about 0 (a sign flip is as likely as not), which the exchangeability of
    independent trainings gives for "no difference". It uses the sizes of the
    differences, so it has more power than the sign test (which counts signs
    only) when a learner wins by a lot on some seeds and loses by a little on
    others. It is computed exactly, by enumerating the sign-flip distribution
    (no normal approximation, which is poor at n <= 20), with zero
    differences dropped (Wilcoxon's convention) and tied |d| given their mean
    rank; the distribution is the conditional one given those ranks.

    Args:
        differences: d_r = x_r - y_r per repetition.
        alternative: ``"greater"`` (H1: x better), ``"less"`` or
            ``"two-sided"``.

    Returns:
        The p-value, 1.0 when every difference is zero (or none is given).
    """
    if alternative not in ("greater", "less", "two-sided"):
        raise ValueError(
            f"alternative must be 'greater', 'less' or 'two-sided': {alternative!r}"
        )
    d = np.asarray(differences, dtype=np.float64).ravel()
    if np.isnan(d).any():
        raise ValueError("differences must not contain NaN")
    # Differences of rates k/n that are equal in exact arithmetic can differ in
    # the last bits (12/20 - 11/20 vs 13/20 - 12/20): round before ranking.
    d = np.round(d, 12)
    d = d[d != 0]
    n = len(d)
    if n == 0:
        return 1.0
    # Mean ranks of |d|, doubled so that they are integers (ties give halves).
    ranks2 = np.rint(2 * stats.rankdata(np.abs(d))).astype(np.int64)
    t_plus = int(ranks2[d > 0].sum())
    total = int(ranks2.sum())
    # counts[s]: sign patterns whose positive ranks (doubled) sum to s.
    counts = np.zeros(total + 1, dtype=object)
    counts[0] = 1
    for r in ranks2:
        counts[r:] = counts[r:] + counts[: total + 1 - r].copy()
    n_patterns = 2**n
    upper = sum(counts[t_plus:]) / n_patterns  # P(T+ >= observed)
    lower = sum(counts[: t_plus + 1]) / n_patterns  # P(T+ <= observed)
    if alternative == "greater":
        return float(upper)
    if alternative == "less":
        return float(lower)
    return float(min(1.0, 2 * min(upper, lower)))


def sign_test_p(
    differences: np.ndarray | Sequence[float], alternative: str = "greater"
) -> float:
    """Exact sign test of paired differences (zeros dropped): a binomial(n, 1/2)."""
    d = np.asarray(differences, dtype=np.float64).ravel()
    d = d[d != 0]
    if len(d) == 0:
        return 1.0
    k = int((d > 0).sum())
    return float(stats.binomtest(k, len(d), 0.5, alternative=alternative).pvalue)


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the input order.

    Sorted ascending p_(1) <= ... <= p_(m), the adjusted value of p_(i) is
    max over j <= i of min(1, (m - j + 1) p_(j)); rejecting where it is <= alpha
    controls the family-wise error at alpha. NaN entries are left NaN and do
    not count in m.

    >>> holm([0.01, 0.04, 0.03, 0.005])
    [0.03, 0.06, 0.06, 0.02]
    """
    p = np.asarray(p_values, dtype=np.float64)
    out = np.full(len(p), np.nan)
    valid = np.flatnonzero(~np.isnan(p))
    m = len(valid)
    order = valid[np.argsort(p[valid], kind="stable")]
    running = 0.0
    for i, k in enumerate(order):
        running = max(running, min(1.0, (m - i) * p[k]))
        out[k] = running
    return [float(round(v, 15)) if not math.isnan(v) else math.nan for v in out]
