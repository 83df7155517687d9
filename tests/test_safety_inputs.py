"""Hostile inputs (issue 12): each is generated here and must give an InputError naming the file
and line or field (the CLI: exit 2, one ``error:`` line, no traceback), never a traceback, a
silent wrong result, or gigabytes."""

import shutil
import subprocess
import sys
import zipfile

import pytest

from conftest import RAW
from mad_data.core.errors import InputError
from mad_data.core.roster import read_drivers
from mad_data.demos.prompts import inject, parse_unit
from mad_data.interviews import InterviewOptions, read_interviews, read_xlsx
from mad_data.interviews.segment import segment
from mad_data.study_plan.config import load_config
from mad_data.survey.humaneval import HumanEvalSection, read_humaneval
from mad_data.survey.mdsi import read_answers, read_key

HEADS = ["司机编号/工况类别", "转弯", "进入主路"]


def run(*args):
    return subprocess.run([sys.executable, "-m", "mad_data", *map(str, args)], capture_output=True, text=True)


def one_error(result, *parts):
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.stderr
    for part in parts:
        assert part in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def study(tmp_path):
    raw = tmp_path / "raw"
    shutil.copytree(RAW, raw)
    return raw


def workbook(path, rows):
    import openpyxl

    book = openpyxl.Workbook(write_only=True)
    sheet = book.create_sheet("S")
    for row in rows:
        sheet.append(row)
    book.save(path)
    return path


# --- 1. spreadsheets: cost bounded by what is kept ---------------------------------------------


def test_xlsx_with_too_many_units_is_refused_naming_the_limit(tmp_path):
    path = workbook(tmp_path / "many.xlsx", [HEADS] + [[f"D{r:04d}", "a//" * 60 + "b", "c"] for r in range(1, 400)])
    with pytest.raises(InputError) as info:
        read_xlsx(path, InterviewOptions(max_units=5000))
    assert "interviews.max_units (5000)" in str(info.value) and str(path) in str(info.value)
    assert "S!B" in str(info.value)


def test_xlsx_cell_longer_than_max_cell_chars_is_refused(tmp_path):
    path = workbook(tmp_path / "long.xlsx", [HEADS, ["D01", "x" * 5000, "y"]])
    with pytest.raises(InputError, match=r"S!B2: 5000 characters, more than interviews.max_cell_chars \(1000\)"):
        read_xlsx(path, InterviewOptions(max_cell_chars=1000))


def test_xlsx_row_number_far_away_is_refused_quickly(tmp_path):
    path = workbook(tmp_path / "plain.xlsx", [HEADS, ["D01", "hello", ""], ["D02", "x", ""]])
    with zipfile.ZipFile(path) as archive:
        parts = {name: archive.read(name) for name in archive.namelist()}
    sheet = next(name for name in parts if name.startswith("xl/worksheets/sheet"))
    parts[sheet] = parts[sheet].replace(b'r="3"', b'r="900000000"').replace(b'A3"', b'A900000000"')
    hostile = tmp_path / "far.xlsx"
    with zipfile.ZipFile(hostile, "w") as archive:
        for name, data in parts.items():
            archive.writestr(name, data)
    with pytest.raises(InputError, match=r"more than interviews.max_cells \(200000\) cells \(an empty row counts"):
        read_xlsx(hostile)


def test_segment_line_numbers_are_unchanged():  # the time it takes: benchmarks/hostile_inputs.py
    text = "A\n" * 20_000
    units = segment(text)
    assert [u.line for u in units[:3]] == [1, 2, 3] and units[-1].line == 20_000


def test_real_spreadsheet_still_reads_the_same():
    path = RAW.parent.parent / "shared" / "data" / "driving-thinking" / "driving-thinking.xlsx"
    if not path.is_file():
        pytest.skip("../shared/data is absent")
    units, warnings = read_xlsx(path)
    assert len(units) == 849 and len(warnings) == 1


# --- 2. symlinks out of the raw folder ---------------------------------------------------------


def test_symlinked_interview_outside_the_raw_folder_is_refused(study, tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("Interviewer: where?\nDriver: the secret text\n", encoding="utf-8")
    link = study / "interviews" / "D99.txt"
    link.symlink_to(secret)
    with pytest.raises(InputError, match="leaves the raw folder"):
        read_interviews(study / "interviews", root=study)
    one_error(run("build", "--raw", study, "--out", tmp_path / "out", "--quiet"), str(link), "leaves the raw folder")
    assert not (tmp_path / "out" / "demonstrations").exists()


def test_symlinked_humaneval_file_outside_its_folder_is_refused(study, tmp_path):
    folder = study / "humaneval"
    outside = tmp_path / "key.csv"
    shutil.move(folder / "key.csv", outside)
    (folder / "key.csv").symlink_to(outside)
    with pytest.raises(InputError, match="leaves the human-evaluation folder"):
        read_humaneval(folder, HumanEvalSection())


# --- 3. silent wrong results -------------------------------------------------------------------


def test_driver_ids_differing_only_in_case_are_refused(study, tmp_path):
    roster = study / "drivers.csv"
    lines = roster.read_text(encoding="utf-8").splitlines()
    lines.append(lines[1].replace("D01", "d01", 1))
    roster.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(InputError) as info:
        read_drivers(study, load_config(study))
    message = str(info.value)
    assert f"drivers.csv:{len(lines)}:" in message and "differs from driver D01 on line 2 only in case" in message
    one_error(run("build", "--raw", study, "--out", tmp_path / "out", "--quiet"), "only in case")


def test_interview_files_differing_only_in_case_are_refused(study):
    folder = study / "interviews"
    shutil.copy(folder / "D01.txt", folder / "d01.txt")
    with pytest.raises(InputError, match=r"d01.txt: its name differs from .*D01.txt only in case"):
        read_interviews(folder, root=study)


def test_prompt_with_two_example_sections_is_refused():
    unit, _ = parse_unit('{"Situation": "Turning at a junction", "Reasoning": "look", "Action": "speed_down"}')
    text = '[PART 1] ROLE\nYou drive.\n[PART 4] EXAMPLE\n{"a": 1}\n[PART 5] EXAMPLE\n{"b": 2}\n'
    with pytest.raises(InputError, match=r"p.txt:5: a second EXAMPLE section \(the first is on line 3\)"):
        inject(text, [unit], "cautious", path="p.txt")


def test_coach_prompt_with_two_good_example_blocks_is_refused():
    unit, _ = parse_unit('{"Situation": "Turning at a junction", "Reasoning": "look", "Action": "speed_down"}')
    text = "[PART 1] COACH\nGood example (01): {}\nother\nGood example (02): {}\n"
    with pytest.raises(InputError, match=r"c.txt:4: a second block of Good example lines"):
        inject(text, [unit], "cautious", path="c.txt")


def test_matplotlib_config_goes_to_a_private_temporary_folder(tmp_path):
    code = (
        "import os; from mad_data.report.figures import new_figure; new_figure(1, 1); "
        "import matplotlib; print(os.environ['MPLCONFIGDIR']); print(matplotlib.get_configdir())"
    )
    env = {"HOME": str(tmp_path / "home"), "PATH": "/usr/bin:/bin"}
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert result.returncode == 0, result.stderr
    folder, configdir = result.stdout.split()
    assert folder == configdir and "mad-data-matplotlib" in folder and not (tmp_path / "home").exists()
    env["MPLCONFIGDIR"] = str(tmp_path / "mine")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert result.stdout.split()[0] == str(tmp_path / "mine")


# --- 4. tracebacks become one line -------------------------------------------------------------


def test_toml_nested_600_deep_is_refused_with_its_line(study, tmp_path):
    config = study / "mad-data.toml"
    text = config.read_text(encoding="utf-8")
    config.write_text(text + "\n[report]\ndeep = " + "[" * 600 + "]" * 600 + "\n", encoding="utf-8")
    line = text.count("\n") + 3
    with pytest.raises(InputError, match=rf"mad-data.toml:{line}: arrays or inline tables nested more than 100 deep"):
        load_config(study)
    one_error(run("build", "--raw", study, "--out", tmp_path / "out", "--quiet"), f"mad-data.toml:{line}:")


def test_report_config_nested_deep_is_refused(tmp_path):
    from mad_data.report.build import load_report_options

    path = tmp_path / "report.toml"
    path.write_text("[report]\nx = " + "{a = " * 600 + "1" + "}" * 600 + "\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"report.toml:2: arrays or inline tables nested"):
        load_report_options(path)


BIG = "x" * 140_000


def test_csv_field_over_the_csv_limit_in_drivers_csv(study, tmp_path):
    roster = study / "drivers.csv"
    roster.write_text(roster.read_text(encoding="utf-8") + f"D99,ordinary,{BIG}\n", encoding="utf-8")
    line = roster.read_text(encoding="utf-8").count("\n")
    with pytest.raises(
        InputError, match=rf"drivers.csv:{line}: not readable as CSV: field larger than field limit \(131072\)"
    ):
        read_drivers(study, load_config(study))
    one_error(run("build", "--raw", study, "--out", tmp_path / "out", "--quiet"), f"drivers.csv:{line}:", "131072")


def test_csv_field_over_the_csv_limit_in_mdsi_files(study):
    key_path = study / "mdsi" / "key.csv"
    key = read_key(key_path)
    answers = study / "mdsi" / "answers.csv"
    answers.write_text(answers.read_text(encoding="utf-8") + f"D99,{BIG}\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"answers.csv:\d+: not readable as CSV: field larger"):
        read_answers(answers, key)
    key_path.write_text(key_path.read_text(encoding="utf-8") + f"{BIG},x,0\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"key.csv:\d+: not readable as CSV: field larger"):
        read_key(key_path)


def test_csv_field_over_the_csv_limit_in_humaneval_and_report_csvs(study, tmp_path):
    from mad_data.report.inputs import read_csv

    folder = study / "humaneval"
    participants = folder / "participants.csv"
    participants.write_text(participants.read_text(encoding="utf-8") + f"{BIG}\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"participants.csv:\d+: not readable as CSV: field larger"):
        read_humaneval(folder, HumanEvalSection())
    other = tmp_path / "t.csv"
    other.write_text(f"a,b\n1,{BIG}\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"t.csv:2: not readable as CSV"):
        read_csv(other, ("a",))


@pytest.mark.parametrize(
    ("pattern", "why"),
    [
        ("(", "not a valid regular expression"),
        ("(a+)+b", "a repeat inside a repeated group"),
        ("(a*)*", "a repeat inside a repeated group"),
        ("(a|ab)*c", "an alternation inside a repeated group"),
    ],
)
def test_bad_or_catastrophic_driver_id_pattern_is_refused_at_load(study, tmp_path, pattern, why):
    config = study / "mad-data.toml"
    text = config.read_text(encoding="utf-8")
    escaped = pattern.replace("\\", "\\\\")
    config.write_text(
        text.replace("[interviews]\n", f'[interviews]\ndriver_id_pattern = "{escaped}"\n', 1), encoding="utf-8"
    )
    line = text[: text.index("[interviews]\n")].count("\n") + 2
    with pytest.raises(InputError, match=rf"mad-data.toml:{line}: interviews.driver_id_pattern: .*{why}"):
        load_config(study)


def test_driver_id_pattern_cli_exit_2(study, tmp_path):
    config = study / "mad-data.toml"
    config.write_text(
        config.read_text(encoding="utf-8").replace("[interviews]\n", '[interviews]\ndriver_id_pattern = "(a+)+b"\n', 1),
        encoding="utf-8",
    )
    one_error(run("build", "--raw", study, "--out", tmp_path / "out", "--quiet"), "interviews.driver_id_pattern")


def test_good_patterns_still_load():
    for pattern in (r"[A-Za-z]\d+", r"D(\d{2})", r"(?:P|D)\d+", r"(ab)+"):
        assert InterviewOptions(driver_id_pattern=pattern).driver_id_pattern == pattern
