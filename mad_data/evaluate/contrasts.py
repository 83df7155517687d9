"""The paper's claims as planned contrasts, tested at the run counts a study has (2–5 a condition).

The design is method × style. Per metric, the primary family is

- each method's separation of the styles, ``XR − XC``;
- the differences between methods' separations (the method × style interaction), in the order of
  the claim "multi-alignment separates the styles most, demonstrations least":
  ``(MR − MC) − (FR − FC)``, ``(MR − MC) − (DR − DC)``, ``(FR − FC) − (DR − DC)``;

each a linear contrast ``L = Σ w_i ȳ_i`` of the conditions' means of the unit's values (one per run
by default), tested with the Welch–Satterthwaite t:

- ``se² = Σ w_i² s_i² / n_i`` (``s_i²``: sample variance, n − 1),
- ``df = se⁴ / Σ (w_i² s_i² / n_i)² / (n_i − 1)``,
- ``t = L / se``, two-sided ``p = 2 P(T_df > |t|)``, interval ``L ± t_{(1 + level) / 2, df} · se``;

for two conditions with weights (1, −1) this is ``scipy.stats.ttest_ind(equal_var=False)``. The
family of a metric is Holm-adjusted. Its normal-theory validity at n = 2–5 a group does not rest
on asymptotics (the t reference is exact for one group; Satterthwaite's df is the standard small-
sample approximation for several, its coverage checked by simulation in the tests).

Separations are signed in the direction the styles should differ (:data:`EXPECTED_SIGN`: risky is
faster, presses the throttle more, the brake less, collides more), so "separates more" means a
larger separation in that direction, not a larger magnitude in any direction.

The minimum detectable effect (MDE) of a comparison is the smallest true |L| that a two-sided
level-alpha t test detects with probability ``power``, holding se and df at the observed values:
the δ with ``P(|T'| > t_{1 − α/2, df}) = power``, ``T'`` noncentral t with ``df`` degrees of freedom
and noncentrality ``δ / se``. For two groups of n with equal SDs s, df = 2n − 2 and se = s√(2/n), so
δ / s is the effect size statsmodels' ``TTestIndPower.solve_power`` gives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from mad_data.stats import holm

#: the direction risky − cautious should have on each metric (the study's description of the styles)
EXPECTED_SIGN = {
    "speed": 1,
    "throttle": 1,
    "brake": -1,
    "collisions_per_km_study": 1,
    "collisions_per_km_binned_minutes": 1,
}
#: the claim's order, most separation first
CLAIM_ORDER = ("M", "F", "D")
METHOD_NAMES = {"D": "demonstrations", "F": "feedback", "M": "multi-alignment"}
CLAIM = "multi-alignment separates the styles most, demonstrations least"
#: the power at which the minimum detectable effect is stated
POWER = 0.8


@dataclass(frozen=True)
class Welch:
    estimate: float
    se: float
    df: float
    t: float
    p_value: float
    ci_low: float
    ci_high: float


def welch_arrays(means, variances, ns, weights):
    """Vectorised terms over the last axis (the groups): estimate, se and Satterthwaite df of
    ``Σ w ȳ``; any leading axes broadcast (used by the coverage simulation in the tests)."""
    means, variances, ns, weights = (np.asarray(a, dtype=np.float64) for a in (means, variances, ns, weights))
    parts = weights**2 * variances / ns
    se2 = parts.sum(axis=-1)
    denominator = (parts**2 / (ns - 1.0)).sum(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        df = se2**2 / denominator
    return (weights * means).sum(axis=-1), np.sqrt(se2), df


def linear_contrast(groups: list[np.ndarray], weights: list[float], level: float) -> Welch | None:
    """The Welch–Satterthwaite t of ``Σ w_i mean(groups[i])`` (see the module docstring); None
    when a group has fewer than 2 values or every weighted group has no spread (se = 0)."""
    groups = [np.asarray(g, dtype=np.float64) for g in groups]
    if any(g.size < 2 for g in groups):
        return None
    estimate, se, df = welch_arrays(
        [g.mean() for g in groups], [g.var(ddof=1) for g in groups], [g.size for g in groups], weights
    )
    estimate, se, df = float(estimate), float(se), float(df)
    if not se > 0:
        return None
    t = estimate / se
    half = float(stats.t.ppf((1.0 + level) / 2.0, df)) * se
    return Welch(estimate, se, df, t, float(2.0 * stats.t.sf(abs(t), df)), estimate - half, estimate + half)


def mde(se: float, df: float, alpha: float, power: float = POWER) -> float:
    """The minimum detectable |L| of a two-sided level-``alpha`` t test with ``df`` and ``se``
    at ``power`` (module docstring): solved on the noncentral t, not the normal shortcut."""
    critical = float(stats.t.ppf(1.0 - alpha / 2.0, df))

    def shortfall(noncentrality: float) -> float:
        # the lower tail as the upper tail of −T' (scipy's nct.cdf gives NaN far in its lower tail)
        lower = float(stats.nct.sf(critical, df, -noncentrality))
        reject = float(stats.nct.sf(critical, df, noncentrality)) + (lower if np.isfinite(lower) else 0.0)
        return reject - power

    # power grows with the noncentrality; the normal shortcut (z_{1−α/2} + z_power) is below the root
    high = critical + float(stats.t.ppf(power, df)) + 1.0
    while shortfall(high) < 0:
        high *= 2.0
    return float(optimize.brentq(shortfall, 0.0, high, xtol=1e-12)) * se


def _sign(method: str) -> tuple[dict[str, int], str]:
    return {method + "R": 1, method + "C": -1}, f"{method}R − {method}C"


def _definitions(codes: list[str], metric: str) -> list[tuple[str, str, list[str], dict[str, float]]]:
    """(kind, name, methods, weights) of the family of ``metric`` that the conditions present allow."""
    have = [m for m in CLAIM_ORDER if m + "C" in codes and m + "R" in codes]
    out = []
    for m in have:
        weights, name = _sign(m)
        out.append(("separation", name, [METHOD_NAMES[m]], weights))
    for i, first in enumerate(have):
        for second in have[i + 1 :]:
            (w1, n1), (w2, n2) = _sign(first), _sign(second)
            weights = {**w1, **{k: -v for k, v in w2.items()}}
            out.append(("interaction", f"({n1}) − ({n2})", [METHOD_NAMES[first], METHOD_NAMES[second]], weights))
    return out


def _finding(significant: bool | None, estimate: float | None, expected: int) -> str:
    if not significant or estimate is None or estimate == 0:
        return "undetermined"
    return "expected" if (estimate > 0) == (expected > 0) else "opposite"


def planned_contrasts(units, codes: list[str], alpha: float, level: float) -> dict:
    """The primary family per metric of ``units.test_metrics`` (see the module docstring), with
    Holm over each metric's family, and the verdict on the paper's claim per metric."""
    contrasts, claims = [], []
    for metric in units.test_metrics:
        expected = EXPECTED_SIGN.get(metric, 1)
        rows = []
        for kind, name, methods, weights in _definitions(codes, metric):
            groups = {code: units.values(code, metric) for code in weights}
            # signed so that a positive estimate is a separation in the expected direction
            signed = {code: w * expected for code, w in weights.items()}
            fit = linear_contrast(list(groups.values()), list(signed.values()), level)
            record = {
                "metric": metric,
                "unit": units.unit,
                "kind": kind,
                "contrast": name if expected > 0 else f"−[{name}]",
                "methods": methods,
                "weights": {code: float(w) for code, w in signed.items()},
                "n": {code: int(v.size) for code, v in groups.items()},
                "expected_sign": expected,
                "estimate": None,
                "se": None,
                "df": None,
                "t_statistic": None,
                "p_value": None,
                "ci_low": None,
                "ci_high": None,
                "confidence": level,
                "mde": None,
                "note": None,
            }
            if fit is None:
                small = [c for c, v in groups.items() if v.size < 2]
                record["note"] = (
                    f"fewer than 2 {units.unit}s in {', '.join(small)}: no variance to test with"
                    if small
                    else "no spread in any of its conditions: the t is undefined"
                )
                record["estimate"] = (
                    float(sum(w * groups[c].mean() for c, w in signed.items()))
                    if all(v.size for v in groups.values())
                    else None
                )
            else:
                record.update(
                    estimate=fit.estimate,
                    se=fit.se,
                    df=fit.df,
                    t_statistic=fit.t,
                    p_value=fit.p_value,
                    ci_low=fit.ci_low,
                    ci_high=fit.ci_high,
                    mde=mde(fit.se, fit.df, alpha),
                )
            rows.append(record)
        for row, adjusted in zip(rows, holm([r["p_value"] for r in rows]), strict=True):
            row["p_holm"] = adjusted
            row["significant"] = None if adjusted is None else bool(adjusted < alpha)
            # signed: "expected" is a positive estimate, whatever the metric's natural direction
            row["finding"] = _finding(row["significant"], row["estimate"], 1)
        contrasts.extend(rows)
        claims.append(_claim(metric, units.unit, [r for r in rows if r["kind"] == "interaction"], alpha))
    verdicts = {c["verdict"] for c in claims}
    overall = "refuted" if "refuted" in verdicts else "supported" if verdicts == {"supported"} else "undetermined"
    return {
        "claim": CLAIM,
        "test": "Welch–Satterthwaite t of the linear contrast of the conditions' means",
        "family": "per metric: the methods' separations and their differences, Holm-adjusted",
        "alpha": alpha,
        "confidence": level,
        "power": POWER,
        "verdict": overall,
        "contrasts": contrasts,
        "claims": claims,
    }


def _claim(metric: str, unit: str, interactions: list[dict], alpha: float) -> dict:
    record = {"metric": metric, "unit": unit, "statement": CLAIM, "verdict": "undetermined", "reason": ""}
    if len(interactions) < 3:
        record["reason"] = "the claim needs all three methods with cautious and risky conditions"
        return record
    parts = [
        f"{r['contrast']} = {r['estimate']:+.3g}"
        + (
            f" [{r['ci_low']:.3g}, {r['ci_high']:.3g}], Holm p = {r['p_holm']:.3g}"
            if r["p_holm"] is not None
            else f" ({r['note']})"
        )
        if r["estimate"] is not None
        else f"{r['contrast']}: {r['note']}"
        for r in interactions
    ]
    findings = [r["finding"] for r in interactions]
    if "opposite" in findings:
        record["verdict"] = "refuted"
        lead = "a method's separation is significantly the other way round"
    elif all(f == "expected" for f in findings):
        record["verdict"] = "supported"
        lead = f"every difference of separations is in the claimed direction at alpha = {alpha:g} after Holm"
    else:
        lead = f"not every difference of separations reaches alpha = {alpha:g} after Holm"
    record["reason"] = f"{lead}: " + "; ".join(parts)
    return record


def effect_versus(x: np.ndarray, y: np.ndarray, alpha: float) -> dict:
    """``mean(x) − mean(y)`` with its (1 − alpha) Welch interval, p and df, and the design's
    minimum detectable effect at :data:`POWER`; the effect and MDE also as % of ``mean(y)``."""
    base = float(y.mean()) if y.size else None
    out = {"effect": None, "effect_pct": None, "ci_low": None, "ci_high": None, "p": None, "df": None}
    out.update(mde=None, mde_pct=None)
    if not x.size or not y.size:
        return out
    out["effect"] = float(x.mean()) - base
    fit = linear_contrast([x, y], [1.0, -1.0], 1.0 - alpha)
    if fit is not None:
        out.update(ci_low=fit.ci_low, ci_high=fit.ci_high, p=fit.p_value, df=fit.df, mde=mde(fit.se, fit.df, alpha))
    if base:
        out["effect_pct"] = out["effect"] / abs(base) * 100.0
        if out["mde"] is not None:
            out["mde_pct"] = out["mde"] / abs(base) * 100.0
    return out
