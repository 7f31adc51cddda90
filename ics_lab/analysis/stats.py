"""Statistics for comparing teachers and learned programs: bootstrap intervals (of a mean, a
difference and a ratio of means), Mann-Whitney U with effect sizes, an exact permutation
test of two groups' answers in a 2 x k table (exact_apart), Holm and Benjamini-Hochberg.

Every function is deterministic: the bootstrap draws from its own seeded generator.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import lru_cache

import numpy as np

RESAMPLES = 9999
ALPHA = 0.05  # the level at which a comparison calls one teacher better


def bootstrap_interval(samples: np.ndarray | list[float], level: float = 0.95, resamples: int = RESAMPLES,
                       seed: int = 0) -> tuple[float, float, float]:
    """Mean and the percentile-bootstrap interval of the mean (NaNs dropped).

    Fewer than two samples give no interval (NaN bounds); equal samples give a
    zero-width one.
    """
    x = np.asarray(samples, dtype=float)
    x = x[~np.isnan(x)]
    if x.size == 0:
        return float("nan"), float("nan"), float("nan")
    mean = float(x.mean())
    if x.size < 2:
        return mean, float("nan"), float("nan")
    if np.all(x == x[0]):
        return mean, mean, mean
    from scipy import stats  # imported when a statistic is asked for: it takes a second
    result = stats.bootstrap((x,), np.mean, confidence_level=level, n_resamples=resamples, method="percentile",
                             random_state=np.random.default_rng(seed), vectorized=True)
    return mean, float(result.confidence_interval.low), float(result.confidence_interval.high)


def _clean(*samples: np.ndarray | list[float]) -> list[np.ndarray]:
    arrays = [np.asarray(x, dtype=float) for x in samples]
    return [x[~np.isnan(x)] for x in arrays]


def _two_sample_interval(a: np.ndarray, b: np.ndarray, statistic: Callable[..., np.ndarray], level: float,
                         resamples: int,
                         seed: int) -> tuple[float, float, float]:
    """``statistic(a, b)`` and its percentile-bootstrap interval, each sample resampled on its
    own; fewer than two values in a sample give no interval (NaN bounds), two samples of one
    value each a zero-width one."""
    value = float(statistic(a, b))
    if a.size < 2 or b.size < 2:
        return value, float("nan"), float("nan")
    if np.all(a == a[0]) and np.all(b == b[0]):
        return value, value, value
    from scipy import stats  # imported when a statistic is asked for: it takes a second
    result = stats.bootstrap((a, b), statistic, confidence_level=level, n_resamples=resamples, method="percentile",
                             random_state=np.random.default_rng(seed), vectorized=True)
    return value, float(result.confidence_interval.low), float(result.confidence_interval.high)


def difference_interval(a: np.ndarray | list[float], b: np.ndarray | list[float], level: float = 0.95,
                        resamples: int = RESAMPLES, seed: int = 0) -> tuple[float, float, float]:
    """mean(a) - mean(b) and its percentile-bootstrap interval, each sample resampled on its own
    (independent samples; NaNs dropped). A sample of fewer than two gives no interval (NaN
    bounds); two samples of one value each give a zero-width one."""
    a, b = _clean(a, b)
    if a.size == 0 or b.size == 0:
        return float("nan"), float("nan"), float("nan")

    def statistic(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
        return x.mean(axis=axis) - y.mean(axis=axis)

    return _two_sample_interval(a, b, statistic, level, resamples, seed)


def ratio_interval(a: np.ndarray | list[float], b: np.ndarray | list[float], level: float = 0.95,
                   resamples: int = RESAMPLES, seed: int = 0) -> tuple[float, float, float]:
    """mean(a) / mean(b) and its percentile-bootstrap interval, each sample resampled on its own
    (NaNs dropped): "the taught learner takes 0.49 [0.44, 0.55] of the untaught one's steps".

    A ratio of means is read as a share only of quantities that cannot be negative, so it is
    NaN unless every value of ``a`` is >= 0 and every value of ``b`` > 0 (then no resampled
    mean of ``b`` is 0). Fewer than two values in a sample give no interval (NaN bounds);
    two samples of one value each give a zero-width one.
    """
    a, b = _clean(a, b)
    if a.size == 0 or b.size == 0 or (a < 0).any() or (b <= 0).any():
        return float("nan"), float("nan"), float("nan")

    def statistic(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
        return x.mean(axis=axis) / y.mean(axis=axis)

    return _two_sample_interval(a, b, statistic, level, resamples, seed)


def mann_whitney(a: np.ndarray | list[float], b: np.ndarray | list[float]) -> dict[str, float]:
    """Two-sided Mann-Whitney U test of samples ``a`` and ``b`` (NaNs dropped).

    ``U`` counts the pairs where a > b (ties count half); ``p`` is exact for small
    samples without ties (scipy's choice). Effect sizes: ``prob_a_greater`` (the
    common-language effect size U / (n_a n_b)) and ``rank_biserial`` (2 * that - 1,
    from -1: every b above every a, to +1: every a above every b).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a, b = a[~np.isnan(a)], b[~np.isnan(b)]
    out = {"n_a": int(a.size), "n_b": int(b.size), "median_a": float(np.median(a)) if a.size else float("nan"),
           "median_b": float(np.median(b)) if b.size else float("nan")}
    if a.size == 0 or b.size == 0:
        return {**out, "U": float("nan"), "p": float("nan"), "prob_a_greater": float("nan"),
                "rank_biserial": float("nan")}
    if np.all(np.concatenate([a, b]) == a[0]):  # nothing to tell apart
        return {**out, "U": a.size * b.size / 2, "p": 1.0, "prob_a_greater": 0.5, "rank_biserial": 0.0}
    from scipy import stats  # imported when a statistic is asked for: it takes a second
    test = stats.mannwhitneyu(a, b, alternative="two-sided")
    prob = float(test.statistic) / (a.size * b.size)
    return {**out, "U": float(test.statistic), "p": float(test.pvalue), "prob_a_greater": prob,
            "rank_biserial": 2 * prob - 1}


def holm(pvalues: np.ndarray | list[float]) -> np.ndarray:
    """Holm's step-down adjustment of a family of p-values (NaNs stay NaN)."""
    p = np.asarray(pvalues, dtype=float)
    adjusted = np.full(p.shape, np.nan)
    valid = np.flatnonzero(~np.isnan(p))
    order = valid[np.argsort(p[valid], kind="stable")]
    m = len(order)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        adjusted[i] = running
    return adjusted


def benjamini_hochberg(pvalues: np.ndarray | list[float]) -> np.ndarray:
    """Benjamini and Hochberg's step-up adjustment (the false discovery rate) of a family of
    p-values (NaNs stay NaN)."""
    p = np.asarray(pvalues, dtype=float)
    adjusted = np.full(p.shape, np.nan)
    valid = np.flatnonzero(~np.isnan(p))
    order = valid[np.argsort(p[valid], kind="stable")]
    m = len(order)
    running = 1.0
    for rank in range(m - 1, -1, -1):
        i = order[rank]
        running = min(running, m * p[i] / (rank + 1))
        adjusted[i] = running
    return adjusted


def exact_apart(first: Sequence[int], second: Sequence[int]) -> tuple[float, float]:
    """An exact test that two groups answer apart more than they would by chance: ``first[j]``
    and ``second[j]`` are how many of each group gave answer j. The statistic is the number of
    pairs of one learner of each group that give the same answer, S = sum_j first[j] *
    second[j]: the fewer, the more the groups answer apart (the share of pairs differing
    between the groups, less that within them, falls as S grows, with every margin fixed).
    Under the null hypothesis that the group labels are exchangeable among the learners (every
    margin fixed: the first row follows the multivariate hypergeometric law), the p-value is
    P(S <= S observed), summed in exact integers. Returns (p, the smallest p any table of these
    margins can have)."""
    if len(first) != len(second) or not first:
        raise ValueError(f"a 2 x k table needs two rows of k >= 1 counts, got {len(first)} and {len(second)}")
    if any(a < 0 or b < 0 for a, b in zip(first, second)):
        raise ValueError("a table of counts has no negative cells")
    key = tuple(sorted((int(a) + int(b), int(a)) for a, b in zip(first, second) if a + b > 0))
    return _exact_apart(key)


@lru_cache(maxsize=65536)
def _exact_apart(columns: tuple[tuple[int, int], ...]) -> tuple[float, float]:
    totals = [c for c, _ in columns]
    size = sum(a for _, a in columns)  # the first row's total
    observed = sum(a * (c - a) for c, a in columns)
    rest = [sum(totals[j:]) for j in range(len(totals))] + [0]  # the column totals from j on
    weights: dict[int, int] = {}  # S -> the number of ways (products of binomials) to reach it

    def walk(j: int, left: int, same: int, weight: int) -> None:
        if j == len(totals):
            if left == 0:
                weights[same] = weights.get(same, 0) + weight
            return
        c = totals[j]
        for a in range(max(0, left - rest[j + 1]), min(c, left) + 1):
            walk(j + 1, left - a, same + a * (c - a), weight * math.comb(c, a))

    walk(0, size, 0, 1)
    every = math.comb(sum(totals), size)
    low = min(weights)
    return (min(1.0, sum(w for s, w in weights.items() if s <= observed) / every), min(1.0, weights[low] / every))
