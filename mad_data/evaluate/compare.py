"""Comparisons between conditions, on per-minute means (one value per run-minute with moving samples).

- Kruskal–Wallis across the conditions, per metric;
- pairwise two-sided Mann–Whitney U for every pair of conditions, Holm-adjusted over the pairs
  of a metric, with Cliff's delta as the effect size;
- per method, the cautious-vs-risky separation (R − C) with a percentile bootstrap interval,
  resampling per-minute rows within each condition (``numpy.random.default_rng`` seeded with
  ``[bootstrap_seed, method, metric]``, so each interval is reproducible on its own);
- the style check: each condition against its method's not-aligned baseline, mirroring the rule
  for human drivers in :mod:`mad_data.labels` (deviation %, a significance decision, the throttle
  rule), so that "MR drives risky" is a measured statement with its reason.
"""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
from scipy import stats

from mad_data.evaluate.conditions import METHODS, condition_order, method_of, style_of
from mad_data.evaluate.options import EvaluateSection
from mad_data.stats import bootstrap_means, bootstrap_ratio, cliffs_delta, holm, percentile_interval

#: metric → per-minute column compared
METRICS = {"speed": "mean_speed_mps", "throttle": "mean_throttle_pct", "brake": "mean_brake_pct"}
#: separation metrics: the three above and the collision rate (Σ collisions / Σ distance of the minutes, per km)
SEPARATION_METRICS = ("speed", "throttle", "brake", "collisions_per_km")


def _values(minutes: pd.DataFrame, code: str, column: str) -> np.ndarray:
    if minutes.empty:
        return np.zeros(0)
    rows = minutes[(minutes["condition"] == code) & (minutes["moving_samples"] > 0)]
    return rows[column].dropna().to_numpy(dtype=np.float64)


def kruskal_wallis(minutes: pd.DataFrame, codes: list[str]) -> list[dict]:
    out = []
    for metric, column in METRICS.items():
        groups = {c: _values(minutes, c, column) for c in codes}
        usable = {c: v for c, v in groups.items() if v.size}
        record = {
            "metric": metric,
            "n": {c: int(v.size) for c, v in groups.items()},
            "statistic": None,
            "p_value": None,
            "note": None,
        }
        if len(usable) < 2:
            record["note"] = "fewer than two conditions with per-minute means"
        elif np.unique(np.concatenate(list(usable.values()))).size == 1:
            record["note"] = "all values are identical"
        else:
            result = stats.kruskal(*usable.values())
            record["statistic"], record["p_value"] = float(result.statistic), float(result.pvalue)
        out.append(record)
    return out


def mann_whitney(x: np.ndarray, y: np.ndarray) -> tuple[float | None, float | None]:
    if x.size == 0 or y.size == 0:
        return None, None
    if np.unique(np.concatenate([x, y])).size == 1:
        return float(x.size * y.size / 2), 1.0
    result = stats.mannwhitneyu(x, y, alternative="two-sided", method="auto")
    return float(result.statistic), float(result.pvalue)


def pairwise(minutes: pd.DataFrame, codes: list[str], alpha: float) -> list[dict]:
    out = []
    for metric, column in METRICS.items():
        rows = []
        for a, b in itertools.combinations(codes, 2):
            x, y = _values(minutes, a, column), _values(minutes, b, column)
            u, p = mann_whitney(x, y)
            rows.append(
                {
                    "metric": metric,
                    "a": a,
                    "b": b,
                    "n_a": int(x.size),
                    "n_b": int(y.size),
                    "median_a": float(np.median(x)) if x.size else None,
                    "median_b": float(np.median(y)) if y.size else None,
                    "u_statistic": u,
                    "p_value": p,
                    "cliffs_delta": cliffs_delta(u, x.size, y.size) if u is not None else None,
                }
            )
        for row, adjusted in zip(rows, holm([r["p_value"] for r in rows])):
            row["p_holm"] = adjusted
            row["significant"] = None if adjusted is None else bool(adjusted < alpha)
        out.extend(rows)
    return out


def _statistic(rows: pd.DataFrame, metric: str) -> float | None:
    if metric == "collisions_per_km":
        distance = rows["distance_m"].sum()
        return float(rows["collisions"].sum() / distance * 1000.0) if distance > 0 else None
    values = rows[METRICS[metric]].dropna()
    return float(values.mean()) if len(values) else None


def _bootstrap(c: pd.DataFrame, r: pd.DataFrame, metric: str, samples: int, rng) -> np.ndarray:
    """Bootstrap distribution of statistic(R) − statistic(C), resampling rows within each."""

    def draws(rows: pd.DataFrame) -> np.ndarray:
        if metric == "collisions_per_km":
            return bootstrap_ratio(
                rows["collisions"].to_numpy(dtype=np.float64),
                rows["distance_m"].to_numpy(dtype=np.float64),
                samples,
                rng,
                scale=1000.0,
            )
        return bootstrap_means(rows[METRICS[metric]].to_numpy(dtype=np.float64), samples, rng)

    return draws(r) - draws(c)


def _rows_for(minutes: pd.DataFrame, code: str, metric: str) -> pd.DataFrame:
    if minutes.empty:
        return minutes
    rows = minutes[minutes["condition"] == code]
    if metric == "collisions_per_km":
        return rows[rows["distance_m"].notna()]
    return rows[(rows["moving_samples"] > 0) & rows[METRICS[metric]].notna()]


def separation(minutes: pd.DataFrame, codes: list[str], options: EvaluateSection) -> list[dict]:
    out = []
    level = options.confidence
    for mi, (letter, method) in enumerate(METHODS.items()):
        for ki, metric in enumerate(SEPARATION_METRICS):
            c_code, r_code = letter + "C", letter + "R"
            if c_code not in codes or r_code not in codes:
                continue
            c, r = _rows_for(minutes, c_code, metric), _rows_for(minutes, r_code, metric)
            record = {
                "method": method,
                "metric": metric,
                "cautious": None,
                "risky": None,
                "difference": None,
                "ci_low": None,
                "ci_high": None,
                "confidence": level,
                "bootstrap_samples": options.bootstrap_samples,
                "seed": options.bootstrap_seed,
                "n_cautious": int(len(c)),
                "n_risky": int(len(r)),
                "rank": None,
            }
            if len(c) and len(r):
                record["cautious"], record["risky"] = _statistic(c, metric), _statistic(r, metric)
                if record["cautious"] is not None and record["risky"] is not None:
                    record["difference"] = record["risky"] - record["cautious"]
                    rng = np.random.default_rng([options.bootstrap_seed, mi, ki])
                    interval = percentile_interval(_bootstrap(c, r, metric, options.bootstrap_samples, rng), level)
                    if interval is not None:
                        record["ci_low"], record["ci_high"] = interval
            out.append(record)
    for metric in SEPARATION_METRICS:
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


def style_check(minutes: pd.DataFrame, conditions: list[dict], options: EvaluateSection) -> list[dict]:
    """Each condition against its method's not-aligned baseline (see the module docstring)."""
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
            "speed_dev_pct": None,
            "throttle_dev_pct": None,
            "brake_dev_pct": None,
            "speed_p": None,
            "throttle_p": None,
            "speed_z": None,
            "throttle_z": None,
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
        for channel, column in (
            ("speed", "mean_speed_mps"),
            ("throttle", "mean_throttle_pct"),
            ("brake", "mean_brake_pct"),
        ):
            record[f"{channel}_dev_pct"] = _dev(
                _pooled_of(by_code, code, column), _pooled_of(by_code, baseline, column)
            )
        decision = {}
        for channel in ("speed", "throttle"):
            column = METRICS[channel]
            x, y = _values(minutes, code, column), _values(minutes, baseline, column)
            if options.style_test == "mannwhitney":
                _, p = mann_whitney(x, y)
                record[f"{channel}_p"] = p
                decision[channel] = None if p is None else p < options.alpha
            else:
                value = _pooled_of(by_code, code, column)
                sd = float(np.std(y, ddof=1)) if y.size > 1 else None
                if value is None or sd is None or sd == 0:
                    decision[channel] = None
                else:
                    z = (value - float(np.mean(y))) / sd
                    record[f"{channel}_z"] = z
                    decision[channel] = abs(z) > options.z_threshold
        record.update(_judge(record, decision, options))
        out.append(record)
    return out


def _describe(record: dict, channel: str, options: EvaluateSection) -> str:
    dev = record[f"{channel}_dev_pct"]
    text = f"{channel} {dev:+.2f} % vs {record['baseline']}"
    if options.style_test == "mannwhitney" and record[f"{channel}_p"] is not None:
        p = record[f"{channel}_p"]
        text += f" (Mann–Whitney p = {p:.3g} {'<' if p < options.alpha else '≥'} {options.alpha:g})"
    elif options.style_test == "z" and record[f"{channel}_z"] is not None:
        z = record[f"{channel}_z"]
        text += f" (z = {z:+.2f}, threshold {options.z_threshold:g})"
    return text


def _judge(record: dict, decision: dict, options: EvaluateSection) -> dict:
    intended = record["intended"]
    speed_dev, throttle_dev = record["speed_dev_pct"], record["throttle_dev_pct"]
    if speed_dev is None or decision.get("speed") is None:
        return {"measured": "undetermined", "agrees": None, "reason": "no speed per-minute means to compare"}
    speed = _describe(record, "speed", options)

    def verdict(measured: str, reason: str) -> dict:
        expected = {"risky": "risky", "cautious": "cautious", "not-aligned": "not-distinguishable"}[intended]
        return {"measured": measured, "agrees": measured == expected, "reason": reason}

    if not decision["speed"] or speed_dev == 0:
        return verdict("not-distinguishable", f"{speed}: not significant")
    side = "risky" if speed_dev > 0 else "cautious"
    if options.throttle_rule == "ignore":
        return verdict(side, speed)
    if throttle_dev is None:
        return verdict("not-distinguishable", f"{speed}; no throttle data")
    throttle = _describe(record, "throttle", options)
    if (throttle_dev > 0) != (side == "risky") or throttle_dev == 0:
        where = "above" if side == "risky" else "below"
        return verdict("not-distinguishable", f"{speed}; {throttle}, not {where} the baseline")
    if options.throttle_rule == "significant" and not decision.get("throttle"):
        return verdict("not-distinguishable", f"{speed}; {throttle}: throttle not significant")
    return verdict(side, f"{speed}; {throttle}")


def compare(minutes: pd.DataFrame, conditions: list[dict], options: EvaluateSection) -> dict:
    codes = [c["condition"] for c in conditions]
    return {
        "metrics": dict(METRICS),
        "kruskal_wallis": kruskal_wallis(minutes, codes),
        "pairwise": pairwise(minutes, codes, options.alpha),
        "separation": separation(minutes, codes, options),
        "style_check": style_check(minutes, conditions, options),
    }
