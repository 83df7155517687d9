"""Hostile inputs, round two (issue 26, point 8): the study config, the study files, permissions.

Every input is generated here from the sample study; each must give one ``error:`` line naming the
file (and line or field) and what was expected, exit 2, and leave the inputs as they were."""

import hashlib
import os
import shutil
import subprocess
import sys

import pytest

from conftest import RAW
from mad_data.core.errors import ConfigError, InputError
from mad_data.core.options import MAX_OPTION_CHARS
from mad_data.study_plan.config import load_config
from mad_data.survey.humaneval import read_humaneval


def run(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "mad_data", *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=120
    )


def one_error(result, *parts):
    assert result.returncode == 2, (result.returncode, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    for part in parts:
        assert part in lines[0], lines[0]
    return lines[0]


def digest(folder):
    """sha256 of every regular file under ``folder`` (links not followed), by relative path."""
    out = {}
    for root, _, files in os.walk(folder):
        for name in files:
            path = os.path.join(root, name)
            if os.path.isfile(path) and not os.path.islink(path):
                with open(path, "rb") as handle:
                    out[os.path.relpath(path, folder)] = hashlib.sha256(handle.read()).hexdigest()
    return out


@pytest.fixture
def study(tmp_path):
    raw = tmp_path / "raw"
    shutil.copytree(RAW, raw, ignore=shutil.ignore_patterns("runs"))
    return raw


def set_config(raw, old, new):
    path = raw / "mad-data.toml"
    text = path.read_text(encoding="utf-8")
    assert old in text
    path.write_text(text.replace(old, new, 1), encoding="utf-8")


# --- the config file: bounded, strict, finite --------------------------------------------------


@pytest.mark.parametrize(
    "old, new, where",
    [
        (
            "rate_hz = 10.0",
            'rate_hz = "10"',
            ":21: resample.rate_hz: Input should be a valid number, got the string '10'",
        ),
        (
            "rate_hz = 10.0",
            "rate_hz = true",
            ":21: resample.rate_hz: Input should be a valid number, got the boolean true",
        ),
        ("z_threshold = 2.0", "z_threshold = inf", ":39: style.z_threshold: Input should be a finite number, got inf"),
        ("z_threshold = 2.0", "z_threshold = nan", ":39: style.z_threshold: Input should be a finite number, got nan"),
        ("min_answered = 0.75", 'min_answered = "0.75"', "mdsi.min_answered: Input should be a valid number"),
        ("synthetic = true", 'synthetic = "yes"', "dataset.synthetic: Input should be a valid boolean, got the string"),
    ],
)
def test_numbers_and_booleans_are_taken_as_written(study, old, new, where):
    set_config(study, old, new)
    with pytest.raises(ConfigError) as caught:
        load_config(study)
    assert where in str(caught.value), str(caught.value)
    one_error(run("validate", study, "-q", "-j", "1"), "mad-data.toml", where)


def test_an_integer_still_fills_a_float_option(study):
    set_config(study, "rate_hz = 10.0", "rate_hz = 10")
    assert load_config(study).resample.rate_hz == 10.0


def test_a_long_study_name_is_refused_at_the_bound(study):
    set_config(study, 'name = "mad-data sample study (synthetic)"', 'name = "' + "x" * (MAX_OPTION_CHARS + 1) + '"')
    with pytest.raises(ConfigError) as caught:
        load_config(study)
    assert str(caught.value) == (
        f"{study}/mad-data.toml:4: study.name: String should have at most {MAX_OPTION_CHARS} characters"
    )
    set_config(study, "x" * (MAX_OPTION_CHARS + 1), "x" * MAX_OPTION_CHARS)
    assert load_config(study).study.name == "x" * MAX_OPTION_CHARS


def test_a_long_string_inside_an_array_or_a_key_is_refused(study):
    set_config(study, 'language = ["zh", "en"]', 'language = ["zh", "' + "e" * (MAX_OPTION_CHARS + 1) + '"]')
    with pytest.raises(ConfigError, match=r"dataset\.language\.1: String should have at most"):
        load_config(study)


def test_a_100_mb_study_name_is_refused_before_it_is_read(study):
    """The file itself is over the 16 MiB a TOML file may have: refused from its size, in
    constant memory (the issue: MemoryError at 3.6 GB)."""
    path = study / "mad-data.toml"
    with open(path, "a", encoding="utf-8") as handle:
        handle.write('\n[report]\ntitle = "')
        block = "x" * (1 << 20)
        for _ in range(100):
            handle.write(block)
        handle.write('"\n')
    before = digest(study)
    line = one_error(run("validate", study, "-q", "-j", "1"), "mad-data.toml", "more than the 16777216 a TOML file")
    assert line.startswith(f"error: {path}: ")
    assert digest(study) == before


def test_a_dotted_key_100000_parts_deep_is_refused(study):
    with open(study / "mad-data.toml", "a", encoding="utf-8") as handle:
        handle.write("\n" + ".".join(["a"] * 100_000) + " = 1\n")
    one_error(run("validate", study, "-q", "-j", "1"), "mad-data.toml:", "a dotted key or table name of 100000 parts")


def test_the_config_must_be_a_regular_file(study):
    (study / "mad-data.toml").unlink()
    os.mkfifo(study / "mad-data.toml")
    one_error(run("validate", study, "-q"), "mad-data.toml: not a regular file; a TOML file is expected")


# --- paths that leave the study folder ---------------------------------------------------------


@pytest.mark.parametrize("field", ["curation", "driver_template", "coach_template"])
def test_a_demos_path_out_of_the_study_is_refused(study, field):
    with open(study / "mad-data.toml", "a", encoding="utf-8") as handle:
        handle.write(f'\n[demos]\n{field} = "../../etc/passwd"\n')
    line = one_error(run("validate", study, "-q"), f"demos.{field}: '../../etc/passwd' leaves the raw folder")
    assert line.endswith("expected a path inside it (no '..' or link out of it)")


def test_a_demos_path_that_is_a_link_out_of_the_study_is_refused(study, tmp_path):
    (tmp_path / "outside.jsonl").write_text("", encoding="utf-8")
    (study / "curation.jsonl").symlink_to(tmp_path / "outside.jsonl")
    with open(study / "mad-data.toml", "a", encoding="utf-8") as handle:
        handle.write('\n[demos]\ncuration = "curation.jsonl"\n')
    one_error(run("validate", study, "-q"), "demos.curation: 'curation.jsonl' leaves the raw folder")


# --- only regular files are inputs -------------------------------------------------------------


def _replace(path, kind):
    path.unlink()
    if kind == "dev-zero":
        path.symlink_to("/dev/zero")
    elif kind == "dev-urandom":
        path.symlink_to("/dev/urandom")
    elif kind == "fifo":
        os.mkfifo(path)
    else:
        path.mkdir()


KINDS = {
    "dev-zero": "a character device, not a regular file",
    "dev-urandom": "a character device, not a regular file",
    "fifo": "a FIFO (named pipe), not a regular file",
    "folder": "a folder, not a regular file",
}


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_an_interview_file_that_is_not_a_regular_file_is_refused(study, kind):
    _replace(study / "interviews" / "D01.txt", kind)
    one_error(
        run("validate", study, "-q", "-j", "1"),
        f"{study}/interviews/D01.txt: {KINDS[kind]}; expected an interview file (a regular file)",
    )


@pytest.mark.parametrize(
    "kind, message",
    [
        ("fifo", f"CAN log 'can/D05.asc.gz' is {KINDS['fifo']}; expected a CAN log file"),
        ("folder", f"CAN log 'can/D05.asc.gz' is {KINDS['folder']}; expected a CAN log file"),
        ("dev-zero", "'can/D05.asc.gz' leaves the raw folder"),  # a link out of the study, refused as such
    ],
)
def test_a_can_log_that_is_not_a_regular_file_is_refused(study, kind, message):
    _replace(study / "can" / "D05.asc.gz", kind)
    one_error(run("validate", study, "-q", "-j", "1"), f"drivers.csv:6: can_log: {message}")


@pytest.mark.parametrize("name", ["answers.csv", "key.csv"])
def test_an_mdsi_file_that_is_a_fifo_is_refused(study, name):
    _replace(study / "mdsi" / name, "fifo")
    one_error(run("validate", study, "-q", "-j", "1"), f"mdsi/{name}: {KINDS['fifo']}; expected a CSV file")


def test_a_roster_that_is_a_folder_is_one_error(study):
    _replace(study / "drivers.csv", "folder")
    one_error(run("validate", study, "-q", "-j", "1"), f"drivers.csv: {KINDS['folder']}; expected a CSV file")


@pytest.mark.parametrize("name", ["participants.csv", "rankings.csv"])
def test_a_humaneval_file_that_is_a_fifo_is_refused(study, name):
    _replace(study / "humaneval" / name, "fifo")
    with pytest.raises(InputError, match=f"{name}: a FIFO"):
        read_humaneval(study / "humaneval")


# --- drivers.csv rows of the wrong width -------------------------------------------------------


@pytest.mark.parametrize(
    "row, message",
    [
        ("D02,professional", "drivers.csv:3: 2 cells, expected 3: driver_id,group,can_log"),
        ("D02,professional,can/D02.asc.gz,risky", "drivers.csv:3: 4 cells, expected 3: driver_id,group,can_log"),
    ],
)
def test_a_roster_row_of_the_wrong_width_is_refused(study, tmp_path, row, message):
    path = study / "drivers.csv"
    text = path.read_text(encoding="utf-8")
    path.write_text(text.replace("D02,professional,can/D02.asc.gz", row, 1), encoding="utf-8")
    before = digest(study)
    one_error(run("validate", study, "-q", "-j", "1"), message)
    one_error(run("build", "--raw", study, "--out", tmp_path / "out", "--quiet"), message)
    assert not (tmp_path / "out").exists()
    assert digest(study) == before


@pytest.mark.parametrize(
    "blank_lines, row, message",
    [
        # the quote is never closed: the rest of the file is one cell, the record ends at the last line
        (
            0,
            'D02,"professional,can/D02.asc.gz',
            "drivers.csv:3: 2 cells, expected 3: driver_id,group,can_log; "
            "this record runs from line 3 to line {last}: a quoted cell holds line breaks, or a quote is never closed",
        ),
        # blank lines before the record are not its first line
        (
            2,
            'D02,"professional,can/D02.asc.gz',
            "drivers.csv:5: 2 cells, expected 3: driver_id,group,can_log; this record runs from line 5 to line {last}",
        ),
        # three cells, the last one taking in the rest of the file: no cell of the roster holds a line break
        (
            0,
            'D02,professional,"can/D02.asc.gz',
            "drivers.csv:3: can_log: can_log holds a line break; this record runs from line 3 to line {last}",
        ),
    ],
)
def test_an_unclosed_quote_in_the_roster_names_the_line_where_it_opens(study, tmp_path, blank_lines, row, message):
    path = study / "drivers.csv"
    text = path.read_text(encoding="utf-8")
    text = text.replace("D02,professional,can/D02.asc.gz", "\n" * blank_lines + row, 1)
    path.write_text(text, encoding="utf-8")
    last = len(text.splitlines())
    for result in (
        run("validate", study, "-q", "-j", "1"),
        run("build", "--raw", study, "--out", tmp_path / "out", "--quiet"),
    ):
        # the first error is the roster's; the drivers it swallowed then answer the MDSI unlisted
        assert result.returncode == 2, result.stderr
        first = result.stderr.splitlines()[0]
        assert first.startswith("error: ") and message.format(last=last) in first, first
        assert "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()


def test_a_line_break_in_a_column_the_roster_does_not_read_is_kept(study, tmp_path):
    """A quoted cell over two lines in a column of the researcher's own is no defect: the drivers
    of that record and the next are read, and the next record's line is its own."""
    from mad_data.core.roster import read_drivers

    path = study / "drivers.csv"
    lines = path.read_text(encoding="utf-8").splitlines()
    lines[0] += ",notes"
    lines[1] += ',"first line\nsecond line"'
    lines[2:] = [line + "," for line in lines[2:]]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    drivers = read_drivers(study, load_config(study))
    assert [d.driver_id for d in drivers[:3]] == ["D01", "D02", "D03"]
    result = run("validate", study, "-q", "-j", "1")
    assert result.returncode == 0, result.stderr


def test_a_quoted_cell_over_two_lines_is_read_from_its_first_line():
    """CheckedReader.first_line: the record's first line, past blank lines and for a cell that
    runs over lines; line_num stays the csv module's (its last line)."""
    import io

    from mad_data.core.files import csv_reader

    text = 'a,b\n1,2\n\n\n3,"x\ny"\n4,5\n'
    reader = csv_reader(io.StringIO(text, newline=""), "t.csv")
    seen = [(reader.first_line, reader.line_num, cells) for cells in reader]
    assert seen == [
        (1, 1, ["a", "b"]),
        (2, 2, ["1", "2"]),
        (3, 3, []),
        (4, 4, []),
        (5, 6, ["3", "x\ny"]),
        (7, 7, ["4", "5"]),
    ]
    reader = csv_reader(io.StringIO(text, newline=""), "t.csv", dict_rows=True)
    assert [(reader.first_line, reader.line_num, row["a"]) for row in reader] == [(2, 2, "1"), (5, 6, "3"), (7, 7, "4")]


# --- encodings and permissions -----------------------------------------------------------------


def test_a_latin1_participants_file_is_one_error_naming_the_byte(study, tmp_path):
    path = study / "humaneval" / "participants.csv"
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    data = "".join(lines).encode("utf-8")
    at = len("".join(lines[:2]).encode("utf-8"))
    data = data[:at] + "Jos\xe9,".encode("latin-1") + data[at:]
    path.write_bytes(data)
    result = run("report", "--humaneval", study / "humaneval", "--out", tmp_path / "report", "--quiet")
    one_error(result, f"{path}:3: not UTF-8 text (byte 0xe9 at offset {at + 3}); expected UTF-8")
    assert path.read_bytes() == data
    assert not (tmp_path / "report").exists()


def _unreadable(monkeypatch, target):
    """Tests run as root, where chmod 000 does not stop a read: refuse opening ``target`` instead."""
    import builtins
    import io

    real_open, real_io_open = builtins.open, io.open

    def guarded(real):
        def opener(file, *args, **kwargs):
            if isinstance(file, (str, os.PathLike)) and os.path.abspath(file) == str(target):
                raise PermissionError(13, "Permission denied", str(file))
            return real(file, *args, **kwargs)

        return opener

    monkeypatch.setattr(builtins, "open", guarded(real_open))
    monkeypatch.setattr(io, "open", guarded(real_io_open))


@pytest.mark.parametrize("command", ["ingest", "inspect"])
def test_an_unreadable_log_is_one_error(study, tmp_path, monkeypatch, command, capsys):
    from mad_data.cli import main

    log = study / "can" / "D01.blf"
    _unreadable(monkeypatch, log)
    args = [command, str(log), "--dbc", str(study / "can" / "vehicle.dbc")]
    if command == "ingest":
        args += ["--out", str(tmp_path / "t.parquet"), "--channel", "speed_mps=VEHICLE_SPEED.SPEED"]
    monkeypatch.setattr(sys, "argv", ["mad-data", *args])
    with pytest.raises(SystemExit) as caught:
        main()
    assert caught.value.code == 2
    err = capsys.readouterr().err
    assert err == f"error: {log}: cannot be read: Permission denied\n"


def test_an_unreadable_log_fails_validate_on_its_roster_line(study, monkeypatch):
    from mad_data.core.roster import check_drivers

    _unreadable(monkeypatch, study / "can" / "D04.blf")
    problems = check_drivers(study, load_config(study))
    assert [str(p) for p in problems] == [
        f"{study}/drivers.csv:5: can_log: CAN log 'can/D04.blf' cannot be read: Permission denied"
    ]


def test_evaluate_with_one_unreadable_canbus_log_fails_that_run_only(tmp_path, monkeypatch):
    import json

    from mad_data.evaluate.cli import evaluate_cli

    runs = tmp_path / "runs"
    shutil.copytree(RAW / "runs", runs)
    log = next((runs / "DC" / "run-01").glob("canbus_log_*.csv"))
    before = log.read_bytes()
    _unreadable(monkeypatch, log)
    assert evaluate_cli(runs, tmp_path / "out", None, 1, True) == 0
    records = json.loads((tmp_path / "out" / "metrics.json").read_text(encoding="utf-8"))["runs"]
    failed = [r for r in records if r["status"] == "failed"]
    assert [(r["run_id"], r["reasons"][0]) for r in failed] == [
        ("DC/run-01", f"DC/run-01/{log.name}: cannot be read (Permission denied)"),
        ("FC/run-03", "FC/run-03/canbus_log_2024-06-22_06-49-24.csv: empty log (0 bytes)"),  # the sample's own
    ]
    assert len(records) == 24
    monkeypatch.undo()
    assert log.read_bytes() == before
