"""Labels that say what the number is (issue 23, point 5 and the smaller points): the ESD step p
named as such, the paper's throttle claim tested from the data, the time base in every label,
the speed/waypoint distance disagreement warned about, one label per estimand, the paper's units."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from mad_data.core.records import DriverRow, p_column
from mad_data.report.cohort import throttle_claim
from mad_data.report.document import Paragraph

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


if __name__ == "__main__":  # pragma: no cover
    pytest.main([__file__])
