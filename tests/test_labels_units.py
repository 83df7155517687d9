"""Labels that say what the number is (issue 23, point 5 and the smaller points): the ESD step p
named as such, the paper's throttle claim tested from the data, the time base in every label,
the speed/waypoint distance disagreement warned about, one label per estimand, the paper's units."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from mad_data.core.records import DriverRow, p_column
from mad_data.report.cohort import throttle_claim
from mad_data.report.document import Paragraph, Table

REPO = Path(__file__).resolve().parents[1]


def _driver(driver_id, label, dev, flagged):
    return {"driver_id": driver_id, "label": label, "throttle_dev_pct": dev, "throttle_outlier": flagged}


def test_esd_p_is_named_the_step_p():
    fields = DriverRow.model_fields
    assert p_column("speed", "esd") == "speed_esd_step_p" and p_column("throttle", "z") == "throttle_z_p"
    assert "speed_esd_step_p" in fields and "throttle_esd_step_p" in fields
    assert "speed_esd_p" not in fields and "throttle_esd_p" not in fields
    assert fields["speed_esd_step_p"].description.startswith(
        "generalised ESD: the two-sided Grubbs p (Bonferroni bound) of the step that removed the driver, "
        "not the p of the outlier decision (formerly speed_esd_p / throttle_esd_p)"
    )
    schema = (REPO / "schemas" / "driver_row.schema.json").read_text(encoding="utf-8")
    assert '"speed_esd_step_p"' in schema and '"speed_esd_p"' not in schema


def test_built_drivers_csv_has_the_step_p(built):
    with (built / "drivers.csv").open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert "speed_esd_p" not in rows[0] and "throttle_esd_step_p" in rows[0]
    d03 = next(r for r in rows if r["driver_id"] == "D03")
    assert float(d03["throttle_esd_step_p"]) < 1e-5 and d03["throttle_esd_outlier"] == "True"


def test_throttle_claim_does_not_hold_on_the_sample(built):
    from mad_data.report.cohort import cohort_section
    from mad_data.report.document import Formats
    from mad_data.report.inputs import Inputs

    section = cohort_section(built, Inputs(), Formats(), None, 100)
    claim = section.numbers["throttle_claim"]
    assert (claim["above"], claim["below"], claim["holds"]) == (["D03"], [], False)
    assert claim["not_flagged"] == ["D11", "D17"]
    text = [b.text for b in section.blocks if isinstance(b, Paragraph)]
    assert (
        "Throttle, tested: the paper reports its risky drivers' throttle as significantly above the average. "
        "The throttle outlier test (generalised ESD) flags D03 above the cohort mean and none below it. Of the "
        "3 drivers labelled risky (D03, D11, D17), 1 is flagged, so the claim does not hold for throttle in these "
        "data: D11 (+5.76 % against the mean), D17 (+5.54 % against the mean) are not flagged."
    ) in text


def test_throttle_claim_is_computed_not_written():
    drivers = [
        _driver("D01", "risky", 20.0, True),
        _driver("D02", "risky", 9.0, True),
        _driver("D03", "cautious", -9, True),
    ]
    claim = throttle_claim(drivers, "z")
    assert claim["holds"] is True and claim["below"] == ["D03"]
    assert claim["text"].endswith(
        "The throttle outlier test (z-score) flags D01, D02 above the cohort mean and D03 below it. Every driver "
        "labelled risky (D01, D02) is flagged above the mean: the claim holds."
    )
    assert throttle_claim([_driver("D01", "unlabelled", 1.0, False)], "esd")["holds"] is None


# -- time base, distance disagreement, estimands, the paper's units ------------------------------


def _evaluate(tmp_path_factory, time_base: str):
    import shutil

    from mad_data.evaluate.api import evaluate, load_options

    folder = tmp_path_factory.mktemp(f"runs_{time_base}")
    for condition in ("DC", "DR", "MC"):  # MC: the slowest simulator of the sample
        shutil.copytree(REPO / "raw" / "runs" / condition, folder / condition)
    toml = (REPO / "raw" / "runs" / "mad-data.toml").read_text(encoding="utf-8")
    (folder / "mad-data.toml").write_text(toml.replace('time_base = "sim"', f'time_base = "{time_base}"'), "utf-8")
    options, _ = load_options(folder / "mad-data.toml")
    assert options.time_base == time_base
    return evaluate(folder, options).metrics


@pytest.fixture(scope="module")
def wall(tmp_path_factory):
    return _evaluate(tmp_path_factory, "wall")


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    return _evaluate(tmp_path_factory, "sim")


def _section(metrics, monkeypatch):
    from mad_data.report import evaluation as ev
    from mad_data.report.document import Formats

    monkeypatch.setattr(ev, "read_metrics", lambda results, inputs: metrics)
    return ev.evaluation_section(Path("."), None, Formats(), None, 100)


def _tables(section):
    return {b.name: b for b in section.blocks if isinstance(b, Table)}


def _text(section):
    return " ".join(b.text for b in section.blocks if isinstance(b, Paragraph))


def test_distance_disagreement_note_names_run_and_both_distances():
    from mad_data.evaluate.timebase import distance_disagreement

    note = distance_disagreement("DC/run-01", 4387.4, 684.0, "wall", 0.2)
    assert note == (
        "DC/run-01: distance by speed 4,387 m is 6.41× the distance by waypoints 684 m (more than 2× apart): "
        'time_base = "wall" integrates speed over wall-clock seconds while the simulator ran at sim_per_wall 0.20 '
        "(simulator seconds per wall second), which inflates the speed distance about 5.0×; "
        'time_base = "sim" integrates over simulator time'
    )
    assert distance_disagreement("MC/run-01", 708.0, 526.0, "sim", 0.13) is None  # 1.35×: the open segment
    assert distance_disagreement("X", 100.0, 300.0, "sim", 1.0).endswith(
        "check canbus_speed_unit, waypoint_spacing_m and the simulator clock"
    )
    assert distance_disagreement("X", 100.0, None, "wall", 0.2) is None


def test_wall_time_base_warns_in_the_run_notes(wall, sim):
    dc1 = next(r for r in wall.runs if r.run_id == "DC/run-01")
    assert round(dc1.distance_speed_m) == 4387 and dc1.distance_waypoints_m == 684.0
    assert any(
        n.startswith("DC/run-01: distance by speed 4,387 m is 6.41× the distance by waypoints 684 m") for n in dc1.notes
    )
    assert all(any("distance by speed" in n for n in r.notes) for r in wall.runs if r.status != "failed")
    assert not any("distance by speed" in n for r in sim.runs for n in r.notes)


def test_wall_labels_follow_the_time_base_and_the_report_warns(wall, monkeypatch):
    section = _section(wall, monkeypatch)
    text = _text(section)
    assert "simulator minutes and" not in text.split("The paper reports")[0]
    assert 'wall-clock minutes on the time base (wall-clock time: time_base = "wall")' in text
    driving = _tables(section)["evaluation_driving"]
    assert [c.header() for c in driving.columns][3] == "wall clock (time base) (min)"
    assert "simulator (min)" not in [c.header() for c in driving.columns]
    assert "wall-clock minutes on the time base" in driving.caption
    assert "Warning: in 9 run(s) the distance integrated from speed and the distance by waypoints disagree" in text
    assert "DC/run-01 4,387 m by speed vs 684 m by waypoints" in text
    assert "in wall-clock minutes of the time base" in _tables(section)["evaluation_per_minute"].caption
    assert section.numbers["distance_warnings"][0].startswith("DC/run-01: distance by speed 4,387 m")


def test_sim_labels_unchanged_and_no_warning(sim, monkeypatch):
    section = _section(sim, monkeypatch)
    assert [c.header() for c in _tables(section)["evaluation_driving"].columns][3] == "simulator (min)"
    assert "Warning" not in _text(section) and section.numbers["distance_warnings"] == []


def test_one_label_one_estimand_and_the_papers_units(sim, monkeypatch):
    from mad_data.report.document import Formats, table_latex, table_markdown

    tables = _tables(_section(sim, monkeypatch))
    means = tables["evaluation_means"]
    headers = [c.header() for c in means.columns]
    assert headers[2] == "throttle, pooled over moving samples (%)" and headers[3] == "sd of run means (%)"
    assert headers[8] == "speed, pooled over moving samples (km/h)"
    minute = [c.header() for c in tables["evaluation_per_minute"].columns]
    assert minute[5] == "throttle, mean of runs' per-minute means (%)"
    assert "throttle (%)" not in headers + minute
    assert "throttle, pooled over moving samples (\\%)" in table_latex(means, Formats())
    assert "| throttle, pooled over moving samples (%) |" in table_markdown(means, Formats())
    dc = next(r for r in means.rows if r[0] == "DC")
    assert dc[8] == pytest.approx(dc[6] * 3.6, abs=1e-12)
    separation = tables["evaluation_separation"]
    estimand = {(r[0], r[1]): r[3] for r in separation.rows}
    assert estimand[("demonstrations", "throttle")] == "mean of run means"
    assert estimand[("demonstrations", "collisions_per_km_study")] == "pooled: Σ collisions / Σ distance"
    style = [c.header() for c in tables["evaluation_style_check"].columns]
    assert "throttle diff., run means (%)" in style and "speed diff., run means (m/s)" in style
    collisions = tables["evaluation_collisions"]
    assert collisions.columns[5].header() == "study rate, paper's unit (1/m)"
    row = collisions.rows[0]
    assert row[5] == pytest.approx(row[4] / 1000, abs=1e-15)


def test_the_papers_rank_direction(tmp_path):
    from mad_data.report.document import Formats
    from mad_data.report.humaneval import humaneval_section
    from mad_data.report.inputs import Inputs
    from mad_data.sample.humaneval import write_humaneval
    from mad_data.survey.humaneval import HumanEvalSection

    write_humaneval(tmp_path)
    section = humaneval_section(tmp_path, Inputs(), Formats(), None, 100, HumanEvalSection())
    table = _tables(section)["humaneval_rank_frequencies"]
    labels = [c.label for c in table.columns]
    assert labels[-2:] == ["mean rank (1 = most risky)", "mean ranking, paper's direction (higher = more risky)"]
    for row in table.rows:
        k = 4 if row[0] == "feedback" else 3
        assert row[-1] == pytest.approx(k + 1 - row[-2], abs=1e-12)
