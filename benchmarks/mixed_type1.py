"""Type I error of the mixed model's condition contrasts at small run counts (issue 23, point 3).

Data without any condition effect: 4 conditions, ``--runs`` runs a condition of ``--minutes``
per-minute means, a run offset of variance ICC and minute noise of variance 1 − ICC. Each data
set is fitted by :func:`mad_data.evaluate.mixed.fit_random_intercept` and the first contrast
(DN − DC) tested at alpha 0.05 twice: t on the between-within df (what the toolkit reports) and
the normal z (what it reported before). Prints the rejection rates and the share of fits with
the run variance at its boundary; docs/evaluate.md quotes them.

    python benchmarks/mixed_type1.py [--simulations 1000] [--seed 1]
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd
from scipy import stats

from mad_data.evaluate.mixed import between_within_df, design, fit_random_intercept

CODES = ("DC", "DN", "DR", "FC")


def rates(icc: float, runs: int, minutes: int, simulations: int, rng: np.random.Generator) -> tuple[float, ...]:
    run_ids = np.repeat([f"{c}/{k}" for c in CODES for k in range(runs)], minutes)
    frame = pd.DataFrame({"run_id": run_ids, "condition": [r.split("/")[0] for r in run_ids]})
    exog, _, _ = design(frame, "condition")
    df = between_within_df(exog, run_ids)[1]
    reject_t = reject_z = boundary = 0
    for _ in range(simulations):
        offsets = np.repeat(rng.normal(0, np.sqrt(icc), len(CODES) * runs), minutes)
        fit = fit_random_intercept(offsets + rng.normal(0, np.sqrt(1 - icc), run_ids.size), exog, run_ids)
        t = abs(fit.fe_params[1] / fit.bse_fe[1])
        reject_t += 2 * stats.t.sf(t, df) < 0.05
        reject_z += 2 * stats.norm.sf(t) < 0.05
        boundary += fit.on_boundary
    return reject_z / simulations, reject_t / simulations, boundary / simulations


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--simulations", type=int, default=1000)
    parser.add_argument("--minutes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    print("| true ICC | runs a condition | normal z | t, between-within df | boundary fits |")
    print("| --- | --- | --- | --- | --- |")
    for icc in (0.0, 0.1, 0.3, 0.7):
        for runs in (2, 3, 5):
            z, t, boundary = rates(icc, runs, args.minutes, args.simulations, rng)
            print(f"| {icc} | {runs} | {z:.3f} | {t:.3f} | {boundary:.3f} |")


if __name__ == "__main__":
    main()
