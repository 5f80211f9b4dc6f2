"""Statistics for comparisons over seeds, on SciPy: Student-t and Welch intervals with exact
(fractional) degrees of freedom, the permutation test (exact while the relabellings are few,
else randomised with a stated count), the bootstrap, Hedges' g and Holm's correction."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

PERMUTATIONS = 100_000
"""The permutation test enumerates every relabelling while there are at most this many
(e.g. 8 vs 8 seeds: 12,870), and draws this many at random beyond (15 vs 15: 1.6e8)."""

BOOTSTRAP = 10_000
"""Bootstrap resamples of each interval."""


def _finite(values) -> np.ndarray:
    x = np.asarray(list(values), dtype=np.float64)
    return x[np.isfinite(x)]


def t_critical(df: float, level: float = 0.95) -> float:
    """Two-sided Student-t critical value at `df` degrees of freedom (any positive real)."""
    return float(stats.t.ppf(0.5 + level / 2, df))


def mean_ci95(values: list[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95% t-interval (nan half-width for one value)."""
    x = _finite(values)
    if len(x) == 0:
        return float("nan"), float("nan")
    if len(x) == 1:
        return float(x[0]), float("nan")
    return float(x.mean()), t_critical(len(x) - 1) * float(x.std(ddof=1)) / math.sqrt(len(x))


def bootstrap_ci95(values: list[float], seed: int = 0) -> tuple[float, float, float]:
    """Mean and its 95% percentile-bootstrap interval (low, high) over the values (e.g.
    seeds); nan bounds with fewer than 2 values or no spread."""
    x = _finite(values)
    if len(x) == 0:
        return float("nan"), float("nan"), float("nan")
    if len(x) < 2 or np.ptp(x) == 0:
        return float(x.mean()), float("nan"), float("nan")
    res = stats.bootstrap((x,), np.mean, confidence_level=0.95, n_resamples=BOOTSTRAP,
                          method="percentile", rng=np.random.default_rng(seed))
    return float(x.mean()), float(res.confidence_interval.low), float(
        res.confidence_interval.high)


def interquartile_mean(values: list[float]) -> float:
    """Mean of the middle 50 % of the values (scipy's trim_mean at 0.25): robust to a seed
    that failed or excelled by chance."""
    x = _finite(values)
    return float(stats.trim_mean(x, 0.25)) if len(x) else float("nan")


def _mean_diff(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(a, axis=axis) - np.mean(b, axis=axis)


def permutation_p(a: list[float], b: list[float], seed: int = 0) -> float:
    """Two-sided permutation test of equal means of two independent samples: exact over all
    relabellings while they number at most PERMUTATIONS, else PERMUTATIONS random ones
    (`permutation_count` says which). With 3 seeds per arm the smallest p is 0.1."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if min(len(x), len(y)) == 1:  # (SciPy needs 2 a side) n + m relabellings: enumerate
        one, rest = (x, y) if len(x) == 1 else (y, x)
        pooled = np.concatenate([one, rest])
        diffs = np.array([abs(v - np.delete(pooled, i).mean()) for i, v in enumerate(pooled)])
        observed = abs(one[0] - rest.mean())
        return float(np.mean(diffs >= observed * (1 - 1e-12)))
    res = stats.permutation_test((x, y), _mean_diff, permutation_type="independent",
                                 vectorized=True, n_resamples=PERMUTATIONS,
                                 alternative="two-sided", rng=np.random.default_rng(seed))
    return float(res.pvalue)


def permutation_count(n: int, m: int) -> tuple[int, bool]:
    """(relabellings the test uses, whether that is all of them) for n vs m values."""
    total = math.comb(n + m, n)
    return (total, True) if total <= PERMUTATIONS else (PERMUTATIONS, False)


def welch_diff_ci95(a: list[float], b: list[float]) -> tuple[float, float]:
    """mean(a) - mean(b) and the half-width of its 95% Welch interval (unequal variances,
    Welch-Satterthwaite degrees of freedom); nan half-width with fewer than 2 values a side."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    diff = float(x.mean() - y.mean())
    if len(x) < 2 or len(y) < 2:
        return diff, float("nan")
    if x.var() == 0 and y.var() == 0:
        return diff, 0.0
    ci = stats.ttest_ind(x, y, equal_var=False).confidence_interval(0.95)
    return diff, float(ci.high - ci.low) / 2


def welch_p(a: list[float], b: list[float]) -> float:
    """Two-sided p of Welch's t-test (nan with fewer than 2 values a side)."""
    if len(a) < 2 or len(b) < 2:
        return float("nan")
    return float(stats.ttest_ind(a, b, equal_var=False).pvalue)


def hedges_g(a: list[float], b: list[float]) -> float:
    """Standardised mean difference (a - b) / pooled sd, small-sample corrected (Hedges' g);
    nan when it is undefined (fewer than 2 values a side, or no spread)."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    n, m = len(x), len(y)
    if n < 2 or m < 2:
        return float("nan")
    pooled = math.sqrt(((n - 1) * x.var(ddof=1) + (m - 1) * y.var(ddof=1)) / (n + m - 2))
    if pooled == 0:
        return float("nan")
    return float((x.mean() - y.mean()) / pooled * (1 - 3 / (4 * (n + m) - 9)))


def holm(pvalues: list[float]) -> list[float]:
    """Holm's step-down adjusted p-values (family-wise error), in the input order: the k-th
    smallest of m is multiplied by m - k + 1, then made non-decreasing, capped at 1."""
    p = np.asarray(pvalues, dtype=np.float64)
    order = np.argsort(p, kind="stable")
    m = len(p)
    adjusted = np.minimum(1.0, np.maximum.accumulate(p[order] * (m - np.arange(m))))
    out = np.empty(m)
    out[order] = adjusted
    return out.tolist()


def paired_diff_ci95(a: list[float], b: list[float]) -> tuple[float, float]:
    """Mean of the paired differences a_i - b_i and the half-width of its 95% t-interval
    (the same seed on both sides); nan half-width with fewer than 2 pairs."""
    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    if len(d) < 2:
        return float(d.mean()) if len(d) else float("nan"), float("nan")
    if np.ptp(d) <= 1e-12:  # equal differences (up to rounding): no spread to test
        return float(d.mean()), 0.0
    ci = stats.ttest_rel(a, b).confidence_interval(0.95)
    return float(d.mean()), float(ci.high - ci.low) / 2


def paired_permutation_p(a: list[float], b: list[float], seed: int = 0) -> float:
    """Two-sided permutation test of a zero mean paired difference (every sign flip of the
    pairs while 2^n <= PERMUTATIONS, else PERMUTATIONS random ones)."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if len(x) < 2:
        return 1.0
    res = stats.permutation_test((x, y), lambda u, v, axis=-1: np.mean(u - v, axis=axis),
                                 permutation_type="samples", vectorized=True,
                                 n_resamples=PERMUTATIONS, alternative="two-sided",
                                 rng=np.random.default_rng(seed))
    return float(res.pvalue)


def pearson_r(a: list[float], b: list[float]) -> float:
    """Correlation of paired values (nan with fewer than 3 pairs or no spread)."""
    if len(a) < 3 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return float("nan")
    return float(stats.pearsonr(a, b).statistic)
