"""Studies as researchers have them: stages by their inputs, labels given by hand, the
driving-only label rule, the published interview spreadsheet."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pandas as pd
import pytest

from mad_data.core.errors import InputError
from mad_data.engine.runner import run_build
from mad_data.study_plan.plan import plan

ROOT = Path(__file__).resolve().parents[1]
RAW = ROOT / "raw"
PROCESSED = ROOT / "processed"
SPREADSHEET = ROOT.parent / "shared" / "data" / "driving-thinking" / "driving-thinking.xlsx"


def _drop_section(toml: Path, name: str) -> None:
    """Remove ``[name]`` and its sub-tables from a mad-data.toml."""
    text = toml.read_text(encoding="utf-8")
    text = re.sub(rf"(?ms)^\[{name}(\.[^\]]*)?\]\n.*?(?=^\[(?!{name}[\].]))", "", text)
    toml.write_text(text, encoding="utf-8")


@pytest.fixture
def can_only(tmp_path):
    raw = tmp_path / "raw"
    shutil.copytree(RAW, raw, ignore=shutil.ignore_patterns("mdsi", "interviews", "runs", "humaneval"))
    for section in ("mdsi", "interviews"):
        _drop_section(raw / "mad-data.toml", section)
    assert "[mdsi]" not in (raw / "mad-data.toml").read_text() and "[can]" in (raw / "mad-data.toml").read_text()
    return raw


def _labels(processed: Path) -> dict[str, list[str]]:
    return json.loads((processed / "cohort.json").read_text(encoding="utf-8"))["labels"]


def test_can_only_study_with_the_driving_only_rule_labels_the_outliers(can_only, tmp_path):
    text = (can_only / "mad-data.toml").read_text(encoding="utf-8")
    (can_only / "mad-data.toml").write_text(
        text.replace("[style]\n", "[style]\nrequire_questionnaire = false\n"), encoding="utf-8"
    )
    out = tmp_path / "processed"
    result = run_build(can_only, out, plan)
    labels = _labels(out)
    assert labels["risky"] == ["D03", "D11", "D17"]
    assert labels["cautious"] == ["D08", "D20"]
    assert "demonstrations" not in result.ran and not (out / "demonstrations").exists()
    drivers = pd.read_csv(out / "drivers.csv").set_index("driver_id")
    assert drivers.loc["D03", "label_reason"].startswith("driving only; speed +")
    assert set(drivers["label_source"]) == {"computed"}
    assert not any(
        c.startswith("mdsi_") and c != "mdsi_answered" and not c.endswith(("_score", "_style")) for c in drivers.columns
    )
    skipped = [w for w in result.warnings if w.startswith(("no MDSI", "no interviews"))]
    assert len(skipped) == 2 and "demonstrations and prompts skipped" in skipped[1]


def test_can_only_study_with_the_default_rule_labels_no_one(can_only, tmp_path):
    out = tmp_path / "processed"
    result = run_build(can_only, out, plan)
    assert _labels(out)["risky"] == [] and _labels(out)["cautious"] == []
    assert any("require_questionnaire = true" in w for w in result.warnings)
    reasons = set(pd.read_csv(out / "drivers.csv")["label_reason"].str.split(";").str[0])
    assert reasons == {"no MDSI style (questionnaire missing or incomplete)"}


def test_mdsi_named_in_the_config_and_missing_is_an_error(can_only, tmp_path):
    (can_only / "mad-data.toml").write_text(
        (can_only / "mad-data.toml").read_text(encoding="utf-8") + '\n[mdsi]\nanswers = "mdsi/answers.csv"\n',
        encoding="utf-8",
    )
    with pytest.raises(InputError, match="mdsi/answers.csv' not found") as info:
        run_build(can_only, tmp_path / "processed", plan)
    assert info.value.field == "mdsi.answers"


def test_given_labels_win_and_disagreements_are_listed(tmp_path):
    raw = tmp_path / "raw"
    shutil.copytree(RAW, raw, ignore=shutil.ignore_patterns("runs", "humaneval"))
    roster = pd.read_csv(raw / "drivers.csv", dtype=str)
    roster["label"] = ""
    roster.loc[roster.driver_id == "D03", "label"] = "risky"  # agrees with the rule
    roster.loc[roster.driver_id == "D01", "label"] = "cautious"  # the rule leaves D01 unlabelled
    roster.to_csv(raw / "drivers.csv", index=False)
    out = tmp_path / "processed"
    result = run_build(raw, out, plan)
    drivers = pd.read_csv(out / "drivers.csv").set_index("driver_id")
    assert drivers.loc["D01", ["label", "computed_label", "label_source"]].tolist() == [
        "cautious",
        "unlabelled",
        "given",
    ]
    assert drivers.loc["D03", ["label", "computed_label", "label_source"]].tolist() == ["risky", "risky", "given"]
    assert drivers.loc["D11", ["label", "label_source"]].tolist() == ["risky", "computed"]
    assert drivers.loc["D01", "label_reason"].startswith("given in drivers.csv; the rule: unlabelled (")
    assert [w for w in result.warnings if w.startswith("given labels")] == [
        "given labels disagree with the label rule for 1 driver(s): D01 given cautious, computed unlabelled"
    ]
    assert "D01" in _labels(out)["cautious"]


def test_a_can_log_named_in_drivers_csv_and_missing_is_still_an_error(tmp_path):
    raw = tmp_path / "raw"
    shutil.copytree(RAW, raw, ignore=shutil.ignore_patterns("runs", "humaneval"))
    (raw / "can" / "D05.asc.gz").unlink()
    with pytest.raises(InputError, match="CAN log 'can/D05.asc.gz' not found") as info:
        run_build(raw, tmp_path / "processed", plan)
    assert info.value.line == 6 and info.value.field == "can_log"


def test_a_label_outside_risky_and_cautious_names_its_line(tmp_path):
    raw = tmp_path / "raw"
    raw.mkdir()
    (raw / "mad-data.toml").write_text('[study]\nname = "x"\n', encoding="utf-8")
    (raw / "drivers.csv").write_text("driver_id,group,label\nD01,ordinary,risky\nD02,ordinary,wild\n")
    with pytest.raises(InputError, match="risky") as info:
        run_build(raw, tmp_path / "processed", plan)
    assert info.value.line == 3 and info.value.field == "label"


@pytest.mark.skipif(not SPREADSHEET.is_file(), reason=f"{SPREADSHEET} not present (../shared/data)")
def test_published_spreadsheet_with_labels_only_builds_demonstrations_of_the_labelled(tmp_path):
    raw = tmp_path / "raw"
    (raw / "interviews").mkdir(parents=True)
    shutil.copy(SPREADSHEET, raw / "interviews" / "driving-thinking.xlsx")
    (raw / "mad-data.toml").write_text('[study]\nname = "driving-thinking"\n', encoding="utf-8")
    given = {"D03": "risky", "D11": "risky", "D08": "cautious", "D20": "cautious"}
    rows = [f"D{n:02d},ordinary,{given.get(f'D{n:02d}', '')}" for n in range(1, 25)]
    (raw / "drivers.csv").write_text("driver_id,group,label\n" + "\n".join(rows) + "\n", encoding="utf-8")
    out = tmp_path / "processed"
    result = run_build(raw, out, plan)
    assert "demonstrations" in result.ran
    drivers = pd.read_csv(out / "drivers.csv", dtype=str, keep_default_na=False).set_index("driver_id")
    assert drivers.loc["D03", ["label", "label_source", "computed_label"]].tolist() == ["risky", "given", ""]
    assert drivers.loc["D01", ["label", "label_source"]].tolist() == ["unlabelled", "computed"]
    for style, expected in (("risky", {"D03", "D11"}), ("cautious", {"D08", "D20"})):
        lines = (out / "demonstrations" / f"{style}.jsonl").read_text(encoding="utf-8").splitlines()
        assert lines, style
        chosen = {json.loads(line)["driver_id"] for line in lines}
        # only the labelled drivers' units (ranked by quality, so one driver may give all k), k of them
        assert chosen <= expected and len(lines) == 4, style
    for name in ("demonstration_risky.txt", "demonstration_cautious.txt", "feedback_risky.txt"):
        assert (out / "prompts" / name).stat().st_size > 0
    assert any(w.startswith("no CAN logs") for w in result.warnings)
    assert any(w.startswith("no MDSI answers") for w in result.warnings)


def test_unmapped_throttle_leaves_the_throttle_part_of_the_rule_out(can_only, tmp_path):
    toml = can_only / "mad-data.toml"
    text = toml.read_text(encoding="utf-8").replace("[style]\n", "[style]\nrequire_questionnaire = false\n")
    start = text.index("[can.channels.throttle_pct]")
    end = text.index("\n[", start + 1)
    toml.write_text(text[:start] + text[end + 1 :], encoding="utf-8")
    out = tmp_path / "processed"
    run_build(can_only, out, plan)
    drivers = pd.read_csv(out / "drivers.csv").set_index("driver_id")
    assert drivers["mean_throttle_pct"].isna().all()
    assert _labels(out)["risky"] == ["D03", "D11", "D17"] and _labels(out)["cautious"] == ["D08", "D20"]
    assert "throttle" in drivers.loc["D03", "label_reason"]


def test_can_and_mdsi_without_interviews_builds_the_driver_table_and_labels(tmp_path):
    raw = tmp_path / "raw"
    shutil.copytree(RAW, raw, ignore=shutil.ignore_patterns("interviews", "runs", "humaneval"))
    _drop_section(raw / "mad-data.toml", "interviews")
    out = tmp_path / "processed"
    result = run_build(raw, out, plan)
    assert _labels(out)["risky"] == ["D03", "D11", "D17"] and _labels(out)["cautious"] == ["D08", "D20"]
    assert (out / "drivers.csv").read_bytes() == (PROCESSED / "drivers.csv").read_bytes()
    assert not (out / "demonstrations").exists()
    assert [w for w in result.warnings if w.startswith("no interviews")] != []
