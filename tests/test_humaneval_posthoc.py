"""The human evaluation's post-hoc choice (Wilcoxon, Conover, Nemenyi) cross-checked against
scipy, scikit-posthocs and statsmodels called directly; the participants before and after
screening."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from scipy import stats

from conftest import RAW
from mad_data.core.options.survey import GROUPS
from mad_data.report import ReportSection, build_report
from mad_data.stats import holm
from mad_data.survey.humaneval import HumanEvalSection, analyse, analyse_group, read_humaneval

sp = pytest.importorskip("scikit_posthocs")


SAMPLE = RAW / "humaneval"  # the committed sample study's questionnaires


@pytest.fixture(scope="module")
def data():
    return read_humaneval(SAMPLE)


@pytest.fixture(scope="module")
def matrices(data) -> dict[str, np.ndarray]:
    """Per group: the valid participants' ranks (rows by participant id, columns in group order),
    read straight from the CSV files."""
    removed = set(analyse(data)["validity"]["removed"])
    ranks: dict[tuple[str, str], dict[str, int]] = {}
    with open(SAMPLE / "rankings.csv", newline="", encoding="utf-8") as handle:
        for row in csv.DictReader(handle):
            if row["participant_id"] not in removed:
                ranks.setdefault((row["group"], row["participant_id"]), {})[row["clip"]] = int(row["rank"])
    return {
        group: np.array([[ranks[(group, p)][c] for c in clips] for (g, p) in sorted(ranks) if g == group], float)
        for group, clips in GROUPS.items()
    }


def pairs_of(result: dict, group: str) -> dict[tuple[str, str], dict]:
    found = next(g for g in result["groups"] if g["group"] == group)
    return {(p["a"], p["b"]): p for p in found["pairwise"]}


def test_the_default_is_wilcoxon_named_and_equal_to_scipy(data, matrices):
    result = analyse(data)
    assert result["posthoc"] == {
        "test": "wilcoxon",
        "name": "pairwise Wilcoxon signed-rank tests",
        "function": "scipy.stats.wilcoxon",
        "statistic": "W",
        "adjustment": "holm",
        "adjustment_scope": "over each group's pairs",
        "options": ["wilcoxon", "conover", "nemenyi"],
    }
    for group, clips in GROUPS.items():
        pairs, matrix = pairs_of(result, group), matrices[group]
        for i in range(len(clips)):
            for j in range(i + 1, len(clips)):
                expected = stats.wilcoxon(matrix[:, i], matrix[:, j])
                pair = pairs[(clips[i], clips[j])]
                assert pair["test"] == "wilcoxon" and pair["n"] == matrix.shape[0]
                assert pair["statistic"] == pytest.approx(float(expected.statistic), abs=1e-12)
                assert pair["p_value"] == pytest.approx(float(expected.pvalue), rel=1e-12)
                assert pair["p_adjusted"] == pair["p_holm"]


@pytest.mark.parametrize("test", ["wilcoxon", "conover"])
def test_holm_equals_statsmodels_multipletests(data, test):
    multipletests = pytest.importorskip("statsmodels.stats.multitest").multipletests
    result = analyse(data, HumanEvalSection(posthoc=test))
    for group in GROUPS:
        pairs = list(pairs_of(result, group).values())
        expected = multipletests([p["p_value"] for p in pairs], method="holm")[1]
        assert [p["p_holm"] for p in pairs] == pytest.approx(list(expected), rel=1e-12)
        assert [p["significant"] for p in pairs] == [bool(e < 0.05) for e in expected]


def test_holm_equals_statsmodels_with_ties_and_gaps():
    multipletests = pytest.importorskip("statsmodels.stats.multitest").multipletests
    p = [0.01, 0.04, None, 0.04, 0.03, 0.5, 0.0001, 0.2]
    present = [x for x in p if x is not None]
    expected = iter(multipletests(present, method="holm")[1])
    assert holm(p) == [None if x is None else pytest.approx(next(expected), rel=1e-12) for x in p]


def test_conover_and_nemenyi_equal_scikit_posthocs_called_directly(data, matrices):
    for test, direct in (
        ("conover", lambda m: sp.posthoc_conover_friedman(m, p_adjust=None)),
        ("nemenyi", sp.posthoc_nemenyi_friedman),
    ):
        result = analyse(data, HumanEvalSection(posthoc=test))
        assert result["posthoc"]["test"] == test
        for group, clips in GROUPS.items():
            expected = direct(matrices[group]).to_numpy()
            pairs = pairs_of(result, group)
            for i in range(len(clips)):
                for j in range(i + 1, len(clips)):
                    pair = pairs[(clips[i], clips[j])]
                    assert pair["test"] == test
                    assert pair["p_value"] == pytest.approx(expected[i, j], rel=1e-12)
    nemenyi = analyse(data, HumanEvalSection(posthoc="nemenyi"))
    assert nemenyi["posthoc"]["adjustment"] == "none" and nemenyi["posthoc"]["adjustment_scope"] is None
    for group in GROUPS:
        for pair in pairs_of(nemenyi, group).values():
            assert pair["p_holm"] is None and pair["p_adjusted"] == pair["p_value"]


def test_sample_post_hoc_figures(data):
    """The demonstrations group of the sample (53 valid participants) under each choice."""
    figures = {}
    for test in ("wilcoxon", "conover", "nemenyi"):
        pairs = pairs_of(analyse(data, HumanEvalSection(posthoc=test)), "demonstrations")
        figures[test] = [(p["statistic"], p["p_value"], p["significant"]) for p in pairs.values()]
    assert figures["wilcoxon"][0][0] == 196.5 and figures["wilcoxon"][2][0] == 651.0
    assert [f[1] for f in figures["conover"]] == pytest.approx([8.2827e-08, 1.5980e-06, 0.49884], rel=1e-4)
    assert [f[0] for f in figures["nemenyi"]] == pytest.approx([4.95356, 4.37079, 0.58277], rel=1e-5)
    # DN and DR: not separated under any choice; DC from both: under every one
    assert [[f[2] for f in figures[t]] for t in figures] == [[True, True, False]] * 3


def test_conover_and_nemenyi_by_hand():
    """Four participants rank three clips: rank sums 5, 8, 11."""
    ranks = [[1, 2, 3], [1, 3, 2], [2, 1, 3], [1, 2, 3]]
    clips = ["DC", "DN", "DR"]
    rankings = {(f"P{i}", "g"): dict(zip(clips, r, strict=True)) for i, r in enumerate(ranks)}
    valid = {pid for pid, _ in rankings}
    # Conover: S² = (56 − 48) / 2 = 4, T² = 18 / 4, df = 12 − 3 − 4 + 1 = 6,
    # A = 4 · 16 / 6, B = 1 − 4.5 / 8; t(DC, DR) = |5 − 11| / √(A B)
    conover = analyse_group("g", clips, rankings, valid, HumanEvalSection(posthoc="conover"))["pairwise"]
    t = 6 / math.sqrt(64 / 6 * 0.4375)
    assert conover[1]["statistic"] == pytest.approx(t, rel=1e-12) == pytest.approx(2.777460299, rel=1e-9)
    assert conover[1]["p_value"] == pytest.approx(2 * stats.t.sf(t, 6), rel=1e-12)
    assert conover[0]["statistic"] == pytest.approx(3 / math.sqrt(64 / 6 * 0.4375), rel=1e-12)
    # Nemenyi: mean ranks 1.25, 2, 2.75; q = |Δ| / √(k (k + 1) / (6 n)) = 1.5 / √0.5
    nemenyi = analyse_group("g", clips, rankings, valid, HumanEvalSection(posthoc="nemenyi"))["pairwise"]
    q = 1.5 / math.sqrt(0.5)
    assert nemenyi[1]["statistic"] == pytest.approx(q, rel=1e-12)
    assert nemenyi[1]["p_value"] == pytest.approx(stats.studentized_range.sf(q * math.sqrt(2), 3, np.inf), rel=1e-9)


def test_no_test_where_every_ranking_is_the_same():
    clips = ["DC", "DN", "DR"]
    rankings = {(f"P{i}", "g"): {"DC": 1, "DN": 2, "DR": 3} for i in range(4)}
    pairs = analyse_group("g", clips, rankings, {f"P{i}" for i in range(4)}, HumanEvalSection(posthoc="conover"))
    assert [(p["statistic"], p["p_value"]) for p in pairs["pairwise"]] == [(None, None)] * 3


def test_participants_before_and_after_screening(data):
    result = analyse(data)
    before, after = result["demographics_before_screening"], result["demographics"]
    summary = lambda d: (d["n"], {g: v["n"] for g, v in d["gender"].items()}, d["age"]["min"], d["age"]["max"])
    assert summary(before["all"]) == (90, {"female": 43, "male": 47}, 19.0, 54.0)
    assert before["all"]["gender"]["male"]["pct"] == pytest.approx(52.2222222, rel=1e-6)
    assert (before["all"]["licence"], after["all"]["licence"]) == (89, 80)
    assert summary(before["questionnaire_1"]) == (60, {"female": 28, "male": 32}, 19.0, 54.0)
    assert summary(before["questionnaire_2"]) == (30, {"female": 15, "male": 15}, 19.0, 51.0)
    assert summary(after["all"]) == (80, {"female": 40, "male": 40}, 19.0, 54.0)
    assert summary(after["questionnaire_1"]) == (53, {"female": 26, "male": 27}, 19.0, 54.0)
    assert summary(after["questionnaire_2"]) == (27, {"female": 14, "male": 13}, 19.0, 51.0)
    assert before["all"]["age"]["mean"] == pytest.approx(35.644444, rel=1e-6)
    assert after["all"]["age"]["mean"] == pytest.approx(35.625, rel=1e-12)


def test_report_names_the_post_hoc_choice(tmp_path):
    default = build_report(None, None, SAMPLE, tmp_path / "default", ReportSection(figures=False))
    assert "humaneval_wilcoxon" in default.tables
    text = (tmp_path / "default" / "index.md").read_text(encoding="utf-8")
    assert (
        'Post-hoc test (option `posthoc = "wilcoxon"`): pairwise Wilcoxon signed-rank tests (`scipy.stats.wilcoxon`), '
        "paired by participant, one pair at a time, Holm-adjusted over each group's pairs; significant: adjusted "
        "p < 0.05. The other choices are conover, nemenyi." in text
    )
    rows = default.report["sections"]["humaneval"]["tables"]["humaneval_participants"]["rows"]
    assert [(r["screening"], r["questionnaire"], r["n"], r["licence"]) for r in rows] == [
        ("all", "1", 60, 59),
        ("all", "2", 30, 30),
        ("all", "both", 90, 89),
        ("valid", "1", 53, 53),
        ("valid", "2", 27, 27),
        ("valid", "both", 80, 80),
    ]
    nemenyi = build_report(
        None, None, SAMPLE, tmp_path / "nemenyi", ReportSection(figures=False), HumanEvalSection(posthoc="nemenyi")
    )
    assert "humaneval_nemenyi" in nemenyi.tables and "humaneval_wilcoxon" not in nemenyi.tables
    table = nemenyi.report["sections"]["humaneval"]["tables"]["humaneval_nemenyi"]
    assert table["caption"].startswith(
        "Post-hoc test: Nemenyi's test (studentized range) (`scikit_posthocs.posthoc_nemenyi_friedman`), on the "
        "Friedman mean ranks of all the group's clips, single-step"
    )
    assert [c["label"] for c in table["columns"]][6:9] == ["q", "p", "p (adjusted)"]
