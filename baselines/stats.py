"""The statistics every results table uses: Wilson intervals and Fisher's test.

- **99% confidence interval**: the Wilson score interval with z = 2.5758 (the
  0.995 normal quantile) on a pooled count of successes.
- **Significance**: Fisher's exact test, two-sided, on the 2x2 table of two
  policies' successes and failures; "significant" means p <= 0.01.
"""

from __future__ import annotations

import math

from scipy import stats

Z99 = 2.5758293035489004  # normal quantile 0.995: a two-sided 99% interval
ALPHA = 0.01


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
    """Two-sided Fisher's exact test p-value of k1/n1 vs k2/n2."""
    if n1 == 0 or n2 == 0:
        return float("nan")
    _, p = stats.fisher_exact([[k1, n1 - k1], [k2, n2 - k2]])
    return float(p)
