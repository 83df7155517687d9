"""A linear mixed model on the per-minute means: the conditions' effects with the runs' clustering
modelled rather than ignored.

``value ~ fixed effects + (1 | run)``, fitted by REML with statsmodels ``MixedLM`` (optimiser:
:data:`FIT_METHODS`): one random
intercept per run, so the minutes of a run share its offset. The fixed effects are treatment-coded
against the first level present in the study's order: ``condition`` (``condition[T.DN]``: DN − DC)
or ``method_style``, method × style (``method[T.feedback]``, ``style[T.risky]`` and their products;
a cell without runs — there is no MN — leaves its product out). The intraclass correlation
``var_run / (var_run + var_residual)`` says how much of the minute-to-minute variation is between
runs: near 0 the minutes of a run behave like independent draws; near 1 a run is one observation
however many minutes it has.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

from mad_data.evaluate.conditions import METHODS, STYLES, condition_order, method_of, style_of
from mad_data.evaluate.options import EvaluateSection
from mad_data.evaluate.units import MEAN_METRICS

#: optimisers tried in turn: Powell first, as it converges where the gradient methods stop at a
#: variance near zero (runs that barely differ: the boundary of the parameter space)
FIT_METHODS = ["powell", "lbfgs"]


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


def fit_random_intercept(y: np.ndarray, exog: np.ndarray, names: list[str], groups: np.ndarray, confidence: float):
    """REML fit of ``y ~ exog + (1 | groups)``: (result, warnings raised while fitting)."""
    from statsmodels.regression.mixed_linear_model import MixedLM

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = MixedLM(y, pd.DataFrame(exog, columns=names), groups=groups)
        result = model.fit(reml=True, method=FIT_METHODS)
    return result, sorted({str(w.message).splitlines()[0] for w in caught})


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
    try:
        result, caught = fit_random_intercept(
            rows[column].to_numpy(dtype=np.float64), exog, names, rows["run_id"].to_numpy(), confidence
        )
    except (np.linalg.LinAlgError, ValueError) as exc:
        return _empty(metric, fixed, n_minutes, n_runs, f"the model could not be fitted: {exc}")
    var_run, var_residual = float(np.asarray(result.cov_re)[0, 0]), float(result.scale)
    interval = np.asarray(result.conf_int(alpha=1 - confidence))
    params, bse, pvalues = (np.asarray(v) for v in (result.fe_params, result.bse_fe, result.pvalues))
    effects = [
        {
            "term": name,
            "estimate": float(params[i]),
            "se": float(bse[i]),
            "ci_low": float(interval[i, 0]),
            "ci_high": float(interval[i, 1]),
            "p_value": float(pvalues[i]),
        }
        for i, name in enumerate(names)
    ]
    total = var_run + var_residual
    return {
        "metric": metric,
        "column": column,
        "fixed": fixed,
        "reference": reference,
        "n_minutes": n_minutes,
        "n_runs": n_runs,
        "converged": bool(result.converged),
        "var_run": var_run,
        "var_residual": var_residual,
        "icc": var_run / total if total > 0 else None,
        "effects": effects,
        "note": "; ".join(caught) or None,
    }


def mixed_models(minutes: pd.DataFrame, codes: list[str], options: EvaluateSection) -> list[dict]:
    """One model per per-sample metric (speed, throttle, brake); none with ``mixed_model = "none"``."""
    if options.mixed_model == "none":
        return []
    present = minutes[minutes["condition"].isin(codes)] if not minutes.empty else minutes
    return [mixed_model(present, metric, options.mixed_model, options.confidence) for metric in MEAN_METRICS]
