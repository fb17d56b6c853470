"""The study's statistics: confidence intervals for success rates and paired tests between conditions.

Every condition runs on the same scenes, so comparisons are paired by (task, scene seed):
- a subtask's success is binary: the exact McNemar test (a two-sided binomial test on the
  discordant pairs), which uses only the scenes where the two conditions disagree;
- time to completion is censored at the time limit (an episode that never completes counts as
  the limit): the Wilcoxon signed-rank test on the paired times.
p-values are reported raw and Holm-adjusted over the whole family of tests the study ran.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

Z95 = 1.959963984540054


def wilson(successes: int, n: int) -> tuple[float, float]:
    """95% Wilson score interval for a proportion (sensible at 0/n and n/n, unlike the normal one)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + Z95**2 / (2 * n)) / (1 + Z95**2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95**2 / (4 * n * n)) / (1 + Z95**2 / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def mcnemar(a: list[bool], b: list[bool]) -> dict:
    """Exact two-sided McNemar test of paired binary outcomes: do a and b differ where they disagree?"""
    if len(a) != len(b):
        raise ValueError("paired outcomes need the same number of episodes")
    b_only = sum(1 for x, y in zip(a, b, strict=True) if y and not x)
    a_only = sum(1 for x, y in zip(a, b, strict=True) if x and not y)
    discordant = a_only + b_only
    p = 1.0 if discordant == 0 else float(stats.binomtest(b_only, discordant, 0.5).pvalue)
    return {"test": "mcnemar-exact", "n": len(a), "a_only": a_only, "b_only": b_only, "p": p}


def wilcoxon(a: list[float], b: list[float]) -> dict:
    """Wilcoxon signed-rank test of paired values (ties and zero differences handled by scipy)."""
    diffs = np.asarray(b, float) - np.asarray(a, float)
    if len(diffs) == 0 or np.all(diffs == 0):
        return {"test": "wilcoxon", "n": len(diffs), "median_difference": 0.0, "p": 1.0}
    p = float(stats.wilcoxon(diffs, zero_method="zsplit").pvalue)
    return {"test": "wilcoxon", "n": len(diffs), "median_difference": float(np.median(diffs)), "p": p}


def holm(pvalues: list[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values, in the order given."""
    order = np.argsort(pvalues)
    adjusted = np.empty(len(pvalues))
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(pvalues) - rank) * pvalues[i]))
        adjusted[i] = running
    return adjusted.tolist()
