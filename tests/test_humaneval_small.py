"""Human evaluation at the sample's size: the verdict that flips with the post-hoc test is shown
with all three p, and the score correlations put the repeated-measures correlation first, checked
against an OLS with participant (and clip) dummies from statsmodels."""

from __future__ import annotations

import numpy as np
import pytest

from mad_data.report.document import Formats, Paragraph, Table, render_markdown
from mad_data.report.humaneval import humaneval_section
from mad_data.report.inputs import Inputs
from mad_data.sample.humaneval import write_humaneval
from mad_data.stats import rmcorr
from mad_data.survey.correlations import crossed_rmcorr
from mad_data.survey.humaneval import HumanEvalSection, analyse, read_humaneval, validity

sm = pytest.importorskip("statsmodels.api", reason="statsmodels is the oracle of the correlations")


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    folder = tmp_path_factory.mktemp("humaneval")
    write_humaneval(folder)
    return folder


@pytest.fixture(scope="module")
def result(sample) -> dict:
    return analyse(read_humaneval(sample))


@pytest.fixture(scope="module")
def section(sample):
    return humaneval_section(sample, Inputs(), Formats(), None, 100, HumanEvalSection())


def _ols_partial(y, x, *factors):
    """r and p of x in the OLS of y on x and one dummy per level of each factor (statsmodels)."""
    columns = [np.ones_like(x), x]
    for factor in factors:
        levels = sorted(set(factor))
        columns += [np.array([f == level for f in factor], dtype=float) for level in levels[1:]]
    fit = sm.OLS(y, np.column_stack(columns)).fit()
    t, df = fit.tvalues[1], fit.df_resid
    return np.sign(t) * np.sqrt(t * t / (t * t + df)), fit.pvalues[1], df


def test_the_flipping_verdict_shows_all_three_p(result, section):
    flips = result["posthoc_disagreements"]
    assert [(d["group"], d["a"], d["b"]) for d in flips] == [("feedback", "FN", "FR")]
    ps = flips[0]["p_adjusted_by_test"]
    assert round(ps["wilcoxon"], 3) == 0.053 and round(ps["nemenyi"], 3) == 0.063 and round(ps["conover"], 3) == 0.006
    pair = next(p for g in result["groups"] for p in g["pairwise"] if (p["a"], p["b"]) == ("FN", "FR"))
    assert pair["posthoc_disagree"] is True and pair["significant"] is False  # the default: Wilcoxon
    others = [p for g in result["groups"] for p in g["pairwise"] if (p["a"], p["b"]) != ("FN", "FR")]
    assert not any(p["posthoc_disagree"] for p in others)
    text = " ".join(b.text for b in section.blocks if isinstance(b, Paragraph))
    assert (
        "The post-hoc tests disagree at alpha = 0.05 on 1 pair(s), so the verdict there depends on the choice "
        "of test, not only on the data: feedback FN vs FR: Wilcoxon (Holm) p = 0.053, Conover (Holm) p = 0.006, "
        "Nemenyi p = 0.063." in text
    )
    table = next(b for b in section.blocks if isinstance(b, Table) and b.name == "humaneval_posthoc_disagreements")
    assert [c.label for c in table.columns][3:] == ["p Wilcoxon (Holm)", "p Conover (Holm)", "p Nemenyi"]
    assert [round(v, 4) for v in table.rows[0][3:]] == [0.053, 0.0064, 0.0626]


def test_rmcorr_first_pearson_labelled_as_independent(section):
    table = next(b for b in section.blocks if isinstance(b, Table) and b.name == "humaneval_correlations")
    labels = [c.label for c in table.columns]
    assert labels[3] == "r_rm (participant)" and labels[8] == "r_rm (participant, clip)"
    assert labels[11] == "Pearson r (ratings independent)" and labels[14] == "Pearson p (ratings independent)"
    assert "treats the 216 ratings as independent observations (pseudo-replicated" in table.caption
    assert "216 ratings of 27 participants (8 clips each rated by every participant)" in table.caption
    assert "r_rm (participant)" in render_markdown("r", [], [section], Formats())


def test_rmcorr_agrees_with_ols_participant_dummies(sample, result):
    data = read_humaneval(sample)
    valid, _ = validity(data, HumanEvalSection())
    rows = [(pid, clip, v) for (pid, clip), v in sorted(data.scores.items()) if pid in valid]
    subjects = [r[0] for r in rows]
    clips = [r[1] for r in rows]
    pairs = {(p["a"], p["b"]): p for p in result["scores"]["pairs"]}
    for (a, b), pair in pairs.items():
        x = np.array([r[2][a] for r in rows], dtype=float)
        y = np.array([r[2][b] for r in rows], dtype=float)
        r, p, df = _ols_partial(y, x, subjects)
        assert pair["rmcorr_r"] == pytest.approx(r, abs=1e-8) and pair["rmcorr_p"] == pytest.approx(p, abs=1e-8)
        assert pair["rmcorr_df"] == df == 188
        r2, p2, df2 = _ols_partial(y, x, subjects, clips)
        assert pair["rmcorr_clip_r"] == pytest.approx(r2, abs=1e-8)
        assert pair["rmcorr_clip_p"] == pytest.approx(p2, abs=1e-8)
        assert pair["rmcorr_clip_df"] == df2 == 181
    assert pairs[("riskiness", "intelligence")]["rmcorr_clip_r"] == pytest.approx(-0.404087766, abs=1e-8)


def test_crossed_rmcorr_unbalanced_matches_ols_and_reduces_to_rmcorr():
    rng = np.random.default_rng(7)
    subjects = np.repeat([f"P{i}" for i in range(9)], 5)
    clips = np.tile(list("ABCDE"), 9)
    keep = rng.random(subjects.size) > 0.2  # some ratings missing: unbalanced
    subjects, clips = subjects[keep], clips[keep]
    x = rng.normal(size=subjects.size) + (clips == "A") * 2.0
    y = 0.4 * x + rng.normal(size=subjects.size) + (clips == "A") * 1.5
    crossed = crossed_rmcorr(subjects, clips, x, y)
    r, p, df = _ols_partial(y, x, list(subjects), list(clips))
    assert crossed.r == pytest.approx(r, abs=1e-8) and crossed.p_value == pytest.approx(p, abs=1e-8)
    assert crossed.df == df
    one_clip = crossed_rmcorr(subjects, np.zeros(subjects.size), x, y)
    plain = rmcorr(subjects, x, y)
    assert one_clip.r == pytest.approx(plain.r, abs=1e-12) and one_clip.df == plain.df
