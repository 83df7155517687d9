"""The correlations of the clip scores (questionnaire 2).

Each participant rates every clip, so the 216 ratings of 27 participants are not 216 independent
observations: a participant who scores everything high adds a correlation between their own
scores that says nothing about the clips. The primary estimate is therefore the repeated-measures
correlation (Bakdash & Marusich 2017: a common slope with one intercept per participant,
:func:`mad_data.stats.rmcorr`), and, because the design crosses participants with the same eight
clips, the same correlation with one intercept per clip as well (:func:`crossed_rmcorr`: the
partial correlation of the two scores given participant and clip dummies). Pearson over all
ratings stays beside them as a secondary figure that treats the ratings as independent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from mad_data.core.options.survey import CLIPS, HumanEvalSection
from mad_data.stats import rmcorr
from mad_data.survey.questionnaires import SCORES

ORDER = ("riskiness", "human_likeness", "intelligence")


@dataclass(frozen=True)
class CrossedCorr:
    r: float | None
    df: int
    p_value: float | None
    ci_low: float | None
    ci_high: float | None
    n: int
    participants: int
    clips: int


def _dummies(labels: np.ndarray) -> np.ndarray | None:
    """One column per level but the first (the intercept carries it)."""
    levels = np.unique(labels)
    return np.column_stack([labels == level for level in levels[1:]]).astype(float) if levels.size > 1 else None


def crossed_rmcorr(subjects, clips, x, y, confidence: float = 0.95) -> CrossedCorr:
    """The correlation of ``x`` and ``y`` within participant and within clip: the partial
    correlation given one dummy per participant and one per clip (least squares, so an unbalanced
    design is handled exactly). df = N − rank(design) − 1; p from t = r √(df / (1 − r²)), which is
    the t of the slope in the OLS of y on x and the dummies; the interval by Fisher's z with
    standard error 1 / √(df − 1), as :func:`mad_data.stats.rmcorr` gives it."""
    subjects, clips = np.asarray(subjects), np.asarray(clips)
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    n = x.size
    parts = [np.ones((n, 1))] + [d for d in (_dummies(subjects), _dummies(clips)) if d is not None]
    design = np.hstack(parts)
    rank = int(np.linalg.matrix_rank(design))
    df = n - rank - 1
    counts = (n, len(np.unique(subjects)), len(np.unique(clips)))
    if df < 1:
        return CrossedCorr(None, df, None, None, None, *counts)
    residual = lambda v: v - design @ np.linalg.lstsq(design, v, rcond=None)[0]
    xr, yr = residual(x), residual(y)
    sxx, syy = float(xr @ xr), float(yr @ yr)
    # residuals of exactly constant scores are rounding noise, not variation
    if sxx <= 1e-20 * max(1.0, float(x @ x)) or syy <= 1e-20 * max(1.0, float(y @ y)):
        return CrossedCorr(None, df, None, None, None, *counts)
    r = max(-1.0, min(1.0, float(xr @ yr) / math.sqrt(sxx * syy)))
    if abs(r) == 1.0:
        return CrossedCorr(r, df, 0.0, r, r, *counts)
    t = r * math.sqrt(df / (1 - r * r))
    p = float(2 * stats.t.sf(abs(t), df))
    low = high = None
    if df > 1:
        z, half = math.atanh(r), float(stats.norm.ppf(0.5 + confidence / 2)) / math.sqrt(df - 1)
        low, high = math.tanh(z - half), math.tanh(z + half)
    return CrossedCorr(r, df, p, low, high, *counts)


def correlations(scores: dict[tuple[str, str], dict[str, float]], valid: set[str], options: HumanEvalSection) -> dict:
    """Per pair of scores: the repeated-measures correlation (participant), the one within
    participant and clip, and Pearson over all ratings (independent ratings assumed); per clip,
    the mean and sd of each score."""
    rows = [(pid, clip, values) for (pid, clip), values in sorted(scores.items()) if pid in valid]
    subjects = [pid for pid, _, _ in rows]
    clip_ids = [clip for _, clip, _ in rows]
    columns = {s: np.array([v[s] for _, _, v in rows], dtype=float) for s in SCORES}
    crossed_design = len(set(clip_ids)) > 1 and len(set(subjects)) > 1
    pairs = []
    for i in range(3):
        for j in range(i + 1, 3):
            a, b = ORDER[i], ORDER[j]
            x, y = columns[a], columns[b]
            entry = {
                "a": a,
                "b": b,
                "n": len(rows),
                "pearson_r": None,
                "pearson_p": None,
                "pearson_ci_low": None,
                "pearson_ci_high": None,
            }
            if len(rows) >= 3 and np.ptp(x) > 0 and np.ptp(y) > 0:
                result = stats.pearsonr(x, y)
                ci = result.confidence_interval(confidence_level=options.confidence)
                entry.update(
                    pearson_r=float(result.statistic),
                    pearson_p=float(result.pvalue),
                    pearson_ci_low=float(ci.low),
                    pearson_ci_high=float(ci.high),
                )
            rm = rmcorr(subjects, x, y, options.confidence)
            entry.update(
                rmcorr_r=rm.r,
                rmcorr_df=rm.df,
                rmcorr_p=rm.p_value,
                rmcorr_ci_low=rm.ci_low,
                rmcorr_ci_high=rm.ci_high,
                rmcorr_participants=rm.n_participants,
            )
            crossed = crossed_rmcorr(subjects, clip_ids, x, y, options.confidence) if crossed_design else None
            entry.update(
                rmcorr_clip_r=crossed.r if crossed else None,
                rmcorr_clip_df=crossed.df if crossed else None,
                rmcorr_clip_p=crossed.p_value if crossed else None,
                rmcorr_clip_ci_low=crossed.ci_low if crossed else None,
                rmcorr_clip_ci_high=crossed.ci_high if crossed else None,
                rmcorr_clips=crossed.clips if crossed else None,
            )
            pairs.append(entry)
    per_clip = []
    for clip in CLIPS:
        members = [v for _, c, v in rows if c == clip]
        if members:
            per_clip.append(
                {
                    "clip": clip,
                    "n": len(members),
                    **{f"{s}_mean": float(np.mean([m[s] for m in members])) for s in SCORES},
                    **{
                        f"{s}_sd": float(np.std([m[s] for m in members], ddof=1)) if len(members) > 1 else None
                        for s in SCORES
                    },
                }
            )
    return {
        "ratings": len(rows),
        "participants": len(set(subjects)),
        "clips": len(set(clip_ids)),
        "primary": "rmcorr",
        "pairs": pairs,
        "per_clip": per_clip,
    }
