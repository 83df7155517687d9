"""Label sensitivity and the drivers' questionnaire counts: exact labels and counts on the sample."""

from __future__ import annotations

import csv
import json

import pytest

from conftest import PROCESSED, RAW
from mad_data.labels import assess_cohort, label_sensitivity, sensitivity_grid
from mad_data.study_plan.config import StyleSection, load_config
from mad_data.survey.mdsi import DriverScores, study_mdsi

FIVE = {"risky": ["D03", "D11", "D17"], "cautious": ["D08", "D20"]}
NONE: dict = {"risky": [], "cautious": []}


@pytest.fixture(scope="module")
def sample():
    """The sample's driver means (from the committed build) and MDSI scores."""
    with open(PROCESSED / "drivers.csv", newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    table = [
        {
            "driver_id": r["driver_id"],
            "group": r["group"],
            "mean_speed_mps": float(r["mean_speed_mps"]),
            "mean_throttle_pct": float(r["mean_throttle_pct"]),
        }
        for r in rows
    ]
    config = load_config(RAW)
    _, scores = study_mdsi(RAW, config, {r["driver_id"] for r in rows})
    return table, scores, config.style


@pytest.fixture(scope="module")
def assessed(sample):
    table, scores, style = sample
    return assess_cohort(table, scores, style)


def cell(sensitivity, test, **parameters):
    found = [c for c in sensitivity["grid"] if c["test"] == test and all(c[k] == v for k, v in parameters.items())]
    assert len(found) == 1, (test, parameters)
    return found[0]


def test_esd_labels_depend_on_max_outliers_as_reported(assessed):
    s = assessed[1]["sensitivity"]
    for m in (1, 2, 3):
        assert cell(s, "esd", alpha=0.05, max_outliers=m)["labels"] == NONE
        assert cell(s, "esd", alpha=0.05, max_outliers=m)["speed_outliers"] == 0
    four = cell(s, "esd", alpha=0.05, max_outliers=4)
    assert four["labels"] == {"risky": ["D03", "D11"], "cautious": ["D08", "D20"]}
    assert (four["speed_outliers"], four["changed"]) == (4, ["D17"])
    for m in (5, 6, 7, 8):
        assert cell(s, "esd", alpha=0.05, max_outliers=m)["labels"] == FIVE
    # alpha moves the edge: at 0.10 three steps already find D03, D08, D20; at 0.01 four find none
    assert cell(s, "esd", alpha=0.10, max_outliers=3)["labels"] == {"risky": ["D03"], "cautious": ["D08", "D20"]}
    assert cell(s, "esd", alpha=0.01, max_outliers=4)["labels"] == NONE
    assert cell(s, "esd", alpha=0.01, max_outliers=5)["labels"] == FIVE
    configured = [c for c in s["grid"] if c["configured"]]
    assert [(c["test"], c["alpha"], c["max_outliers"]) for c in configured] == [("esd", 0.05, 6)]


def test_the_other_two_tests(assessed):
    s = assessed[1]["sensitivity"]
    assert cell(s, "z", z_threshold=2.0)["labels"] == {"risky": ["D03"], "cautious": ["D08", "D20"]}
    assert cell(s, "z", z_threshold=2.5)["labels"] == NONE and cell(s, "z", z_threshold=3.0)["labels"] == NONE
    for k in (1.0, 1.5, 3.0):
        assert cell(s, "iqr", iqr_k=k)["labels"] == FIVE


def test_how_many_drivers_keep_their_label(assessed):
    s = assessed[1]["sensitivity"]
    assert (s["n"], s["settings"], s["drivers"], s["stable"]) == (24, 30, 24, 19)
    assert {t: f["stable"] for t, f in s["by_test"].items()} == {"esd": 19, "z": 19, "iqr": 24}
    assert {t: f["settings"] for t, f in s["by_test"].items()} == {"esd": 24, "z": 3, "iqr": 3}
    assert [(c["driver_id"], c["label"], c["kept"], c["unlabelled"]) for c in s["changing"]] == [
        ("D03", "risky", 19, 11),
        ("D08", "cautious", 19, 11),
        ("D11", "risky", 17, 13),
        ("D17", "risky", 15, 15),
        ("D20", "cautious", 19, 11),
    ]


def test_esd_warns_below_25_drivers(assessed, sample):
    notes = assessed[1]["sensitivity"]["notes"]
    assert len(notes) == 1 and notes[0].startswith("n = 24 drivers is below 25: the generalised ESD's critical")
    table, scores, style = sample
    extra = [
        {"driver_id": "D25", "group": "ordinary", "mean_speed_mps": 6.4, "mean_throttle_pct": 23.0},
    ]
    assert label_sensitivity(table + extra, scores, style)["notes"] == []
    assert label_sensitivity(table[:2], scores, style) == {
        "note": "fewer than 3 drivers with speed data: no outlier tests, no sensitivity"
    }


def test_configured_values_outside_the_grid_join_it():
    style = StyleSection(alpha=0.2, max_outliers=10, z_threshold=1.5, iqr_k=2.0, speed_test="z")
    cells = sensitivity_grid(style, 24)
    assert sorted({c["alpha"] for c in cells if c["test"] == "esd"}) == [0.01, 0.05, 0.1, 0.2]
    assert sorted({c["max_outliers"] for c in cells if c["test"] == "esd"}) == [1, 2, 3, 4, 5, 6, 7, 8, 10]
    assert [c["z_threshold"] for c in cells if c["test"] == "z"] == [1.5, 2.0, 2.5, 3.0]
    assert [c["iqr_k"] for c in cells if c["test"] == "iqr"] == [1.0, 1.5, 2.0, 3.0]
    assert [c for c in cells if c["configured"]] == [{"test": "z", "z_threshold": 1.5, "configured": True}]


def test_questionnaire_before_and_after_the_rule(assessed, sample):
    counts = assessed[1]["questionnaire"]
    assert counts["all"] == {
        "drivers": 24,
        "mdsi_answered": 24,
        "reported": {"risky": 5, "cautious": 3, "none": 16, "missing": 0},
        "labelled_by_rule": {"risky": 3, "cautious": 2, "unlabelled": 19},
    }
    ordinary, professional = counts["groups"]["ordinary"], counts["groups"]["professional"]
    assert (ordinary["drivers"], ordinary["reported"], ordinary["labelled_by_rule"]) == (
        16,
        {"risky": 4, "cautious": 2, "none": 10, "missing": 0},
        {"risky": 2, "cautious": 1, "unlabelled": 13},
    )
    assert (professional["drivers"], professional["reported"], professional["labelled_by_rule"]) == (
        8,
        {"risky": 1, "cautious": 1, "none": 6, "missing": 0},
        {"risky": 1, "cautious": 1, "unlabelled": 6},
    )
    table, scores, style = sample
    fewer = {d: s for d, s in scores.items() if d not in ("D03", "D07")}
    fewer["D07"] = DriverScores({}, {}, None, None, "none")  # answered, but no style score
    _, cohort = assess_cohort(table, fewer, style)
    assert cohort["questionnaire"]["all"]["mdsi_answered"] == 23
    assert cohort["questionnaire"]["all"]["reported"] == {"risky": 4, "cautious": 3, "none": 15, "missing": 2}
    assert cohort["questionnaire"]["all"]["labelled_by_rule"]["risky"] == 2  # D03 no longer labelled


def test_the_committed_cohort_json_carries_them(assessed):
    committed = json.loads((PROCESSED / "cohort.json").read_text(encoding="utf-8"))
    expected = json.loads(json.dumps({k: assessed[1][k] for k in ("sensitivity", "questionnaire")}, sort_keys=True))
    assert committed["sensitivity"] == expected["sensitivity"]
    assert committed["questionnaire"] == expected["questionnaire"]


def test_the_build_report_shows_them():
    report = json.loads((PROCESSED / "report" / "report.json").read_text(encoding="utf-8"))
    cohort = report["sections"]["cohort"]
    numbers = cohort["numbers"]["sensitivity"]
    assert (numbers["stable"], numbers["drivers"], numbers["settings"]) == (19, 24, 30)
    assert numbers["by_test"] == {"esd": 19, "iqr": 24, "z": 19}
    assert numbers["sentence"].endswith(
        "Generalised ESD at alpha 0.05: max_outliers 1–3 labels no one; max_outliers 4 labels D03, D11 risky and "
        "D08, D20 cautious; max_outliers 5–8 labels D03, D11, D17 risky and D08, D20 cautious."
    )
    text = (PROCESSED / "report" / "index.md").read_text(encoding="utf-8")
    assert "Caveat: n = 24 drivers is below 25" in text
    rows = cohort["tables"]["cohort_label_sensitivity"]["rows"]
    assert len(rows) == 30
    assert rows[11] == {
        "test": "generalised ESD",
        "alpha": 0.05,
        "parameter": "max. outliers = 4",
        "speed_outliers": 4,
        "risky": "D03, D11",
        "cautious": "D08, D20",
        "changed": "D17",
        "configured": False,
    }
    questionnaire = cohort["tables"]["cohort_questionnaire"]["rows"]
    assert [r["group"] for r in questionnaire] == ["ordinary", "professional", "all"]
    assert questionnaire[2] == {
        "group": "all",
        "drivers": 24,
        "mdsi_answered": 24,
        "reported_risky": 5,
        "reported_cautious": 3,
        "reported_none": 16,
        "reported_missing": 0,
        "labelled_risky": 3,
        "labelled_cautious": 2,
        "labelled_unlabelled": 19,
    }
