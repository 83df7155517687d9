"""The synthetic human-evaluation sample, its analysis, and bad questionnaire input."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from mad_data.core.errors import InputError
from mad_data.sample.humaneval import write_humaneval
from mad_data.survey.humaneval import HumanEvalSection, analyse, read_humaneval

CARELESS = ["P004", "P012", "P020", "P028", "P036", "P045", "P053", "P065", "P074", "P083"]


@pytest.fixture(scope="module")
def sample(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("humaneval")
    write_humaneval(folder)
    return folder


@pytest.fixture(scope="module")
def result(sample) -> dict:
    return analyse(read_humaneval(sample))


def test_sample_is_deterministic_small_and_says_synthetic(sample, tmp_path):
    names = write_humaneval(tmp_path)
    assert names == ["README.md", "key.csv", "participants.csv", "rankings.csv", "scores.csv"]
    for name in names:
        assert (tmp_path / name).read_bytes() == (sample / name).read_bytes()
    assert sum((tmp_path / n).stat().st_size for n in names) < 200_000
    readme = (tmp_path / "README.md").read_text(encoding="utf-8")
    assert "**Everything in this folder is synthetic.**" in readme and ", ".join(CARELESS) in readme
    assert (tmp_path / "rankings.csv").read_text().splitlines()[:2] == [
        "participant_id,group,clip,rank",
        "P001,demonstrations,DC,3",
    ]


def test_validity_filters_remove_exactly_the_careless(result):
    assert sorted(result["validity"]["removed"]) == CARELESS
    total = result["validity"]["total"]
    assert (total["before"], total["after"], total["too_fast"], total["trap_failed"], total["no_licence"]) == (
        90,
        80,
        6,
        5,
        1,
    )
    assert result["validity"]["questionnaire_1"]["after"] == 53 and result["validity"]["questionnaire_2"]["after"] == 27


def test_effects_point_the_way_the_paper_reports(result):
    groups = {g["group"]: g for g in result["groups"]}
    mean = lambda g: {f["clip"]: f["mean_rank"] for f in groups[g]["frequencies"]}
    # 1 = most risky: the least risky clip has the largest mean rank
    assert max(mean("demonstrations"), key=mean("demonstrations").get) == "DC"
    assert max(mean("feedback"), key=mean("feedback").get) == "FC"
    cautious = mean("cautious")
    assert cautious["DC"] < cautious["FC"] < cautious["MC"]  # riskiness DC > FC > MC
    risky = mean("risky")
    assert risky["MR"] < risky["FR"] < risky["DR"]
    pairs = {(p["group"], p["a"], p["b"]): p for g in result["groups"] for p in g["pairwise"]}
    assert pairs[("cautious", "DC", "FC")]["significant"] and pairs[("cautious", "FC", "MC")]["significant"]
    assert not pairs[("risky", "FR", "MR")]["significant"]  # MR slightly above FR, not significant
    assert not pairs[("demonstrations", "DN", "DR")]["significant"]
    correlations = {(p["a"], p["b"]): p for p in result["scores"]["pairs"]}
    assert (
        correlations[("riskiness", "intelligence")]["pearson_r"]
        < 0
        < correlations[("human_likeness", "intelligence")]["pearson_r"]
    )
    assert correlations[("riskiness", "human_likeness")]["pearson_r"] > 0
    assert all(p["pearson_p"] < 0.05 and p["rmcorr_p"] < 0.05 for p in correlations.values())


def test_sample_figures_are_stable(result):
    """The numbers docs/humaneval.md quotes for the sample."""
    demonstrations = result["groups"][0]
    assert demonstrations["friedman"]["statistic"] == pytest.approx(29.320754716981128, abs=1e-6)
    assert demonstrations["friedman"]["kendalls_w"] == pytest.approx(0.2766108935564257, abs=1e-6)
    assert result["style_score"]["all"]["mean"] == pytest.approx(0.6625, abs=1e-9)
    ri = next(p for p in result["scores"]["pairs"] if (p["a"], p["b"]) == ("riskiness", "intelligence"))
    assert ri["pearson_r"] == pytest.approx(-0.6548688930258312, abs=1e-6)


def _broken(sample: Path, tmp_path: Path, name: str, old: str, new: str) -> Path:
    folder = tmp_path / "he"
    shutil.copytree(sample, folder)
    path = folder / name
    text = path.read_text(encoding="utf-8")
    assert old in text
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return folder


@pytest.mark.parametrize(
    "name, old, new, line, field, message",
    [
        ("rankings.csv", "P001,demonstrations,DC,3\n", "", 2, "clip", "no rank for DC"),
        ("rankings.csv", "P001,demonstrations,DC,3", "P001,demonstrations,MC,3", 2, "clip", "is not in group"),
        ("rankings.csv", "P001,demonstrations,DC,3", "P001,demonstrations,DC,4", 2, "rank", "outside 1–3"),
        ("rankings.csv", "P001,demonstrations,DC,3", "P999,demonstrations,DC,3", 2, "participant_id", "not in the"),
        ("rankings.csv", "P001,demonstrations,DC,3", "P001,demos,DC,3", 2, "group", "unknown group"),
        ("scores.csv", "P061,DC,", "P001,DC,", 2, "participant_id", "which has no scores"),
        ("scores.csv", "P061,DN,", "P061,DC,", 3, "clip", "scored DC already on line 2"),
        ("key.csv", "T1,trap,0,4,", "T1,trap,0,,", 14, "expected", "needs the option"),
        ("key.csv", "R1,risky,0,,", "R1,risk,0,,", 2, "kind", "kind must be"),
        ("participants.csv", "P001,1,", "P001,3,", 2, "questionnaire", "outside 1–2"),
    ],
)
def test_bad_input_names_file_line_and_field(sample, tmp_path, name, old, new, line, field, message):
    folder = _broken(sample, tmp_path, name, old, new)
    with pytest.raises(InputError) as caught:
        read_humaneval(folder)
    error = caught.value
    assert Path(error.path).name == name and error.line == line and error.field == field
    assert message in error.message


def test_out_of_range_answers_and_scores(sample, tmp_path):
    folder = _broken(sample, tmp_path, "scores.csv", "\nP061,DC,", "\nP061,DC,11")
    with pytest.raises(InputError) as caught:
        read_humaneval(folder)
    assert (caught.value.line, caught.value.field) == (2, "intelligence") and "outside 0–10" in caught.value.message
    assert str(caught.value).endswith("scores.csv:2: intelligence: 11" + caught.value.message.split("11", 1)[1])


def test_options_change_the_filters(sample):
    data = read_humaneval(sample)
    lenient = analyse(
        data,
        HumanEvalSection(min_answer_time_q1_s=0, min_answer_time_q2_s=0, max_trap_failures=2, require_licence=False),
    )
    assert lenient["validity"]["total"]["after"] == 90
    strict = analyse(data, HumanEvalSection(holm_scope="all"))
    pairs = [p for g in strict["groups"] for p in g["pairwise"]]
    assert len(pairs) == 3 + 6 + 3 + 3
    smallest = min(p["p_value"] for p in pairs)
    assert min(p["p_holm"] for p in pairs) == pytest.approx(15 * smallest)
