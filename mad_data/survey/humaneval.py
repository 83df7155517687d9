"""The human-evaluation analyses: style scores, rank frequencies, Friedman with Kendall's W,
a named post-hoc test per group (pairwise Wilcoxon signed-rank with Holm by default; Conover or
Nemenyi, see :mod:`mad_data.survey.posthoc`), and the correlations of the clip scores.

The questionnaires, their readers and the validity filters are in
:mod:`mad_data.survey.questionnaires` (``read_humaneval`` is offered here too, as documented).
Everything here is pure; :func:`analyse` returns plain, JSON-ready data. Statistics come from
``scipy.stats`` (Friedman, Wilcoxon signed-rank, Pearson) and :mod:`mad_data.stats` (Kendall's W,
the Holm correction, the matched-pairs rank-biserial correlation and the repeated-measures
correlation of Bakdash & Marusich 2017), checked against hand-computed and published values in
``tests/test_humaneval_stats.py``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from mad_data.core.options.survey import HumanEvalSection
from mad_data.stats import holm, kendalls_w, rank_biserial
from mad_data.survey.correlations import correlations
from mad_data.survey.posthoc import POSTHOC, POSTHOC_TESTS, friedman_posthoc
from mad_data.survey.questionnaires import (  # noqa: F401 (read_humaneval: the documented import path)
    SCORES,
    HumanEvalData,
    KeyItem,
    Participant,
    read_humaneval,
    validity,
)


def style_score(answers: dict[str, int | None], key: dict[str, KeyItem], options: HumanEvalSection) -> float | None:
    """S = Σ o_risky − Σ o_cautious; a negatively worded indicator's option enters its sum as a
    negative value (``negate``) or reverse-keyed (``reverse``). None if an indicator is unanswered."""
    total = 0.0
    for item, spec in key.items():
        if spec.kind == "trap":
            continue
        value = answers.get(item)
        if value is None:
            return None
        if spec.negative:
            value = -value if options.negative_items == "negate" else options.scale_min + options.scale_max - value
        total += value if spec.kind == "risky" else -value
    return total


def style_category(score: float | None, options: HumanEvalSection) -> str | None:
    if score is None:
        return None
    if score < options.cautious_below:
        return "cautious"
    if score > options.risky_above:
        return "risky"
    return "intermediate"


def _describe(values: list[float]) -> dict:
    array = np.asarray(values, dtype=float)
    if array.size == 0:
        return {"n": 0, "mean": None, "sd": None, "median": None, "min": None, "max": None}
    return {
        "n": int(array.size),
        "mean": float(array.mean()),
        "sd": float(array.std(ddof=1)) if array.size > 1 else None,
        "median": float(np.median(array)),
        "min": float(array.min()),
        "max": float(array.max()),
    }


def _demographics(participants: list[Participant]) -> dict:
    genders: dict[str, int] = {}
    for p in participants:
        genders[p.gender or "unknown"] = genders.get(p.gender or "unknown", 0) + 1
    n = len(participants)
    ages = [p.age for p in participants if p.age is not None]
    return {
        "n": n,
        "gender": {g: {"n": c, "pct": 100.0 * c / n} for g, c in sorted(genders.items())},
        "age": _describe(ages),
        "age_missing": n - len(ages),
        "licence": sum(p.licence for p in participants),
    }


def _demographics_by_questionnaire(participants: list[Participant]) -> dict:
    return {f"questionnaire_{q}": _demographics([p for p in participants if p.questionnaire == q]) for q in (1, 2)} | {
        "all": _demographics(participants)
    }


def _posthoc_choice(options: HumanEvalSection) -> dict:
    """The post-hoc test as the output names it: the choice, its function, its adjustment."""
    choice = POSTHOC[options.posthoc]
    scope = {"group": "over each group's pairs", "all": "over every pair of every group"}[options.holm_scope]
    return {
        "test": options.posthoc,
        **choice,
        "adjustment_scope": scope if choice["adjustment"] == "holm" else None,
        "options": list(POSTHOC_TESTS),
    }


def _style_scores(data: HumanEvalData, valid: set[str], options: HumanEvalSection) -> dict:
    rows = []
    for pid in sorted(valid):
        p = data.participants[pid]
        s = style_score(p.answers, data.key, options)
        rows.append(
            {
                "participant_id": pid,
                "questionnaire": p.questionnaire,
                "score": s,
                "category": style_category(s, options),
            }
        )
    scored = [r for r in rows if r["score"] is not None]

    def summary(members):
        return {
            **_describe([r["score"] for r in members]),
            **{c: sum(r["category"] == c for r in members) for c in ("cautious", "intermediate", "risky")},
        }

    values = [r["score"] for r in scored]
    edges = list(range(math.floor(min(values)) if values else 0, math.ceil(max(values)) + 2 if values else 1))
    return {
        "participants": rows,
        "incomplete": len(rows) - len(scored),
        "all": summary(scored),
        **{f"questionnaire_{q}": summary([r for r in scored if r["questionnaire"] == q]) for q in (1, 2)},
        "histogram": {"edges": edges, "counts": np.histogram(values, bins=edges)[0].tolist() if values else []},
    }


def _wilcoxon(x: np.ndarray, y: np.ndarray, options: HumanEvalSection) -> tuple[float | None, float | None]:
    d = x - y
    if options.wilcoxon_zero_method == "wilcox" and not np.any(d != 0):
        return None, None
    result = stats.wilcoxon(
        x,
        y,
        zero_method=options.wilcoxon_zero_method,
        correction=options.wilcoxon_correction,
        method=options.wilcoxon_method,
    )
    statistic, p = float(result.statistic), float(result.pvalue)
    return statistic, (p if math.isfinite(p) else None)


def analyse_group(
    name: str,
    clips: list[str],
    rankings: dict[tuple[str, str], dict[str, int]],
    valid: set[str],
    options: HumanEvalSection,
) -> dict:
    """Rank frequencies, Friedman with Kendall's W, pairwise Wilcoxon signed-rank (paired by
    participant; Holm is applied by :func:`analyse`)."""
    k = len(clips)
    by_participant = {pid: ranks for (pid, group), ranks in sorted(rankings.items()) if group == name and pid in valid}
    participants = sorted(by_participant)
    n = len(participants)
    matrix = np.array([[by_participant[pid][c] for c in clips] for pid in participants], dtype=float).reshape(n, k)
    frequencies = []
    for j, clip in enumerate(clips):
        counts = [int((matrix[:, j] == r).sum()) for r in range(1, k + 1)]
        frequencies.append(
            {
                "clip": clip,
                "counts": counts,
                "pct": [100.0 * c / n if n else None for c in counts],
                "mean_rank": float(matrix[:, j].mean()) if n else None,
                "median_rank": float(np.median(matrix[:, j])) if n else None,
            }
        )
    friedman = {"n": n, "k": k, "statistic": None, "df": k - 1, "p_value": None, "kendalls_w": None, "note": None}
    if k < 3:
        friedman["note"] = "Friedman needs three or more clips"
    elif n < 2:
        friedman["note"] = "fewer than two participants"
    else:
        result = stats.friedmanchisquare(*[matrix[:, j] for j in range(k)])
        chi2 = float(result.statistic)
        if math.isfinite(chi2):
            friedman.update(statistic=chi2, p_value=float(result.pvalue), kendalls_w=kendalls_w(chi2, n, k))
        else:
            friedman["note"] = "every participant gave the same ranking"
    pairs = []
    block = None
    if options.posthoc != "wilcoxon" and n >= 2:
        block = friedman_posthoc(matrix, options.posthoc)
    for i in range(k):
        for j in range(i + 1, k):
            a, b = clips[i], clips[j]
            # paired explicitly by participant id, never by row position
            x = np.array([by_participant[pid][a] for pid in participants], dtype=float)
            y = np.array([by_participant[pid][b] for pid in participants], dtype=float)
            if options.posthoc == "wilcoxon":
                statistic, p = _wilcoxon(x, y, options) if n else (None, None)
            else:
                statistic, p = (_finite(block[0][i, j]), _finite(block[1][i, j])) if block else (None, None)
            mean_a, mean_b = (float(x.mean()), float(y.mean())) if n else (None, None)
            more = None if not n or mean_a == mean_b else (a if mean_a < mean_b else b)
            pairs.append(
                {
                    "group": name,
                    "a": a,
                    "b": b,
                    "n": n,
                    "mean_rank_a": mean_a,
                    "mean_rank_b": mean_b,
                    "test": options.posthoc,
                    "statistic": statistic,
                    "p_value": p,
                    "p_adjusted": None,
                    "p_holm": None,
                    "rank_biserial": rank_biserial(x - y) if n else None,
                    "more_risky": more,
                    "significant": None,
                }
            )
    return {"group": name, "clips": clips, "n": n, "frequencies": frequencies, "friedman": friedman, "pairwise": pairs}


def _finite(value) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _ranked_groups(data: HumanEvalData, valid: set[str], options: HumanEvalSection) -> list[dict]:
    """Every ranking group analysed with ``options.posthoc``, its p adjusted over ``holm_scope``."""
    groups = [analyse_group(name, clips, data.rankings, valid, options) for name, clips in options.groups.items()]
    scopes = (
        [[p for g in groups for p in g["pairwise"]]] if options.holm_scope == "all" else [g["pairwise"] for g in groups]
    )
    for pairs in scopes:
        holm_adjusted = holm([p["p_value"] for p in pairs])
        for pair, adjusted in zip(pairs, holm_adjusted, strict=True):
            if POSTHOC[options.posthoc]["adjustment"] == "holm":
                pair["p_holm"] = pair["p_adjusted"] = adjusted
            else:  # Nemenyi's p holds the family-wise error itself
                pair["p_adjusted"] = pair["p_value"]
            p = pair["p_adjusted"]
            pair["significant"] = None if p is None else p < options.alpha
    return groups


def _compare_posthocs(groups: list[dict], data: HumanEvalData, valid: set[str], options: HumanEvalSection) -> None:
    """Each pair's adjusted p under every post-hoc choice (``p_adjusted_by_test``) and whether
    their verdicts at alpha differ (``posthoc_disagree``): with a few dozen participants a verdict
    can flip with the choice of test, and a reader shown only one p cannot see that."""
    by_test = {options.posthoc: groups}
    for test in POSTHOC_TESTS:
        if test not in by_test:
            by_test[test] = _ranked_groups(data, valid, options.model_copy(update={"posthoc": test}))
    for gi, group in enumerate(groups):
        for pi, pair in enumerate(group["pairwise"]):
            ps = {t: by_test[t][gi]["pairwise"][pi]["p_adjusted"] for t in POSTHOC_TESTS}
            pair["p_adjusted_by_test"] = ps
            verdicts = {p < options.alpha for p in ps.values() if p is not None}
            pair["posthoc_disagree"] = len(verdicts) > 1


def analyse(data: HumanEvalData, options: HumanEvalSection | None = None) -> dict:
    """Everything the report shows about the human evaluation, as JSON-ready data."""
    options = options or HumanEvalSection()
    valid, counts = validity(data, options)
    valid_participants = [data.participants[pid] for pid in sorted(valid)]
    result: dict = {
        "options": options.model_dump(mode="json"),
        "key": {
            "risky": sorted(k.item for k in data.key.values() if k.kind == "risky"),
            "cautious": sorted(k.item for k in data.key.values() if k.kind == "cautious"),
            "negative": sorted(k.item for k in data.key.values() if k.negative),
            "traps": sorted(k.item for k in data.key.values() if k.kind == "trap"),
        },
        "posthoc": _posthoc_choice(options),
        "validity": counts,
        "demographics": _demographics_by_questionnaire(valid_participants),
        "demographics_before_screening": _demographics_by_questionnaire(list(data.participants.values())),
        "style_score": _style_scores(data, valid, options),
        "groups": [],
        "scores": None,
    }
    if data.rankings:
        groups = _ranked_groups(data, valid, options)
        _compare_posthocs(groups, data, valid, options)
        result["groups"] = groups
        result["posthoc_disagreements"] = [
            {"group": p["group"], "a": p["a"], "b": p["b"], "p_adjusted_by_test": p["p_adjusted_by_test"]}
            for g in groups
            for p in g["pairwise"]
            if p["posthoc_disagree"]
        ]
    if data.scores:
        result["scores"] = correlations(data.scores, valid, options)
    return result
