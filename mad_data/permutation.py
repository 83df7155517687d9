"""Permutation distributions of the rank tests at the sample sizes real studies have (2–5 runs a
condition), where the normal and chi-square approximations do not hold and ties are common
(zero-collision runs).

Every test here permutes the *observed pooled values* (their mid-ranks) over the groups, so ties
are part of the distribution, and computes its p the way :func:`scipy.stats.permutation_test`
does with ``permutation_type="independent"``:

- exact: every assignment of the pooled positions to the groups is enumerated (the observed one
  among them) when there are at most :data:`SPLIT_LIMIT` of them; p = share of the assignments at
  least as extreme. Two-sided (Mann–Whitney): ``2 × min(P(T ≤ t), P(T ≥ t))``, capped at 1;
  one-sided upper (Kruskal–Wallis H): ``P(H ≥ h)``.
- Monte Carlo: ``permutations`` random assignments from a seeded generator, p = (count + 1) /
  (permutations + 1) per tail (the observed assignment counts once), as scipy's randomised test.

The smallest reachable p (the floor) is computed for the test used: exact, the smallest p over
every assignment of these pooled values (so ties raise it; p ≥ floor always holds); Monte Carlo,
the smallest p the count can give: 2 / (permutations + 1) two-sided, 1 / (permutations + 1) upper.

The index arrays of the enumeration are built once per group sizes and cached: the sample's 28
pairs × 4 metrics reuse a handful of them.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import stats as scipy_stats

#: the most assignments an exact test enumerates (C(n_a + n_b, n_a), or the multinomial
#: coefficient for k groups); 200,000 × 20 values is a few megabytes and well under a second
SPLIT_LIMIT = 200_000
#: random assignments of a Monte Carlo permutation test (two-sided floor 2 / 100,000 = 2e-5)
PERMUTATIONS = 99_999
#: the seed when the caller gives none (the evaluator passes its ``bootstrap_seed``)
DEFAULT_SEED = 20240624
#: above this many pooled values a permutation test is not needed: the approximations hold
PERMUTATION_MAX_N = 100
_CHUNK = 20_000  # Monte Carlo draws generated at a time (bounded memory)
_TOLERANCE = 100 * np.finfo(np.float64).eps  # scipy's relative tolerance for "as extreme"


@dataclass(frozen=True)
class PermutationP:
    """A permutation p-value, its floor, the method and the number of assignments it counted."""

    p_value: float
    p_min: float
    method: str  # "exact-permutation" or "permutation (N, seed S)"
    permutations: int


def monte_carlo_method(permutations: int, seed: int) -> str:
    return f"permutation ({permutations}, seed {seed})"


@lru_cache(maxsize=64)
def splits(n: int, k: int) -> np.ndarray:
    """Every choice of ``k`` of ``n`` positions, one row each (C(n, k) × k, lexicographic)."""
    count = math.comb(n, k)
    flat = itertools.chain.from_iterable(itertools.combinations(range(n), k))
    out = np.fromiter(flat, dtype=np.int16, count=count * k).reshape(count, k)
    out.flags.writeable = False
    return out


@lru_cache(maxsize=32)
def labelings(sizes: tuple[int, ...]) -> np.ndarray:
    """Every assignment of ``sum(sizes)`` positions to groups of these sizes, one row of group
    labels each (multinomial(sizes) × n); built group by group from :func:`splits`."""
    n = sum(sizes)
    if len(sizes) == 1:
        out = np.zeros((1, n), dtype=np.int8)
    else:
        first = splits(n, sizes[0]).astype(np.intp)
        rest = labelings(sizes[1:]) + np.int8(1)
        taken = np.zeros((first.shape[0], n), dtype=bool)
        taken[np.arange(first.shape[0])[:, None], first] = True
        free = np.nonzero(~taken)[1].reshape(first.shape[0], n - sizes[0])  # the positions left, in order
        out = np.zeros((first.shape[0], rest.shape[0], n), dtype=np.int8)
        out[np.arange(first.shape[0])[:, None, None], np.arange(rest.shape[0])[None, :, None], free[:, None, :]] = rest
        out = out.reshape(-1, n)
    out.flags.writeable = False
    return out


def multinomial(sizes) -> int:
    total, count = 0, 1
    for n in sizes:
        total += n
        count *= math.comb(total, n)
    return count


def _doubled_ranks(pooled: np.ndarray) -> np.ndarray:
    """Twice the mid-ranks: whole numbers, so sums of them compare exactly."""
    return np.rint(2 * scipy_stats.rankdata(pooled)).astype(np.int64)


def _two_sided(null: np.ndarray, observed, adjustment: int) -> float:
    less = (np.count_nonzero(null <= observed) + adjustment) / (null.size + adjustment)
    greater = (np.count_nonzero(null >= observed) + adjustment) / (null.size + adjustment)
    return float(min(1.0, 2.0 * min(less, greater)))


def _two_sided_floor(null: np.ndarray) -> float:
    """The smallest two-sided p any value of this exact null distribution gets."""
    _, counts = np.unique(null, return_counts=True)
    below, above = np.cumsum(counts), np.cumsum(counts[::-1])[::-1]
    return min(1.0, 2.0 * float(np.minimum(below, above).min()) / null.size)


def _random_subsets(n: int, k: int, count: int, rng: np.random.Generator):
    """``count`` random choices of ``k`` of ``n`` positions, in chunks."""
    done = 0
    while done < count:
        size = min(_CHUNK, count - done)
        yield (
            np.argpartition(rng.random((size, n)), k - 1, axis=1)[:, :k] if k < n else np.tile(np.arange(n), (size, 1))
        )
        done += size


def rank_sum_permutation(
    x, y, seed: int = DEFAULT_SEED, permutations: int = PERMUTATIONS, limit: int = SPLIT_LIMIT
) -> PermutationP:
    """The two-sided permutation p of the rank sum (equivalently Mann–Whitney's U) of ``x``
    against ``y``, mid-ranks for ties: exact when C(n_a + n_b, n_a) ≤ ``limit``, else Monte Carlo."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if y.size < x.size:  # the smaller group's rank sum: the same p, narrower index arrays
        x, y = y, x
    ranks = _doubled_ranks(np.concatenate([x, y]))
    n, k = ranks.size, x.size
    observed = int(ranks[:k].sum())
    count = math.comb(n, k)
    if count <= limit:
        null = ranks[splits(n, k)].sum(axis=1)
        return PermutationP(float(_two_sided(null, observed, 0)), _two_sided_floor(null), "exact-permutation", count)
    rng = np.random.default_rng(seed)
    null = np.concatenate([ranks[pick].sum(axis=1) for pick in _random_subsets(n, k, permutations, rng)])
    return PermutationP(
        _two_sided(null, observed, 1), 2.0 / (permutations + 1), monte_carlo_method(permutations, seed), permutations
    )


def _h(group_sums: np.ndarray, sizes: np.ndarray, n: int, correction: float) -> np.ndarray:
    """Kruskal–Wallis H (tie-corrected, as scipy) from the groups' doubled rank sums (last axis)."""
    s = ((group_sums / 2.0) ** 2 / sizes).sum(axis=-1)
    return (12.0 / (n * (n + 1)) * s - 3.0 * (n + 1)) / correction


def _upper(null: np.ndarray, observed: float, adjustment: int) -> float:
    hits = np.count_nonzero(null >= observed - _TOLERANCE * abs(observed))
    return float((hits + adjustment) / (null.size + adjustment))


def kruskal_permutation(
    groups, seed: int = DEFAULT_SEED, permutations: int = PERMUTATIONS, limit: int = SPLIT_LIMIT
) -> PermutationP:
    """The permutation p of Kruskal–Wallis H over ``groups`` (upper tail), mid-ranks for ties:
    exact when the assignments (multinomial coefficient) are at most ``limit``, else Monte Carlo."""
    groups = [np.asarray(g, dtype=np.float64) for g in groups]
    sizes = tuple(int(g.size) for g in groups)
    ranks = _doubled_ranks(np.concatenate(groups))
    n = ranks.size
    _, ties = np.unique(ranks, return_counts=True)
    correction = 1.0 - float((ties**3 - ties).sum()) / (n**3 - n)
    weights = np.asarray(sizes, dtype=np.float64)
    starts = np.cumsum((0,) + sizes[:-1])
    observed = float(_h(np.add.reduceat(ranks, starts), weights, n, correction))
    count = multinomial(sizes)
    if count <= limit:
        labels = labelings(sizes)
        sums = np.stack([(ranks * (labels == g)).sum(axis=1) for g in range(len(sizes))], axis=-1)
        null = _h(sums, weights, n, correction)
        floor = _upper(null, float(null.max()), 0)
        return PermutationP(_upper(null, observed, 0), floor, "exact-permutation", count)
    rng = np.random.default_rng(seed)
    parts, done = [], 0
    while done < permutations:
        size = min(_CHUNK, permutations - done)
        shuffled = ranks[np.argsort(rng.random((size, n)), axis=1)]
        parts.append(_h(np.add.reduceat(shuffled, starts, axis=1), weights, n, correction))
        done += size
    null = np.concatenate(parts)
    return PermutationP(
        _upper(null, observed, 1), 1.0 / (permutations + 1), monte_carlo_method(permutations, seed), permutations
    )
