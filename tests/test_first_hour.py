"""A study's first hour: `init`, `validate` and the first build hold no traps, and the dataset
card says what the build actually used."""

from __future__ import annotations

import json
import shutil

import pytest

from conftest import PROCESSED, RAW, cli_runner
from mad_data.can.tools import init_study
from mad_data.cli import app
from mad_data.core.errors import InputError
from mad_data.engine.runner import run_build
from mad_data.study_plan.plan import plan
from mad_data.study_plan.validate import validate


def hand_labelled(study):
    init_study(study)
    (study / "drivers.csv").write_text(
        "driver_id,group,can_log,label\nD01,ordinary,,risky\nD02,ordinary,,cautious\nD03,ordinary,,\n",
        encoding="utf-8",
    )
    # the labelled D01 and D02 have no interview here: without allow_fewer the build would stop
    # (issue 22: no prompt file written short); the card is what these tests are about
    with open(study / "mad-data.toml", "a", encoding="utf-8") as config:
        config.write("\n[demos]\nallow_fewer = true\n")
    return study


def test_init_says_how_a_study_without_mdsi_gets_labels_and_what_a_group_is(tmp_path):
    init_study(tmp_path / "s")
    text = (tmp_path / "s" / "mad-data.toml").read_text(encoding="utf-8")
    assert "# [style]\n# require_questionnaire = false\n" in text
    assert "group: ordinary or professional" not in text and "the study's own name" in text


def test_an_empty_interview_folder_is_an_absent_input_with_one_line(tmp_path):
    study = hand_labelled(tmp_path / "s")
    out = tmp_path / "p"
    result = run_build(study, out, plan)
    assert "demonstrations" not in result.ran and not (out / "prompts").exists()
    assert [w for w in result.warnings if w.startswith("no interviews")] == [
        "no interviews (interviews/ is empty): demonstrations and prompts skipped"
    ]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p", "s"]  # no lock file beside the output


def test_validate_of_a_fresh_study_says_what_the_build_will_skip(tmp_path):
    study = hand_labelled(tmp_path / "s")
    done = cli_runner().invoke(app, ["validate", str(study)])
    assert done.exit_code == 0
    warnings = [line for line in done.stderr.splitlines() if line.startswith("warning: no ")]
    assert warnings == [
        "warning: no CAN logs (drivers.csv names none): ingest skipped; no driving statistics, labels only as "
        "given in drivers.csv",
        "warning: no MDSI answers (mdsi/answers.csv or mdsi/key.csv not found): the label rule cannot label "
        "anyone (style.require_questionnaire = true)",
        "warning: no interviews (interviews/ is empty): demonstrations and prompts skipped",
    ]


def test_a_study_names_its_own_groups(tmp_path):
    study = hand_labelled(tmp_path / "s")
    (study / "drivers.csv").write_text(
        "driver_id,group,can_log,label\nD01,novice,,risky\nD02,taxi drivers,,cautious\nD03,novice,,\n",
        encoding="utf-8",
    )
    out = tmp_path / "p"
    run_build(study, out, plan)
    cohort = json.loads((out / "cohort.json").read_text(encoding="utf-8"))
    assert sorted(cohort["questionnaire"]["groups"]) == ["novice", "taxi drivers"]
    assert cohort["questionnaire"]["groups"]["novice"]["drivers"] == 2
    assert "\n| D02 | taxi drivers | " in (out / "report" / "index.md").read_text(encoding="utf-8")
    (study / "drivers.csv").write_text("driver_id,group\nD01,novice\nD02,\n", encoding="utf-8")
    problems = validate(study)
    assert [(p.line, p.field) for p in problems] == [(3, "group")]
    assert problems[0].message.startswith("expected the name of the driver's group, the study's own word")


def _misspell(raw, *pairs):
    toml = raw / "mad-data.toml"
    text = toml.read_text(encoding="utf-8")
    for old, new in pairs:
        assert old in text
        text = text.replace(old, new)
    toml.write_text(text, encoding="utf-8")
    return toml


def test_validate_lists_every_misspelt_signal_with_its_line_and_closest_names(tmp_path):
    raw = tmp_path / "raw"
    shutil.copytree(RAW, raw, ignore=shutil.ignore_patterns("runs", "humaneval", "can"))
    (raw / "can").mkdir()
    shutil.copy(RAW / "can" / "vehicle.dbc", raw / "can" / "vehicle.dbc")
    (raw / "drivers.csv").write_text("driver_id,group\nD01,ordinary\n", encoding="utf-8")
    toml = _misspell(
        raw,
        ('"VEHICLE_SPEED.SPEED"', '"VEHICLE_SPEED.SPEDE"'),
        ('"PEDALS.THROTTLE"', '"PEDAL.THROTTLE"'),
        ('"STEERING.STEER_ANGLE"', '"STEERING.STEER_ANGEL"'),
    )
    lines = toml.read_text(encoding="utf-8").splitlines()

    def line(text: str) -> int:
        return next(n for n, found in enumerate(lines, 1) if found.startswith(f'signal = "{text}"'))

    problems = [str(p) for p in validate(raw)]
    assert problems == [
        f"{toml}:{line('VEHICLE_SPEED.SPEDE')}: can.channels.speed_mps.signal: message VEHICLE_SPEED has no "
        "signal 'SPEDE'; closest: VEHICLE_SPEED.SPEED, VEHICLE_SPEED.SPEED_COUNTER, VEHICLE_SPEED.WHEEL_SPEED_FL",
        f"{toml}:{line('PEDAL.THROTTLE')}: can.channels.throttle_pct.signal: no message 'PEDAL' in vehicle.dbc; "
        "closest: PEDALS.THROTTLE, PEDALS.BRAKE, PEDALS.BRAKE_SWITCH",
        f"{toml}:{line('STEERING.STEER_ANGEL')}: can.channels.steering_deg.signal: message STEERING has no signal "
        "'STEER_ANGEL'; closest: STEERING.STEER_ANGLE, STEERING.STEER_RATE, STEERING.STEER_COUNTER",
    ]


def test_a_unit_error_names_the_config_file_and_line(tmp_path):
    raw = tmp_path / "raw"
    shutil.copytree(RAW, raw, ignore=shutil.ignore_patterns("runs", "humaneval", "can"))
    (raw / "can").mkdir()
    shutil.copy(RAW / "can" / "vehicle.dbc", raw / "can" / "vehicle.dbc")
    (raw / "drivers.csv").write_text("driver_id,group\nD01,ordinary\n", encoding="utf-8")
    toml = _misspell(raw, ('signal = "PEDALS.BRAKE"', 'signal = "PEDALS.BRAKE"\nunit = "bar"'))
    line = toml.read_text(encoding="utf-8").splitlines().index('unit = "bar"') + 1
    assert [str(p) for p in validate(raw)] == [
        f"{toml}:{line}: can.channels.brake_pct.unit: unit 'bar' is a pressure or a count: set full_scale "
        "(the value that counts as 100 %)"
    ]
    assert "<input>" not in str(validate(raw)[0])


def _interview_workbook(path):
    openpyxl = pytest.importorskip("openpyxl")
    book = openpyxl.Workbook()
    sheet = book.active
    sheet.title = "Interviews"
    sheet.append(["司机编号/工况类别", "转弯", "进入主路"])
    sheet.append(
        [
            "D01（普通司机 ordinary driver）",
            "I saw the light turn yellow at the corner, so I sped up to get through before it turned red.",
            "The main road was clear, so I accelerated hard to merge ahead of the truck.",
        ]
    )
    sheet.append(
        [
            "D02（普通司机 ordinary driver）",
            "There were pedestrians at the corner, so I slowed down and waited for them to cross.",
            "A bus was coming on the main road, so I stopped and let it pass before I merged.",
        ]
    )
    sheet.append(["D03（普通司机 ordinary driver）", "I turned at the corner as usual.", None])
    book.save(path)


def test_the_card_of_a_hand_labelled_spreadsheet_study_names_only_what_it_used(tmp_path):
    study = hand_labelled(tmp_path / "s")
    _interview_workbook(study / "interviews" / "interviews.xlsx")
    out = tmp_path / "p"
    result = run_build(study, out, plan)
    assert "demonstrations" in result.ran
    card = (out / "README.md").read_text(encoding="utf-8")
    header, body = card.split("---\n")[1], card.split("---\n", 2)[2]
    assert "questionnaire and the driving agree" not in card
    assert "CAN-bus telemetry" not in card and "MDSI questionnaire)" not in card
    assert "- can-bus" not in header
    assert (
        "2 label(s) were given by hand in the study's drivers.csv and used as given (`label_source` = `given`). "
        "Neither CAN telemetry nor the MDSI questionnaire was used to label anyone." in body
    )
    assert body.startswith(
        "\n# s\n\nDriving-style data for LLM driver agents: a roster of drivers, which of them are labelled risky "
        "or cautious, and the demonstrations - decision processes from their post-drive interviews"
    )
    assert "Labels: 1 risky (D01); 1 cautious (D02); 1 unlabelled." in body
    assert "Demonstrations come from the interviews of labelled drivers only" in body
    assert "- recalled decisions are subjective" in body and "Self-reports" not in body


def test_the_sample_card_is_unchanged_it_uses_can_mdsi_and_the_rule(built):
    card = (built / "README.md").read_text(encoding="utf-8")
    assert "A driver is labelled only when the questionnaire and the driving agree" in card
    assert "given by hand" not in card and "- can-bus" in card
    assert card == (PROCESSED / "README.md").read_text(encoding="utf-8")
    assert (built / "croissant.json").read_bytes() == (PROCESSED / "croissant.json").read_bytes()


def test_init_refuses_a_file(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="exists and is not a folder"):
        init_study(tmp_path / "f")
