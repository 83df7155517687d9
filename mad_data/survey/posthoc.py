"""The post-hoc tests of the ranking groups, a named choice (``[humaneval] posthoc``).

``wilcoxon`` (default): pairwise Wilcoxon signed-rank tests on the two clips' ranks, paired by
participant (``scipy.stats.wilcoxon``), Holm-adjusted. ``conover``: Conover's test for
Friedman-type data (``scikit_posthocs.posthoc_conover_friedman``): t on the rank sums with the
pooled variance of all the group's clips, n·k − n − k + 1 df, Holm-adjusted. ``nemenyi``:
Nemenyi's test (``scikit_posthocs.posthoc_nemenyi_friedman``): the mean-rank difference on the
studentized range, a single-step test that holds the family-wise error itself (no further
adjustment). Conover and Nemenyi use every clip of the group at once (the Friedman ranks), the
Wilcoxon tests one pair at a time; scikit-posthocs is imported only when one of them is chosen.
"""

from __future__ import annotations

import math

import numpy as np

POSTHOC_TESTS = ("wilcoxon", "conover", "nemenyi")
#: what each choice is, as the output and the report name it
POSTHOC = {
    "wilcoxon": {
        "name": "pairwise Wilcoxon signed-rank tests",
        "function": "scipy.stats.wilcoxon",
        "statistic": "W",
        "adjustment": "holm",
    },
    "conover": {
        "name": "Conover's test for Friedman-type ranks",
        "function": "scikit_posthocs.posthoc_conover_friedman",
        "statistic": "t",
        "adjustment": "holm",
    },
    "nemenyi": {
        "name": "Nemenyi's test (studentized range)",
        "function": "scikit_posthocs.posthoc_nemenyi_friedman",
        "statistic": "q",
        "adjustment": "none",
    },
}


def friedman_posthoc(matrix: np.ndarray, test: str) -> tuple[np.ndarray, np.ndarray]:
    """(statistic, p) k × k for ``matrix`` (participants × clips of ranks) by ``conover`` or
    ``nemenyi``; the p-values are scikit-posthocs' (unadjusted for Conover), the statistics the
    ones they come from: Conover's |R_a − R_b| / √(A·B) over the rank sums R, Nemenyi's
    |R̄_a − R̄_b| / √(k(k + 1) / (6n)) over the mean ranks (its p is the studentized range at
    q·√2). NaN where the data give no test (one participant, every ranking the same)."""
    import scikit_posthocs as sp
    from scipy import stats

    n, k = matrix.shape
    ranks = stats.rankdata(matrix, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        if test == "conover":
            p = sp.posthoc_conover_friedman(matrix, p_adjust=None).to_numpy()
            sums = ranks.sum(axis=0)
            s2 = (np.sum(ranks**2) - k * n * (k + 1) ** 2 / 4) / (k - 1)
            t2 = np.sum((sums - n * (k + 1) / 2) ** 2) / s2
            a = s2 * 2 * n * (k - 1) / (n * k - k - n + 1)
            b = 1 - t2 / (n * (k - 1))
            statistic = (
                np.abs(sums[:, None] - sums[None, :]) / math.sqrt(a * b) if a * b > 0 else np.full((k, k), np.nan)
            )
        elif test == "nemenyi":
            p = sp.posthoc_nemenyi_friedman(matrix).to_numpy()
            means = ranks.mean(axis=0)
            statistic = np.abs(means[:, None] - means[None, :]) / math.sqrt(k * (k + 1) / (6 * n))
        else:
            raise ValueError(f"unknown post-hoc test {test!r}; expected conover or nemenyi")
    p = np.where(np.isfinite(p) & np.isfinite(statistic), p, np.nan)
    return statistic, p
