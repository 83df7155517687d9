"""A linear mixed model on the per-minute means: the conditions' effects with the runs' clustering
modelled rather than ignored.

``value ~ fixed effects + (1 | run)``, fitted by REML (:func:`fit_random_intercept`, vectorised
over the runs, so a fleet of 100,000 runs fits in a second; the tests compare it with statsmodels'
``MixedLM``): one random intercept per run, so the minutes of a run share its offset. The fixed effects are treatment-coded
against the first level present in the study's order: ``condition`` (``condition[T.DN]``: DN − DC)
or ``method_style``, method × style (``method[T.feedback]``, ``style[T.risky]`` and their products;
a cell without runs — there is no MN — leaves its product out). The intraclass correlation
``var_run / (var_run + var_residual)`` estimates how much of the minute-to-minute variation is
between runs.

Inference (:func:`contrast_tests`): every fixed effect here is constant within a run (a run has
one condition), so what the data know about it comes from the runs, not the minutes. Each effect is
tested with t on the **between-within (containment) degrees of freedom**, n_runs − rank(X), the
df of the same contrast in a one-way analysis of the run means (23 runs − 8 conditions = 15 on the
sample); for a balanced design with the run variance inside its range the t equals that ANOVA's t
exactly (the tests check it with statsmodels), and Satterthwaite's df is the same runs − conditions.
Where the two differ (unbalanced runs, the boundary), containment was chosen: Satterthwaite's df rests on the
asymptotic covariance of the variance estimates, poorly estimated from 2–5 runs a condition and
undefined for an estimate at its boundary 0 — held fixed there, the run variance counts as known
and the df become the minutes' n − p, the pseudo-replication the model exists to avoid; and
estimates at 0 are common at these run counts whatever the true clustering. Holm's step-down
adjustment runs over the family of a metric's contrasts (every term but the intercept). A fit with the run variance at 0 is flagged
``boundary``: it cannot say whether the minutes cluster by run.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from mad_data.core.conditions import METHODS, STYLES, condition_order, method_of, style_of
from mad_data.core.options.evaluate import EvaluateSection
from mad_data.evaluate.units import MEAN_METRICS


def design(frame: pd.DataFrame, fixed: str) -> tuple[np.ndarray, list[str], str]:
    """The fixed-effects design of ``frame`` (a ``condition`` column): the matrix, its column
    names and the reference level. Columns that are all zero or linearly dependent on the ones
    before them (an empty cell of method × style) are left out."""
    codes = sorted(frame["condition"].unique(), key=condition_order)
    columns: list[tuple[str, np.ndarray]] = [("Intercept", np.ones(len(frame)))]
    if fixed == "condition":
        reference = codes[0]
        for code in codes[1:]:
            columns.append((f"condition[T.{code}]", (frame["condition"] == code).to_numpy(dtype=np.float64)))
    else:
        method = frame["condition"].map(method_of)
        style = frame["condition"].map(style_of)
        methods = [m for m in METHODS.values() if (method == m).any()]
        styles = [s for s in STYLES.values() if (style == s).any()]
        reference = f"{methods[0]}, {styles[0]}"
        m_cols = [(f"method[T.{m}]", (method == m).to_numpy(dtype=np.float64)) for m in methods[1:]]
        s_cols = [(f"style[T.{s}]", (style == s).to_numpy(dtype=np.float64)) for s in styles[1:]]
        columns += m_cols + s_cols
        columns += [(f"{mn}:{sn}", mv * sv) for mn, mv in m_cols for sn, sv in s_cols]
    kept: list[tuple[str, np.ndarray]] = []
    for name, values in columns:
        candidate = np.column_stack([v for _, v in kept] + [values])
        if values.any() and np.linalg.matrix_rank(candidate) == candidate.shape[1]:
            kept.append((name, values))
    return np.column_stack([v for _, v in kept]), [n for n, _ in kept], reference


@dataclass
class RandomInterceptFit:
    """A REML fit of ``y ~ X + (1 | group)``."""

    fe_params: np.ndarray  # the fixed effects
    bse_fe: np.ndarray  # their standard errors (sqrt of the diagonal of var_residual · A⁻¹)
    var_run: float  # the random intercept's variance
    scale: float  # the residual variance
    converged: bool
    on_boundary: bool  # the runs' variance is 0 at the optimum

    def pvalues(self, df: float) -> np.ndarray:
        """Two-sided p of each fixed effect from t with ``df`` degrees of freedom."""
        from scipy import stats

        return 2 * stats.t.sf(np.abs(self.fe_params / self.bse_fe), df)

    def conf_int(self, confidence: float, df: float) -> np.ndarray:
        """Intervals at ``confidence`` from the t quantile with ``df`` degrees of freedom."""
        from scipy import stats

        q = stats.t.ppf(0.5 + confidence / 2, df)
        return np.column_stack([self.fe_params - q * self.bse_fe, self.fe_params + q * self.bse_fe])


def fit_random_intercept(y: np.ndarray, exog: np.ndarray, groups: np.ndarray) -> RandomInterceptFit:
    """REML fit of ``y ~ exog + (1 | groups)``, vectorised over the groups.

    With λ = var_run / var_residual, a group of n rows has covariance var_residual · (I + λ·11ᵀ),
    whose inverse is I − c·11ᵀ with c = λ / (1 + nλ) and whose log-determinant is log(1 + nλ);
    so every quantity the restricted likelihood needs is a sum over groups of the rows' sums
    (Xᵀ1, Σy) weighted by c, and each evaluation costs O(groups · p²) whatever the groups'
    sizes. The profile over var_residual leaves one parameter, the intraclass correlation
    λ / (1 + λ) ∈ [0, 1), maximised by bounded Brent; 0 (no clustering) is checked as well.
    The fixed effects' covariance is var_residual · A⁻¹, A = Σ XᵢᵀWᵢ⁻¹Xᵢ, as in statsmodels'
    ``MixedLM`` (which the tests compare against)."""
    from scipy import optimize

    _, index, sizes = np.unique(groups, return_inverse=True, return_counts=True)
    n, p = exog.shape
    sums_x = np.zeros((sizes.size, p))
    np.add.at(sums_x, index, exog)
    sums_y = np.bincount(index, weights=y, minlength=sizes.size)
    xtx, xty, yty = exog.T @ exog, exog.T @ y, float(y @ y)
    dof = n - p

    def solve(icc: float):
        lam = icc / (1.0 - icc)
        c = lam / (1.0 + sizes * lam)
        a = xtx - (sums_x * c[:, None]).T @ sums_x
        b = xty - sums_x.T @ (c * sums_y)
        beta = np.linalg.solve(a, b)
        residual = yty - float(c @ sums_y**2) - float(b @ beta)
        return lam, a, beta, residual

    def objective(icc: float) -> float:  # −2 × the restricted log-likelihood, up to a constant
        lam, a, _, residual = solve(icc)
        if residual <= 0:
            return np.inf
        logdet_a = np.linalg.slogdet(a)[1]
        return dof * np.log(residual / dof) + float(np.log1p(sizes * lam).sum()) + logdet_a

    found = optimize.minimize_scalar(objective, bounds=(0.0, 1.0 - 1e-9), method="bounded", options={"xatol": 1e-12})
    icc, converged = float(found.x), bool(found.success)
    if objective(0.0) <= objective(icc):
        icc = 0.0
    lam, a, beta, residual = solve(icc)
    scale = residual / dof
    se = np.sqrt(np.diag(np.linalg.inv(a)) * scale)
    return RandomInterceptFit(beta, se, lam * scale, scale, converged, icc == 0.0)


def between_within_df(exog: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """The between-within (containment) degrees of freedom of each column of ``exog``.

    A column constant within every group (a run-level factor such as the condition) gets
    groups − rank of those columns; one that varies within a group gets
    rows − groups − the rank the within-group columns add. Here every column is run-level."""
    _, index, sizes = np.unique(groups, return_inverse=True, return_counts=True)
    low = np.full((sizes.size, exog.shape[1]), np.inf)
    high = np.full((sizes.size, exog.shape[1]), -np.inf)
    np.minimum.at(low, index, exog)
    np.maximum.at(high, index, exog)
    between = np.all(low == high, axis=0)
    rank_between = np.linalg.matrix_rank(exog[:, between]) if between.any() else 0
    rank_all = np.linalg.matrix_rank(exog)
    return np.where(
        between, float(sizes.size - rank_between), float(exog.shape[0] - sizes.size - (rank_all - rank_between))
    )


def contrast_tests(fit: RandomInterceptFit, names: list[str], df: np.ndarray, confidence: float) -> list[dict]:
    """Each fixed effect with t, its df, the interval and two-sided p from t with that df, and
    Holm's adjustment over the family of contrasts (every term but the intercept)."""
    from mad_data.stats import holm

    t = fit.fe_params / fit.bse_fe
    rows: list[dict[str, Any]] = []
    for i, name in enumerate(names):
        interval = fit.conf_int(confidence, df[i])[i]
        rows.append(
            {
                "term": name,
                "estimate": float(fit.fe_params[i]),
                "se": float(fit.bse_fe[i]),
                "t": float(t[i]),
                "df": float(df[i]),
                "ci_low": float(interval[0]),
                "ci_high": float(interval[1]),
                "p_value": float(fit.pvalues(df[i])[i]),
            }
        )
    adjusted = holm([None if r["term"] == "Intercept" else r["p_value"] for r in rows])
    for row, p_holm in zip(rows, adjusted, strict=True):
        row["p_holm"] = p_holm
    return rows


#: what the records say about the inference
DF_METHOD = "between-within"
FAMILY = "Holm over the metric's contrasts (every term but the intercept)"
BOUNDARY_NOTE = (
    "the run variance is estimated at its boundary (0): the model cannot say whether the minutes "
    "cluster by run, and the inference falls back on the between-run df ({df:g})"
)


def _empty(metric: str, fixed: str, n_minutes: int, n_runs: int, note: str) -> dict:
    return {
        "metric": metric,
        "column": MEAN_METRICS[metric],
        "fixed": fixed,
        "reference": None,
        "n_minutes": n_minutes,
        "n_runs": n_runs,
        "converged": None,
        "var_run": None,
        "var_residual": None,
        "icc": None,
        "boundary": None,
        "df_method": DF_METHOD,
        "family": FAMILY,
        "n_contrasts": 0,
        "effects": [],
        "note": note,
    }


def mixed_model(minutes: pd.DataFrame, metric: str, fixed: str, confidence: float) -> dict:
    """The mixed model of one metric's per-minute means (see the module docstring)."""
    column = MEAN_METRICS[metric]
    rows = minutes[(minutes["moving_samples"] > 0) & minutes[column].notna()] if not minutes.empty else minutes
    n_minutes, n_runs = len(rows), int(rows["run_id"].nunique()) if len(rows) else 0
    if n_runs < 2 or rows["condition"].nunique() < 1:
        return _empty(metric, fixed, n_minutes, n_runs, "fewer than two runs with per-minute means")
    runs_per_condition = rows.groupby("condition")["run_id"].nunique()
    if runs_per_condition.max() < 2:
        return _empty(
            metric, fixed, n_minutes, n_runs, "no condition has two runs: run and condition effects are confounded"
        )
    rows = rows.sort_values(["run_id", "minute"], kind="mergesort").reset_index(drop=True)
    exog, names, reference = design(rows, fixed)
    groups = rows["run_id"].to_numpy()
    df = between_within_df(exog, groups)
    if (df < 1).any():  # unreachable with two runs in a condition; kept so a t with 0 df never runs
        return _empty(metric, fixed, n_minutes, n_runs, "no between-run degrees of freedom are left")
    try:
        result = fit_random_intercept(rows[column].to_numpy(dtype=np.float64), exog, groups)
    except (np.linalg.LinAlgError, ValueError) as exc:
        return _empty(metric, fixed, n_minutes, n_runs, f"the model could not be fitted: {exc}")
    var_run, var_residual = result.var_run, result.scale
    effects = contrast_tests(result, names, df, confidence)
    total = var_run + var_residual
    return {
        "metric": metric,
        "column": column,
        "fixed": fixed,
        "reference": reference,
        "n_minutes": n_minutes,
        "n_runs": n_runs,
        "converged": result.converged,
        "var_run": var_run,
        "var_residual": var_residual,
        "icc": var_run / total if total > 0 else None,
        "boundary": result.on_boundary,
        "df_method": DF_METHOD,
        "family": FAMILY,
        "n_contrasts": len(names) - 1,
        "effects": effects,
        "note": BOUNDARY_NOTE.format(df=float(df[1:].min() if len(df) > 1 else df[0])) if result.on_boundary else None,
    }


def mixed_models(minutes: pd.DataFrame, codes: list[str], options: EvaluateSection) -> list[dict]:
    """One model per per-sample metric (speed, throttle, brake); none with ``mixed_model = "none"``."""
    if options.mixed_model == "none":
        return []
    present = minutes[minutes["condition"].isin(codes)] if not minutes.empty else minutes
    return [mixed_model(present, metric, options.mixed_model, options.confidence) for metric in MEAN_METRICS]
