"""Comparisons between conditions, at the unit of analysis ``comparison_unit``
(:mod:`mad_data.evaluate.units`: one value per run by default; per-minute means as an option
that treats minutes as independent).

- Kruskal–Wallis across the conditions, per metric: at small n (≤ 100 values) a permutation p of H
  (exact enumeration, or seeded Monte Carlo with the number of permutations stated), the χ² p
  beside it, and the smallest p of the method used;
- pairwise two-sided Mann–Whitney U for every pair of conditions (exact without ties; with ties
  the exact permutation distribution of the mid-rank sum, or seeded Monte Carlo beyond
  :data:`~mad_data.permutation.SPLIT_LIMIT` assignments; the method named), Holm-adjusted over
  the pairs of a metric, with Cliff's delta as the effect size and the smallest p (raw and after
  Holm) the test used can reach;
- per method, the cautious-vs-risky separation (R − C) with an interval whose coverage is
  measured at 2–30 runs a side (``benchmarks/interval_coverage.py``): Welch t for the means,
  ratio-t (linearised ratio variances, Welch df) for the collision rate; none, with the reason,
  below 2 runs. The percentile bootstrap it replaces covered 73–87 % at 2–5 runs;
- the style check: each condition against its method's not-aligned baseline, mirroring the rule
  for human drivers in :mod:`mad_data.labels`, with the effect, its Welch interval and the
  design's minimum detectable effect; "undetermined" where the data cannot decide;
- the primary family, the planned contrasts of the paper's claim: :mod:`mad_data.evaluate.contrasts`.

The mixed model on per-minute means is :mod:`mad_data.evaluate.mixed`.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from mad_data.core.conditions import METHODS, condition_order, method_of, style_of
from mad_data.core.options.evaluate import EvaluateSection
from mad_data.evaluate.contrasts import POWER, effect_versus, planned_contrasts
from mad_data.evaluate.mixed import mixed_models
from mad_data.evaluate.units import MEAN_METRICS, Units, units_of
from mad_data.intervals import mean_interval_record
from mad_data.permutation import DEFAULT_SEED
from mad_data.rate_intervals import rate_difference_interval
from mad_data.stats import (
    cliffs_delta,
    holm,
    holm_min_p,
    kruskal_min_p,
    kruskal_wallis_test,
    mann_whitney,
)


def kruskal_wallis(units: Units, codes: list[str], seed: int = DEFAULT_SEED) -> list[dict]:
    """Per metric, Kruskal–Wallis across the conditions with values: a permutation p up to
    :data:`~mad_data.permutation.PERMUTATION_MAX_N` values (exact or seeded Monte Carlo, the
    method named), the χ² p beside it, and the smallest p of the method used."""
    out = []
    for metric in units.test_metrics:
        groups = {c: units.values(c, metric) for c in codes}
        usable = {c: v for c, v in groups.items() if v.size}
        record = {
            "metric": metric,
            "unit": units.unit,
            "n": {c: int(v.size) for c, v in groups.items()},
            "statistic": None,
            "p_value": None,
            "test_method": None,
            "permutations": None,
            "p_chi2": None,
            "p_min": kruskal_min_p([v.size for v in usable.values()]),
            "note": None,
        }
        if len(usable) < 2:
            record["note"] = f"fewer than two conditions with values per {units.unit}"
        elif np.unique(np.concatenate(list(usable.values()))).size == 1:
            record["note"] = "all values are identical"
        else:
            test = kruskal_wallis_test(list(usable.values()), seed=seed)
            record.update(
                statistic=test.statistic,
                p_value=test.p_value,
                test_method=test.method,
                permutations=test.permutations,
                p_chi2=test.p_chi2,
                p_min=test.p_min,
            )
        out.append(record)
    return out


def _reach_note(
    unit: str, n_a: int, n_b: int, p_min, p_holm_min, m: int, alpha: float, method: str | None = None
) -> str | None:
    if p_min is None:
        return None
    test = ""  # exact and asymptotic: the floor depends on the sizes (and ties) alone, as before
    if method == "exact-permutation":
        test = " and these tied values (exact permutation test)"
    elif method is not None and method.startswith("permutation"):
        test = f" (Monte Carlo {method})"
    if p_min >= alpha:
        return f"with {n_a} and {n_b} {unit}s{test} no p below {p_min:.3g} is possible: cannot reach alpha = {alpha:g}"
    if p_holm_min >= alpha:
        return (
            f"after Holm over {m} pairs no adjusted p below {p_holm_min:.3g} is possible: cannot reach "
            f"alpha = {alpha:g}"
        )
    return None


def pairwise(units: Units, codes: list[str], alpha: float, seed: int = DEFAULT_SEED) -> list[dict]:
    out = []
    for metric in units.test_metrics:
        rows = []
        for a, b in itertools.combinations(codes, 2):
            x, y = units.values(a, metric), units.values(b, metric)
            test = mann_whitney(x, y, seed=seed)
            rows.append(
                {
                    "metric": metric,
                    "unit": units.unit,
                    "a": a,
                    "b": b,
                    "n_a": int(x.size),
                    "n_b": int(y.size),
                    "median_a": float(np.median(x)) if x.size else None,
                    "median_b": float(np.median(y)) if y.size else None,
                    "u_statistic": test.u,
                    "p_value": test.p_value,
                    "test_method": test.method,
                    "permutations": test.permutations,
                    "p_min": test.p_min,
                    "cliffs_delta": cliffs_delta(test.u, x.size, y.size) if test.u is not None else None,
                }
            )
        m = sum(r["p_value"] is not None for r in rows)
        for row, adjusted in zip(rows, holm([r["p_value"] for r in rows]), strict=True):
            row["p_holm"] = adjusted
            row["p_holm_min"] = holm_min_p(row["p_min"], m) if adjusted is not None else None
            row["significant"] = None if adjusted is None else bool(adjusted < alpha)
            row["reachable"] = None if row["p_holm_min"] is None else bool(row["p_holm_min"] < alpha)
            row["note"] = _reach_note(
                units.unit, row["n_a"], row["n_b"], row["p_min"], row["p_holm_min"], m, alpha, row["test_method"]
            )
        out.extend(rows)
    return out


def separation_metrics(units: Units) -> tuple[str, ...]:
    return (*MEAN_METRICS, units.rate_metric)


def _statistic(units: Units, code: str, metric: str) -> tuple[float | None, int]:
    """The condition's statistic and its number of observations: the mean of the unit's values,
    or for the rate Σ collisions / Σ distance × 1000 over the unit's rows."""
    if metric == units.rate_metric:
        numerator, denominator = units.rate_rows(code)
        total = denominator.sum()
        return (float(numerator.sum() / total * 1000.0) if total > 0 else None), int(numerator.size)
    values = units.values(code, metric)
    return (float(values.mean()) if values.size else None), int(values.size)


def _interval(units: Units, c_code: str, r_code: str, metric: str, level: float) -> dict:
    """R − C's interval by the rule of :mod:`mad_data.intervals` (means: Welch t) or
    :mod:`mad_data.rate_intervals` (the rate: ratio-t)."""
    if metric == units.rate_metric:
        (y_c, d_c), (y_r, d_r) = units.rate_rows(c_code), units.rate_rows(r_code)
        record = rate_difference_interval(y_r, d_r / 1000.0, y_c, d_c / 1000.0, level)
        return {k: record[k] for k in ("ci_low", "ci_high", "df", "interval_method", "interval_note")}
    return mean_interval_record([units.values(c_code, metric), units.values(r_code, metric)], [-1.0, 1.0], level)


def separation(units: Units, codes: list[str], options: EvaluateSection) -> list[dict]:
    """Per method and metric, risky − cautious with an interval whose coverage is measured in
    ``benchmarks/interval_coverage.py`` (none, with the reason, where no method covers); ``rank``
    orders the methods by |difference| and is not a test."""
    out = []
    level = options.confidence
    metrics = separation_metrics(units)
    for method_letter, method in METHODS.items():
        for metric in metrics:
            c_code, r_code = method_letter + "C", method_letter + "R"
            if c_code not in codes or r_code not in codes:
                continue
            (cautious, n_c), (risky, n_r) = _statistic(units, c_code, metric), _statistic(units, r_code, metric)
            record = {
                "method": method,
                "metric": metric,
                "unit": units.unit,
                "cautious": cautious,
                "risky": risky,
                "difference": None,
                "ci_low": None,
                "ci_high": None,
                "confidence": level,
                "interval_method": None,
                "df": None,
                "interval_note": None,
                "n_cautious": n_c,
                "n_risky": n_r,
                "rank": None,
            }
            if cautious is not None and risky is not None:
                record["difference"] = risky - cautious
                record.update(_interval(units, c_code, r_code, metric, level))
            else:
                record["interval_note"] = "a condition has no values"
            out.append(record)
    for metric in metrics:
        ranked = sorted(
            (r for r in out if r["metric"] == metric and r["difference"] is not None),
            key=lambda r: (-abs(r["difference"]), r["method"]),
        )
        for place, record in enumerate(ranked, 1):
            record["rank"] = place
    return out


def _pooled_of(conditions: dict[str, dict], code: str, column: str) -> float | None:
    record = conditions.get(code)
    return None if record is None else record[column]


def _dev(value, base) -> float | None:
    if value is None or base is None or base == 0:
        return None
    return (value / base - 1.0) * 100.0


#: the channels of the style check, and the fields each gives it
STYLE_CHANNELS = ("speed", "throttle")
_EFFECT_FIELDS = ("effect", "effect_pct", "ci_low", "ci_high", "df", "mde", "mde_pct")


def style_check(units: Units, conditions: list[dict], options: EvaluateSection) -> list[dict]:
    """Each condition against its method's not-aligned baseline (see the module docstring), on
    the values of ``units`` (one per run by default). Every aligned condition gets the difference
    of the unit's means, its (1 − alpha) Welch interval and the design's minimum detectable effect
    (:func:`mad_data.evaluate.contrasts.effect_versus`), whatever ``style_test`` decides with."""
    by_code = {c["condition"]: c for c in conditions}
    out = []
    for code in sorted(by_code, key=condition_order):
        baseline = options.style_baselines[code[0]]
        intended = style_of(code)
        record = {
            "condition": code,
            "method": method_of(code),
            "intended": intended,
            "baseline": baseline,
            "measured": "undetermined",
            "agrees": None,
            "test": options.style_test,
            "unit": units.unit,
            "n": None,
            "n_baseline": None,
            "speed_dev_pct": None,
            "throttle_dev_pct": None,
            "brake_dev_pct": None,
            "speed_p": None,
            "throttle_p": None,
            "p_min": None,
            "speed_z": None,
            "throttle_z": None,
            **{f"{ch}_{f}": None for ch in STYLE_CHANNELS for f in _EFFECT_FIELDS},
            "confidence": 1.0 - options.alpha,
            "power": POWER,
            "margin_pct": options.style_margin_pct,
            "reason": "",
        }
        if code == baseline:
            record.update(measured="baseline", reason=f"{code} is the not-aligned baseline of {method_of(code)}")
            out.append(record)
            continue
        if baseline not in by_code:
            record["reason"] = f"baseline {baseline} has no runs"
            out.append(record)
            continue
        for channel, column in MEAN_METRICS.items():
            record[f"{channel}_dev_pct"] = _dev(
                _pooled_of(by_code, code, column), _pooled_of(by_code, baseline, column)
            )
        decision, within = {}, {}
        for channel in STYLE_CHANNELS:
            x, y = units.values(code, channel), units.values(baseline, channel)
            if channel == "speed":
                record["n"], record["n_baseline"] = int(x.size), int(y.size)
            effect = effect_versus(x, y, options.alpha)
            for name in _EFFECT_FIELDS:
                record[f"{channel}_{name}"] = effect[name]
            # equivalence: the interval excludes every effect of the stated meaningful size
            margin = options.style_margin_pct / 100.0 * abs(float(y.mean())) if y.size else None
            within[channel] = (
                effect["ci_low"] is not None
                and bool(margin)
                and -margin < effect["ci_low"] <= effect["ci_high"] < margin
            )
            if options.style_test == "welch":
                record[f"{channel}_p"] = effect["p"]
                decision[channel] = None if effect["p"] is None else effect["p"] < options.alpha
            elif options.style_test == "mannwhitney":
                test = mann_whitney(x, y, seed=options.bootstrap_seed)
                record[f"{channel}_p"] = test.p_value
                if channel == "speed":
                    record["p_min"] = test.p_min
                decision[channel] = None if test.p_value is None else test.p_value < options.alpha
            else:
                value = _pooled_of(by_code, code, MEAN_METRICS[channel])
                sd = float(np.std(y, ddof=1)) if y.size > 1 else None
                if value is None or sd is None or sd == 0:
                    decision[channel] = None
                else:
                    z = (value - float(np.mean(y))) / sd
                    record[f"{channel}_z"] = z
                    decision[channel] = abs(z) > options.z_threshold
        record.update(_judge(record, decision, within, options))
        out.append(record)
    return out


def _direction(record: dict, channel: str, options: EvaluateSection) -> float | None:
    """The sign the verdict reads: the tested difference of the unit's means for the Welch test,
    the pooled deviation for the others (as the rule for human drivers reads it)."""
    return record[f"{channel}_effect"] if options.style_test == "welch" else record[f"{channel}_dev_pct"]


def _interval_text(record: dict, channel: str) -> str:
    if record[f"{channel}_ci_low"] is None:
        return "no Welch interval (fewer than 2 values or no spread)"
    pct = record[f"{channel}_mde_pct"]
    return (
        f"difference {record[f'{channel}_effect']:+.3g} [{record[f'{channel}_ci_low']:.3g}, "
        f"{record[f'{channel}_ci_high']:.3g}] at {record['confidence'] * 100:.0f} %, smallest effect detectable "
        f"at {record['power'] * 100:.0f} % power {record[f'{channel}_mde']:.3g}"
        + (f" ({pct:.1f} %)" if pct is not None else "")
    )


def _describe(record: dict, channel: str, options: EvaluateSection) -> str:
    if options.style_test == "welch":
        pct = record[f"{channel}_effect_pct"]
        text = (
            f"{channel} {pct:+.2f} % vs {record['baseline']}"
            if pct is not None
            else f"{channel} vs {record['baseline']}"
        )
        if record[f"{channel}_p"] is not None:
            p = record[f"{channel}_p"]
            text += f" (Welch p = {p:.3g} {'<' if p < options.alpha else '≥'} {options.alpha:g}; {_interval_text(record, channel)})"
        return text
    dev = record[f"{channel}_dev_pct"]
    text = f"{channel} {dev:+.2f} % vs {record['baseline']}"
    if options.style_test == "mannwhitney" and record[f"{channel}_p"] is not None:
        p = record[f"{channel}_p"]
        text += f" (Mann–Whitney p = {p:.3g} {'<' if p < options.alpha else '≥'} {options.alpha:g}"
        if channel == "speed" and record["p_min"] is not None and record["p_min"] >= options.alpha:
            text += (
                f"; with {record['n']} and {record['n_baseline']} {record['unit']}s no p below "
                f"{record['p_min']:.3g} is possible"
            )
        text += ")"
    elif options.style_test == "z" and record[f"{channel}_z"] is not None:
        z = record[f"{channel}_z"]
        text += f" (z = {z:+.2f}, threshold {options.z_threshold:g})"
    return text


def _judge(record: dict, decision: dict, within: dict, options: EvaluateSection) -> dict:
    """The verdict. A difference the test cannot show is "not-distinguishable" only where the
    Welch interval excludes ± ``style_margin_pct`` of the baseline's mean; else "undetermined"
    (the data cannot decide, e.g. 3 runs against 3), with ``agrees`` None."""
    intended = record["intended"]
    speed_dir, throttle_dir = _direction(record, "speed", options), _direction(record, "throttle", options)
    if speed_dir is None or decision.get("speed") is None:
        why = f"no speed means per {record['unit']} to compare"
        if speed_dir is not None:
            why = f"speed: {_interval_text(record, 'speed')}; the {options.style_test} test has nothing to test"
        return {"measured": "undetermined", "agrees": None, "reason": why}
    speed = _describe(record, "speed", options)
    margin = f"± {options.style_margin_pct:g} % of {record['baseline']}"

    def verdict(measured: str, reason: str) -> dict:
        if measured == "undetermined":
            return {"measured": measured, "agrees": None, "reason": reason}
        expected = {"risky": "risky", "cautious": "cautious", "not-aligned": "not-distinguishable"}[intended]
        return {"measured": measured, "agrees": measured == expected, "reason": reason}

    def unshown(channel: str, text: str) -> dict:
        if within[channel]:
            return verdict("not-distinguishable", f"{text}: not significant, and the interval lies within {margin}")
        detail = "" if options.style_test == "welch" else f"; {_interval_text(record, channel)}"
        return verdict(
            "undetermined",
            f"{text}: not significant{detail}, but the interval reaches beyond {margin}: the data cannot decide",
        )

    if not decision.get("speed") or speed_dir == 0:
        return unshown("speed", speed)
    side = "risky" if speed_dir > 0 else "cautious"
    if options.throttle_rule == "ignore":
        return verdict(side, speed)
    if throttle_dir is None:
        return verdict("not-distinguishable", f"{speed}; no throttle data")
    throttle = _describe(record, "throttle", options)
    if (throttle_dir > 0) != (side == "risky") or throttle_dir == 0:
        where = "above" if side == "risky" else "below"
        return verdict("not-distinguishable", f"{speed}; {throttle}, not {where} the baseline")
    if options.throttle_rule == "significant" and not decision.get("throttle"):
        return unshown("throttle", f"{speed}; {throttle}: throttle")
    return verdict(side, f"{speed}; {throttle}")


#: what the mixed models read of the per-minute table
_MIXED_COLUMNS = ["run_id", "condition", "minute", "moving_samples", *MEAN_METRICS.values()]


def _mixed_rows(minutes) -> pd.DataFrame:
    """The per-minute rows the mixed models fit: a table held whole as it is; of a fleet's
    spilled table (:class:`mad_data.evaluate.spill.FleetTable`) only the minutes with moving
    samples and the columns the models read, so the rest of a fleet's rows are never held."""
    if isinstance(minutes, pd.DataFrame):
        return minutes
    return minutes.frame(_MIXED_COLUMNS, where=lambda part: part["moving_samples"] > 0)


def compare(runs: Sequence[Mapping], minutes, conditions: list[dict], options: EvaluateSection) -> dict:
    """Every comparison at ``options.comparison_unit``, and the mixed model on the per-minute
    means (``options.mixed_model``). ``minutes``: the per-minute table, held whole or a fleet's
    spilled table (read a condition, or a few columns, at a time)."""
    codes = [c["condition"] for c in conditions]
    units = units_of(options.comparison_unit, runs, minutes)
    return {
        "unit": units.unit,
        "unit_note": units.label,
        "metrics": units.test_metrics,
        "kruskal_wallis": kruskal_wallis(units, codes, seed=options.bootstrap_seed),
        "pairwise": pairwise(units, codes, options.alpha, seed=options.bootstrap_seed),
        "separation": separation(units, codes, options),
        "style_check": style_check(units, conditions, options),
        "contrasts": planned_contrasts(units, codes, options.alpha, options.confidence),
        "mixed_model": mixed_models(
            _mixed_rows(minutes) if options.mixed_model != "none" else pd.DataFrame(), codes, options
        ),
    }
