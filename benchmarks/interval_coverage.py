"""Coverage of the evaluation's interval methods at 2–30 runs a side, by simulation.

Generating models like the sample's runs (``mad_data.sample``; docs/evaluate.md):

- run means (speed, throttle, brake): normal with equal and unequal sds (ratio 3, the larger sd
  in either condition) and skewed (shifted gamma, shape 4: skewness 1) with unequal sds;
- collision counts over a run's distance (exposure uniform 0.4–1.3 km): Poisson, and negative
  binomial (a gamma frailty per run, shape 3: the runs' own rates vary by a CV of 0.58), at 0.5
  (most cautious runs have no collision), 2 and 5 collisions per km.

For every method, quantity, scenario and run count the share of nominal-95 % intervals that hold
the true value; beside it the old percentile bootstrap of ``mad_data.stats`` (the issue: 80.7 %
at 3 vs 3). A replicate without an interval (standard error 0) counts as not covering. The
rule (column ``rule``: ``mad_data.intervals.two_run_df`` for a difference of means,
``mad_data.rate_intervals.rate_difference_rule`` for a difference of rates) is checked against the
measurement: a method is chosen where every scenario is within 2 points of 95 %. Scenarios named
``held out: …`` were not used to choose the rule; their coverage is printed apart.

    python benchmarks/interval_coverage.py                  # 20,000 replicates, ~4 min (bootstrap)
    python benchmarks/interval_coverage.py --reps 2000 --bootstrap-reps 500
"""

from __future__ import annotations

import argparse

import numpy as np

from mad_data import rate_intervals as ri
from mad_data.intervals import welch_arrays
from mad_data.stats import cluster_bootstrap_means, cluster_bootstrap_ratio, percentile_interval

CONFIDENCE = 0.95
SIZES = ((2, 2), (2, 3), (3, 3), (5, 5), (10, 10), (30, 30))
#: scenario → (cautious (kind, mean, sd), risky (kind, mean, sd))
MEAN_SCENARIOS = {
    "normal, equal sd": (("normal", 5.5, 0.2), ("normal", 7.0, 0.2)),
    "normal, sd R = 3 sd C": (("normal", 5.5, 0.1), ("normal", 7.0, 0.3)),
    "normal, sd C = 3 sd R": (("normal", 5.5, 0.3), ("normal", 7.0, 0.1)),
    "skewed, sd R = 2 sd C": (("gamma", 5.5, 0.15), ("gamma", 7.0, 0.3)),
    # not used to choose the rule: its coverage is reported apart (``held out``)
    "held out: normal, sd C = 2 sd R": (("normal", 5.5, 0.4), ("normal", 7.0, 0.2)),
}
HELD_OUT = "held out: "
GAMMA_SHAPE = 4.0
#: scenario → (kind, cautious rate per km, risky rate per km); kind "nb" has shape NB_SHAPE,
#: "nb1.5" shape 1.5 (CV 0.82)
RATE_SCENARIOS = {
    "Poisson 0.5 vs 2/km": ("poisson", 0.5, 2.0),
    "Poisson 2 vs 5/km": ("poisson", 2.0, 5.0),
    "NB 0.5 vs 2/km": ("nb", 0.5, 2.0),
    "NB 2 vs 5/km": ("nb", 2.0, 5.0),
    "NB 2 vs 2/km": ("nb", 2.0, 2.0),
    "held out: NB(1.5) 1 vs 3/km": ("nb1.5", 1.0, 3.0),
}
NB_SHAPE = 3.0
#: the rule's column: the evaluation's method (mean_interval_record, rate_difference_interval)
RULE = "rule"


def draw_means(kind: str, mean: float, sd: float, shape: tuple[int, int], rng) -> np.ndarray:
    if kind == "normal":
        return rng.normal(mean, sd, shape)
    scale = sd / np.sqrt(GAMMA_SHAPE)
    return mean + (rng.gamma(GAMMA_SHAPE, scale, shape) - GAMMA_SHAPE * scale)


def draw_counts(kind: str, rate: float, shape: tuple[int, int], rng) -> tuple[np.ndarray, np.ndarray]:
    """Collisions and exposure (km) of ``shape`` runs; the true pooled-rate estimand is ``rate``."""
    exposure = rng.uniform(0.4, 1.3, shape)
    mu = rate * exposure
    if kind.startswith("nb"):
        k = float(kind[2:]) if kind[2:] else NB_SHAPE
        mu = mu * rng.gamma(k, 1.0 / k, shape)
    return rng.poisson(mu).astype(np.float64), exposure


def _covered(low, high, truth) -> float:
    ok = (low <= truth) & (truth <= high)
    return float(np.mean(np.where(np.isnan(low) | np.isnan(high), False, ok)) * 100)


def _bootstrap(pairs, truth, samples: int, rng, ratio: bool) -> float:
    hits = 0
    for cautious, risky in pairs:
        if ratio:
            draws = cluster_bootstrap_ratio(*risky, samples, rng)
            if cautious is not None:
                draws = draws - cluster_bootstrap_ratio(*cautious, samples, rng)
        else:
            draws = cluster_bootstrap_means(risky, samples, rng)
            if cautious is not None:
                draws = draws - cluster_bootstrap_means(cautious, samples, rng)
        interval = percentile_interval(draws, CONFIDENCE)
        hits += interval is not None and interval[0] <= truth <= interval[1]
    return hits / len(pairs) * 100


def mean_coverage(reps: int, boot_reps: int, boot_samples: int, seed: int, sizes=SIZES) -> list[dict]:
    rows = []
    for si, (name, (c, r)) in enumerate(MEAN_SCENARIOS.items()):
        for n_c, n_r in sizes:
            rng = np.random.default_rng([seed, 1, si, n_c, n_r])
            xc, xr = draw_means(*c, (reps, n_c), rng), draw_means(*r, (reps, n_r), rng)
            truth = r[1] - c[1]
            _, low, high, _ = welch_arrays([xc, xr], [-1.0, 1.0], CONFIDENCE)
            row = {
                "quantity": "mean difference",
                "scenario": name,
                "n": (n_c, n_r),
                ri.WELCH: _covered(low, high, truth),
                RULE: _covered(*welch_arrays([xc, xr], [-1.0, 1.0], CONFIDENCE, two_run=True)[1:3], truth),
            }
            if boot_reps:
                pairs = [(xc[i], xr[i]) for i in range(boot_reps)]
                row["bootstrap"] = _bootstrap(pairs, truth, boot_samples, rng, ratio=False)
            rows.append(row)
            if n_c == n_r:
                _, low, high, _ = welch_arrays([xr], [1.0], CONFIDENCE)
                row = {"quantity": "mean", "scenario": name + " (R)", "n": (n_r,), ri.WELCH: _covered(low, high, r[1])}
                if boot_reps:
                    row["bootstrap"] = _bootstrap(
                        [(None, xr[i]) for i in range(boot_reps)], r[1], boot_samples, rng, False
                    )
                rows.append(row)
    return rows


def rate_coverage(reps: int, boot_reps: int, boot_samples: int, seed: int, sizes=SIZES) -> list[dict]:
    rows = []
    for si, (name, (kind, lam_c, lam_r)) in enumerate(RATE_SCENARIOS.items()):
        for n_c, n_r in sizes:
            rng = np.random.default_rng([seed, 2, si, n_c, n_r])
            yc, ec = draw_counts(kind, lam_c, (reps, n_c), rng)
            yr, er = draw_counts(kind, lam_r, (reps, n_r), rng)
            truth = lam_r - lam_c
            row = {"quantity": "rate difference", "scenario": name, "n": (n_c, n_r)}
            row[ri.RATIO_T] = _covered(*ri.ratio_t_difference_arrays(yr, er, yc, ec, CONFIDENCE), truth)
            row[RULE] = _covered(*ri.ratio_t_difference_arrays(yr, er, yc, ec, CONFIDENCE, rule=True), truth)
            row[ri.QUASI_SCORE] = _covered(*ri.quasi_score_difference_arrays(yr, er, yc, ec, CONFIDENCE), truth)
            if boot_reps:
                pairs = [((yc[i], ec[i]), (yr[i], er[i])) for i in range(boot_reps)]
                row["bootstrap"] = _bootstrap(pairs, truth, boot_samples, rng, ratio=True)
            rows.append(row)
            if n_c == n_r and name != "NB 2 vs 2/km":
                for lam, y, e, side in ((lam_c, yc, ec, "C"), (lam_r, yr, er, "R")):
                    row = {"quantity": "rate", "scenario": f"{name} ({side})", "n": (n_c,)}
                    row[ri.GARWOOD] = _covered(*ri.garwood_arrays(y, e, CONFIDENCE), lam)
                    row[ri.RATIO_T] = _covered(*ri.ratio_t_arrays(y, e, CONFIDENCE), lam)
                    row[ri.QUASI_SCORE] = _covered(*ri.quasi_score_arrays(y, e, CONFIDENCE), lam)
                    if boot_reps:
                        pairs = [(None, (y[i], e[i])) for i in range(boot_reps)]
                        row["bootstrap"] = _bootstrap(pairs, lam, boot_samples, rng, ratio=True)
                    rows.append(row)
    return rows


METHODS = (ri.WELCH, ri.GARWOOD, ri.RATIO_T, ri.QUASI_SCORE, RULE, "bootstrap")


def table(rows: list[dict]) -> str:
    lines = [f"{'quantity':16} {'scenario':26} {'n':>7} " + " ".join(f"{m:>11}" for m in METHODS)]
    for row in rows:
        n = " vs ".join(map(str, row["n"]))
        cells = " ".join(f"{row[m]:10.1f}%" if m in row else f"{'':>11}" for m in METHODS)
        lines.append(f"{row['quantity']:16} {row['scenario']:26} {n:>7} {cells}")
    return "\n".join(lines)


def spans(rows: list[dict], held_out: bool = False) -> dict:
    """Per (quantity, smaller n, larger n), method → (lowest, highest) coverage over the scenarios
    used to choose the rule, or (``held_out``) over the held-out ones only."""
    spans: dict = {}
    for row in rows:
        if row["scenario"].startswith(HELD_OUT) != held_out:
            continue
        key = (row["quantity"], min(row["n"]), max(row["n"]))
        for m in METHODS:
            if m in row and m != "bootstrap":
                low, high = spans.setdefault(key, {}).get(m, (101.0, -1.0))
                spans[key][m] = (min(low, row[m]), max(high, row[m]))
    return spans


def chosen(rows: list[dict], tolerance: float = 2.0) -> dict:
    """Per quantity and run counts, method → its (lowest, highest) coverage over the tuning
    scenarios, for the methods within ``tolerance`` points of 95 % in every one (the criterion)."""
    ok = 95.0 - tolerance, 95.0 + tolerance
    return {k: {m: s for m, s in v.items() if ok[0] <= s[0] and s[1] <= ok[1]} for k, v in spans(rows).items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=20000)
    parser.add_argument("--bootstrap-reps", type=int, default=2000)
    parser.add_argument("--bootstrap-samples", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=20240)
    args = parser.parse_args()
    rows = mean_coverage(args.reps, args.bootstrap_reps, args.bootstrap_samples, args.seed)
    rows += rate_coverage(args.reps, args.bootstrap_reps, args.bootstrap_samples, args.seed)
    print(
        f"nominal 95 %; {args.reps} replicates ({args.bootstrap_reps} for the bootstrap, "
        f"{args.bootstrap_samples} resamples); seed {args.seed}"
    )
    print(table(rows))
    print()
    print("within 2 points of 95 % in every tuning scenario (coverage range over them):")
    for (quantity, small, large), methods in chosen(rows).items():
        text = ", ".join(f"{m} {lo:.1f}–{hi:.1f} %" for m, (lo, hi) in sorted(methods.items())) or "none"
        print(f"  {quantity:16} {small} vs {large}: {text}")
    print("held-out scenarios (not used to choose the rule):")
    for (quantity, small, large), methods in spans(rows, held_out=True).items():
        text = ", ".join(f"{m} {lo:.1f}–{hi:.1f} %" for m, (lo, hi) in sorted(methods.items()))
        print(f"  {quantity:16} {small} vs {large}: {text}")


if __name__ == "__main__":
    main()
