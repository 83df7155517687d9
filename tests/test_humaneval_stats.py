"""The human-evaluation statistics against hand-computed and published values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mad_data.stats import holm, kendalls_w, rank_biserial, rmcorr
from mad_data.survey.humaneval import HumanEvalSection, analyse, analyse_group, style_category, style_score
from mad_data.survey.questionnaires import HumanEvalData, KeyItem, Participant

# Bland & Altman (1995), BMJ 310:446: intramural pH and PaCO2, 8 subjects, 47 observations
# (the data set of the rmcorr package's `bland1995`)
BLAND_SUBJECTS = [1] * 4 + [2] * 4 + [3] * 9 + [4] * 5 + [5] * 8 + [6] * 6 + [7] * 3 + [8] * 8
BLAND_PH = [
    6.68,
    6.53,
    6.43,
    6.33,
    6.85,
    7.06,
    7.13,
    7.17,
    7.40,
    7.42,
    7.41,
    7.37,
    7.34,
    7.35,
    7.28,
    7.30,
    7.34,
    7.36,
    7.33,
    7.29,
    7.30,
    7.35,
    7.35,
    7.30,
    7.30,
    7.37,
    7.27,
    7.28,
    7.32,
    7.32,
    7.38,
    7.30,
    7.29,
    7.33,
    7.31,
    7.33,
    6.86,
    6.94,
    6.92,
    7.19,
    7.29,
    7.21,
    7.25,
    7.20,
    7.19,
    6.77,
    6.82,
]
BLAND_PACO2 = [
    3.97,
    4.12,
    4.09,
    3.97,
    5.27,
    5.37,
    5.41,
    5.44,
    5.67,
    3.64,
    4.32,
    4.73,
    4.96,
    5.04,
    5.22,
    4.82,
    5.07,
    5.67,
    5.10,
    5.53,
    4.75,
    5.51,
    4.28,
    4.44,
    4.32,
    3.23,
    4.46,
    4.72,
    4.75,
    4.99,
    4.78,
    4.73,
    5.12,
    4.93,
    5.03,
    4.93,
    6.85,
    6.44,
    6.52,
    5.28,
    4.56,
    4.34,
    4.32,
    4.41,
    3.69,
    6.09,
    5.58,
]


def test_holm_by_hand():
    # sorted 0.005, 0.01, 0.03, 0.04 × 4, 3, 2, 1 = 0.02, 0.03, 0.06, 0.04 → monotone 0.02, 0.03, 0.06, 0.06
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02], abs=1e-12)
    # None does not count in m; adjusted values are capped at 1
    assert holm([0.2, None, 0.6]) == pytest.approx([0.4, None, 0.6]) and holm([0.7, 0.8]) == [1.0, 1.0]


def test_rmcorr_reproduces_bakdash_marusich_2017():
    """Published: r_rm = -0.507, df = 38, p = 0.0008, 95 % CI [-0.71, -0.23]."""
    result = rmcorr(BLAND_SUBJECTS, BLAND_PACO2, BLAND_PH)
    assert round(result.r, 3) == -0.507
    assert result.df == 38 and result.n_participants == 8 and result.n_observations == 47
    assert round(result.p_value, 4) == 0.0008
    assert (round(result.ci_low, 2), round(result.ci_high, 2)) == (-0.71, -0.23)


def test_rmcorr_equals_the_ancova_partial_correlation():
    """The same r from the ANCOVA itself: pH ~ subject + PaCO2, r = sign(b) √(SS_PaCO2 / (SS_PaCO2 + SS_error))."""
    subjects = np.array(BLAND_SUBJECTS)
    y, x = np.array(BLAND_PH), np.array(BLAND_PACO2)
    dummies = (subjects[:, None] == np.unique(subjects)[None, :]).astype(float)
    reduced = dummies
    full = np.column_stack([dummies, x])
    rss = lambda design: float(np.sum((y - design @ np.linalg.lstsq(design, y, rcond=None)[0]) ** 2))
    slope = np.linalg.lstsq(full, y, rcond=None)[0][-1]
    ss_measure, ss_error = rss(reduced) - rss(full), rss(full)
    expected = math.copysign(math.sqrt(ss_measure / (ss_measure + ss_error)), slope)
    assert rmcorr(subjects, x, y).r == pytest.approx(expected, abs=1e-9)
    assert expected == pytest.approx(-0.5067697, abs=1e-6)


def _group_data(rows: list[tuple[int, int, int]]):
    """Participants P01… ranking clips DC, DN, DR with the given (rank DC, rank DN, rank DR)."""
    rankings = {}
    for i, (a, b, c) in reversed(list(enumerate(rows, 1))):  # inserted out of order on purpose
        rankings[(f"P{i:02d}", "demonstrations")] = {"DR": c, "DC": a, "DN": b}
    return rankings, {f"P{i:02d}" for i in range(1, len(rows) + 1)}


def test_friedman_kendall_w_and_wilcoxon_by_hand():
    # rank(DC) - rank(DN): six +1, two +2, two -1
    rows = [(2, 1, 3)] * 6 + [(3, 1, 2)] * 2 + [(1, 2, 3)] * 2
    rankings, valid = _group_data(rows)
    options = HumanEvalSection(wilcoxon_method="asymptotic")
    result = analyse_group("demonstrations", ["DC", "DN", "DR"], rankings, valid, options)
    # rank sums 20, 12, 28: chi2 = 12 / (n k (k+1)) Σ R² - 3 n (k+1) = 0.1 × 1328 - 120 = 12.8
    friedman = result["friedman"]
    assert friedman["statistic"] == pytest.approx(12.8, abs=1e-9)
    assert friedman["p_value"] == pytest.approx(math.exp(-6.4), abs=1e-9)  # chi2 with 2 df: exp(-x/2)
    assert friedman["kendalls_w"] == pytest.approx(0.64, abs=1e-12)  # 12.8 / (10 × 2)
    assert [f["counts"] for f in result["frequencies"]] == [[2, 6, 2], [8, 2, 0], [0, 2, 8]]
    assert [f["mean_rank"] for f in result["frequencies"]] == pytest.approx([2.0, 1.2, 2.8])
    dc_dn = result["pairwise"][0]
    assert (dc_dn["a"], dc_dn["b"], dc_dn["n"]) == ("DC", "DN", 10)
    # |d|: eight 1s (mid-rank 4.5), two 2s (9.5): W+ = 6×4.5 + 2×9.5 = 46, W- = 9, T = 9;
    # var = 10·11·21/24 - (8³-8 + 2³-2)/48 = 85.625; z = (9 - 27.5)/√85.625
    assert dc_dn["statistic"] == 9.0
    z = (9 - 27.5) / math.sqrt(85.625)
    assert dc_dn["p_value"] == pytest.approx(math.erfc(abs(z) / math.sqrt(2)), abs=1e-9)
    assert dc_dn["p_value"] == pytest.approx(0.0455791548, abs=1e-9)
    assert dc_dn["rank_biserial"] == pytest.approx((46 - 9) / 55, abs=1e-12)
    assert dc_dn["more_risky"] == "DN"  # mean rank 1.2 < 2.0: ranked more risky
    assert kendalls_w(4.5, 4, 3) == pytest.approx(0.5625)


def test_pairs_follow_the_participant_not_the_row():
    rows = [(2, 1, 3)] * 6 + [(3, 1, 2)] * 2 + [(1, 2, 3)] * 2
    rankings, valid = _group_data(rows)
    # the same answers given by participants listed in another order: every pair keeps its partner
    shuffled = dict(sorted(rankings.items(), key=lambda kv: kv[0][0][::-1]))
    options = HumanEvalSection(wilcoxon_method="asymptotic")
    first = analyse_group("demonstrations", ["DC", "DN", "DR"], rankings, valid, options)["pairwise"]
    second = analyse_group("demonstrations", ["DC", "DN", "DR"], shuffled, valid, options)["pairwise"]
    assert first == second
    # an invalid participant is left out of every pair
    fewer = analyse_group("demonstrations", ["DC", "DN", "DR"], rankings, valid - {"P09", "P10"}, options)
    assert fewer["pairwise"][0]["n"] == 8 and fewer["pairwise"][0]["rank_biserial"] == pytest.approx(1.0)


def test_rank_biserial_ignores_zero_differences():
    assert rank_biserial(np.array([0.0, 1.0, -2.0, 3.0])) == pytest.approx((1 + 3 - 2) / 6)
    assert rank_biserial(np.zeros(3)) is None


def _key() -> dict[str, KeyItem]:
    return {
        "R1": KeyItem("R1", "risky", False, None, "", 2),
        "R2": KeyItem("R2", "risky", False, None, "", 3),
        "C1": KeyItem("C1", "cautious", False, None, "", 4),
        "C2": KeyItem("C2", "cautious", True, None, "", 5),
        "T1": KeyItem("T1", "trap", False, 4, "", 6),
    }


def test_style_score_and_categories_by_hand():
    answers = {"R1": 5, "R2": 4, "C1": 2, "C2": 6, "T1": 1}
    # negate: Σ risky = 9; Σ cautious = 2 + (-6) = -4; S = 9 - (-4) = 13
    assert style_score(answers, _key(), HumanEvalSection()) == 13
    # reverse: C2 enters as 1 + 6 - 6 = 1; S = 9 - 3 = 6
    assert style_score(answers, _key(), HumanEvalSection(negative_items="reverse")) == 6
    assert style_score({**answers, "C1": None}, _key(), HumanEvalSection()) is None
    options = HumanEvalSection()
    assert [style_category(s, options) for s in (-4.5, -4, 5, 5.5)] == [
        "cautious",
        "intermediate",
        "intermediate",
        "risky",
    ]


def test_pearson_and_validity_on_a_hand_example():
    key = _key()
    base = {"R1": 3, "R2": 3, "C1": 3, "C2": 3}
    participants = {
        "A": Participant("A", 2, 30, "female", True, 300.0, {**base, "T1": 4}, 2),
        "B": Participant("B", 2, 40, "male", True, 300.0, {**base, "T1": 4}, 3),
        "C": Participant("C", 2, 25, "male", True, 100.0, {**base, "T1": 4}, 4),  # too fast
        "D": Participant("D", 2, 25, "male", False, 300.0, {**base, "T1": 3}, 5),  # trap and licence
    }
    # riskiness 1..5 against human-likeness 2,1,4,3,5 over the valid ratings: r = 8 / √(10·10) = 0.8
    ratings = [("A", "DC", 1, 2), ("A", "DN", 2, 1), ("A", "DR", 3, 4), ("B", "FC", 4, 3), ("B", "FN", 5, 5)]
    scores = {(p, c): {"riskiness": r, "human_likeness": h, "intelligence": 10 - r} for p, c, r, h in ratings}
    scores[("C", "DC")] = {"riskiness": 9, "human_likeness": 0, "intelligence": 0}
    scores[("D", "DC")] = {"riskiness": 0, "human_likeness": 9, "intelligence": 9}
    data = HumanEvalData(key, participants, {}, scores)
    result = analyse(data)
    counts = result["validity"]["questionnaire_2"]
    assert (counts["before"], counts["after"], counts["too_fast"], counts["trap_failed"], counts["no_licence"]) == (
        4,
        2,
        1,
        1,
        1,
    )
    assert result["validity"]["removed"] == {"C": ["too_fast"], "D": ["trap_failed", "no_licence"]}
    pair = next(p for p in result["scores"]["pairs"] if (p["a"], p["b"]) == ("riskiness", "human_likeness"))
    assert pair["n"] == 5 and pair["pearson_r"] == pytest.approx(0.8, abs=1e-12)
    # t = 0.8 √(3 / 0.36) = 2.3094011 with 3 df
    assert pair["pearson_p"] == pytest.approx(0.1040880387, abs=1e-9)
    intelligence = next(p for p in result["scores"]["pairs"] if p["b"] == "intelligence" and p["a"] == "riskiness")
    assert intelligence["pearson_r"] == pytest.approx(-1.0)
    # S = (3 + 3) - (3 + (-3)) = 6 for both valid participants: above 5, risky
    assert result["style_score"]["all"]["mean"] == 6.0 and result["style_score"]["all"]["risky"] == 2
