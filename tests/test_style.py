"""Cohort statistics, outlier tests and labels: the study's numbers, to the decimal."""

import numpy as np
import pandas as pd
import pytest

from mad_data.core.config import StyleSection
from mad_data.labels import label_driver
from mad_data.stats import esd_test, grubbs_critical, iqr_test, z_test

# Rosner's (1983) example as the NIST/SEMATECH e-Handbook works it (section 1.3.5.17.3)
ROSNER = np.array(
    [
        -0.25,
        0.68,
        0.94,
        1.15,
        1.20,
        1.26,
        1.26,
        1.34,
        1.38,
        1.43,
        1.49,
        1.49,
        1.55,
        1.56,
        1.58,
        1.65,
        1.69,
        1.70,
        1.76,
        1.77,
        1.81,
        1.91,
        1.94,
        1.96,
        1.99,
        2.06,
        2.09,
        2.10,
        2.14,
        2.15,
        2.23,
        2.24,
        2.26,
        2.35,
        2.37,
        2.40,
        2.47,
        2.54,
        2.62,
        2.64,
        2.90,
        2.92,
        2.92,
        2.93,
        3.21,
        3.26,
        3.30,
        3.59,
        3.68,
        4.30,
        4.64,
        5.34,
        5.42,
        6.01,
    ]
)


def test_generalised_esd_reproduces_rosners_example():
    result = esd_test(ROSNER, alpha=0.05, max_outliers=10)
    steps = result.detail["steps"]
    # the handbook truncates to three decimals
    assert [s["statistic"] for s in steps] == pytest.approx(
        [3.118, 2.942, 3.179, 2.810, 2.815, 2.848, 2.279, 2.310, 2.101, 2.067], abs=1e-3
    )
    assert [s["critical"] for s in steps] == pytest.approx(
        [3.158, 3.151, 3.143, 3.136, 3.128, 3.120, 3.111, 3.103, 3.094, 3.085], abs=1e-3
    )
    assert result.detail["outliers"] == 3
    assert sorted(ROSNER[result.outlier].tolist()) == [5.34, 5.42, 6.01]


def test_grubbs_critical_values_match_the_published_table():
    # two-sided, alpha 0.05
    assert [grubbs_critical(n, 0.05) for n in (10, 20, 24, 30)] == pytest.approx([2.290, 2.709, 2.802, 2.908], abs=1e-3)


def test_z_and_iqr_tests():
    values = np.array([1.0, 2.0, 3.0, 4.0, 100.0])
    z = z_test(values, 1.5)
    assert z.outlier.tolist() == [False, False, False, False, True]
    assert z.statistic[4] == pytest.approx((100 - 22) / np.std(values, ddof=1))
    iqr = iqr_test(values, 1.5)
    assert (iqr.detail["q1"], iqr.detail["q3"], iqr.detail["upper_fence"]) == (2.0, 4.0, 7.0)
    assert iqr.outlier.tolist() == [False, False, False, False, True]


def test_label_reasons():
    def judge(style, speed, out, throttle, test="esd", rule="above_mean"):
        return label_driver(style, speed, out, throttle, False, test, rule)

    assert judge("risky", 20.78, True, 25.99).label == "risky"
    assert (
        judge("risky", 2.1, False, 1.0).reason == "questionnaire risky; speed +2.10 %, not an outlier (generalised ESD)"
    )
    assert judge("risky", -3.1, False, 1.0).reason == "questionnaire risky; speed -3.10 %, not above the cohort"
    assert judge("risky", 18.0, True, -1.5).reason == (
        "questionnaire risky; speed +18.00 % (outlier, generalised ESD); throttle -1.50 %, not above the cohort mean"
    )
    assert judge("risky", 18.0, True, -1.5, rule="ignore").label == "risky"
    assert judge("risky", 18.0, True, 1.5, rule="outlier").label == "unlabelled"
    assert judge("cautious", -19.53, True, -9.05).reason == (
        "questionnaire cautious; speed -19.53 % (outlier, generalised ESD); throttle -9.05 %"
    )
    assert (
        judge("none", 19.0, True, 9.0).reason
        == "questionnaire reports no style; speed +19.00 % (outlier, generalised ESD)"
    )
    assert judge(None, 1.0, False, 1.0).label == "unlabelled"
    assert judge("risky", None, False, None).reason == "no driving data (no speed samples)"


def test_the_study_cohort_is_labelled_as_published(built):
    """The sample is built from CAN logs calibrated to the study's figures: the default rule must
    label exactly the three fast drivers risky and the two slow ones cautious."""
    drivers = pd.read_csv(built / "drivers.csv").set_index("driver_id")
    assert sorted(drivers.index[drivers.label == "risky"]) == ["D03", "D11", "D17"]
    assert sorted(drivers.index[drivers.label == "cautious"]) == ["D08", "D20"]
    assert f"{drivers.mean_speed_mps.mean():.2f}" == "6.40" and f"{drivers.mean_throttle_pct.mean():.2f}" == "23.09"
    order = ["D03", "D11", "D17", "D08", "D20"]
    assert [f"{drivers.loc[d, 'speed_dev_pct']:+.2f}" for d in order] == [
        "+20.78",
        "+17.19",
        "+15.78",
        "-19.53",
        "-17.50",
    ]
    assert [f"{drivers.loc[d, 'throttle_dev_pct']:+.2f}" for d in order] == [
        "+25.99",
        "+5.76",
        "+5.54",
        "-9.05",
        "-7.58",
    ]
    assert drivers.loc["D03", "label_reason"] == (
        "questionnaire risky; speed +20.78 % (outlier, generalised ESD); throttle +25.99 %"
    )
    # the questionnaire claims a style the driving does not show: unlabelled, with the reason
    assert drivers.loc["D05", "mdsi_style"] == "risky" and drivers.loc["D05", "label"] == "unlabelled"
    assert drivers.loc["D05", "label_reason"] == "questionnaire risky; speed -3.10 %, not above the cohort"
    assert drivers.loc["D14", "label_reason"] == "questionnaire cautious; speed +0.08 %, not below the cohort"
    # masking: a plain z-score misses D11 and D17, the generalised ESD does not
    assert drivers.speed_z_outlier[order].tolist() == [True, False, False, True, True]
    assert drivers.speed_esd_outlier.sum() == 5 and drivers.speed_esd_outlier[order].all()


def test_style_options_validate():
    assert StyleSection().speed_test == "esd" and StyleSection().throttle_rule == "above_mean"
    with pytest.raises(ValueError):
        StyleSection(speed_test="dixon")


def test_answers_from_a_driver_not_in_the_roster_stop_the_build(tmp_path, raw_copy):
    from mad_data.core.errors import InputError
    from mad_data.engine.runner import run_build
    from mad_data.study_plan.plan import plan

    answers = raw_copy / "mdsi" / "answers.csv"
    lines = answers.read_text().splitlines()
    lines.append("D99" + lines[-1][3:])
    answers.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as caught:
        run_build(raw_copy, tmp_path / "out", plan, jobs=2)
    error = caught.value
    assert (error.path, error.line, error.field) == (str(answers), 26, "driver_id")
    assert error.message == "driver D99 answered the MDSI but is not in drivers.csv"


def test_driver_without_answers_is_unlabelled_with_the_reason(tmp_path, raw_copy, built):
    import json
    import shutil

    from mad_data.engine.runner import run_build
    from mad_data.study_plan.plan import plan

    answers = raw_copy / "mdsi" / "answers.csv"
    answers.write_text(
        "".join(line for line in answers.read_text().splitlines(keepends=True) if not line.startswith("D03,"))
    )
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    result = run_build(raw_copy, out, plan, jobs=1)
    assert result.ran == ["drivers", "demonstrations", "report"]
    drivers = pd.read_csv(out / "drivers.csv").set_index("driver_id")
    assert drivers.loc["D03", "label"] == "unlabelled"
    assert drivers.loc["D03", "label_reason"] == ("no MDSI style (questionnaire missing or incomplete); speed +20.78 %")
    assert pd.isna(drivers.loc["D03", "mdsi_style"]) and drivers.loc["D03", "mdsi_answered"] == 0
    cohort = json.loads((out / "cohort.json").read_text())
    assert cohort["warnings"] == ["driver D03: no MDSI answers in mdsi/answers.csv"]
    assert result.warnings == cohort["warnings"]
    assert cohort["labels"]["risky"] == ["D11", "D17"]
