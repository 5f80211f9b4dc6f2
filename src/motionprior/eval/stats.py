"""Small-sample statistics for comparisons over seeds (no SciPy needed)."""

from __future__ import annotations

import itertools
import math

import numpy as np

# Two-sided 95% Student-t critical values by degrees of freedom.
_T975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306,
         9: 2.262, 10: 2.228, 12: 2.179, 15: 2.131, 20: 2.086, 30: 2.042}


def t_critical(df: int) -> float:
    if df in _T975:
        return _T975[df]
    keys = sorted(_T975)
    for k in keys:
        if k > df:
            return _T975[k]
    return 1.96


def mean_ci95(values: list[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95% t-interval (nan half-width for one value)."""
    x = np.asarray([v for v in values if math.isfinite(v)], dtype=np.float64)
    if len(x) == 0:
        return float("nan"), float("nan")
    if len(x) == 1:
        return float(x[0]), float("nan")
    return float(x.mean()), float(t_critical(len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))


def permutation_p(a: list[float], b: list[float]) -> float:
    """Exact two-sided permutation test of equal means (all relabellings of the pooled
    values). With 2-3 seeds per arm the smallest reachable p is 1/3 to 1/10."""
    a_arr, b_arr = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    pooled = np.concatenate([a_arr, b_arr])
    observed = abs(a_arr.mean() - b_arr.mean())
    n, count, total = len(a_arr), 0, 0
    for idx in itertools.combinations(range(len(pooled)), n):
        mask = np.zeros(len(pooled), dtype=bool)
        mask[list(idx)] = True
        diff = abs(pooled[mask].mean() - pooled[~mask].mean())
        count += diff >= observed - 1e-12
        total += 1
    return count / total


def welch_diff_ci95(a: list[float], b: list[float]) -> tuple[float, float]:
    """mean(a) - mean(b) and the half-width of its 95% Welch interval (unequal variances,
    Welch-Satterthwaite degrees of freedom); nan half-width with fewer than 2 values a side."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    diff = float(x.mean() - y.mean())
    if len(x) < 2 or len(y) < 2:
        return diff, float("nan")
    va, vb = x.var(ddof=1) / len(x), y.var(ddof=1) / len(y)
    se2 = va + vb
    if se2 == 0:
        return diff, 0.0
    df = se2**2 / (va**2 / (len(x) - 1) + vb**2 / (len(y) - 1))
    # floor to whole degrees (conservative), but not an exact 4 computed as 3.9999999
    return diff, float(t_critical(max(1, int(df + 1e-9))) * math.sqrt(se2))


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
