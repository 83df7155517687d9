"""Issue 26 point 9 (evaluator inputs): every case generates its input here and ends in one line
and exit 2, or in the run failing with its reason; never a live spreadsheet formula in a CSV the
toolkit writes. The full-size cases are in ``benchmarks/hostile_evaluate.py``."""

import os
import time

import pandas as pd
import pytest
from test_evaluate_support import generic_run, hand_run, write

from mad_data.cli import evaluate_cli
from mad_data.core.errors import ConfigError
from mad_data.core.files import MAX_TOML_KEY_PARTS, load_toml_bounded, parse_toml
from mad_data.core.writers import csv_rows_text, csv_text_cell, write_csv
from mad_data.evaluate import evaluate

FORMULA = "=cmd|' /C calc'!A0"


def run_of(evaluation, run_id):
    return next(r for r in evaluation.metrics.runs if r.run_id == run_id)


def one_error_line(capsys):
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


# -- CSV injection ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("cell", "written"),
    [
        (FORMULA, "'" + FORMULA),
        ("+1+cmd", "'+1+cmd"),
        ("-2+3", "'-2+3"),
        ("@SUM(A1)", "'@SUM(A1)"),
        ("\t=1", "'\t=1"),
        ("\r=1", "'\r=1"),
        ("-1.5", "-1.5"),
        ("+2e-3", "+2e-3"),
        ("-7", "-7"),
        ("speed_up", "speed_up"),
        ("a=b", "a=b"),
        (-1.5, -1.5),
        (None, None),
    ],
)
def test_a_text_cell_a_spreadsheet_would_run_gets_a_quote(cell, written):
    assert csv_text_cell(cell) == written


def test_write_csv_escapes_text_cells_and_leaves_numbers(tmp_path):
    frame = pd.DataFrame({"n": [-1.5, 2.0], "i": [-3, 4], "text": ["-4.25", "@x"]})
    write_csv(frame, tmp_path / "t.csv")
    assert (tmp_path / "t.csv").read_bytes() == b"n,i,text\n-1.500000,-3,-4.25\n2.000000,4,'@x\n"
    assert frame["text"].tolist() == ["-4.25", "@x"]  # the caller's frame is not changed


def test_csv_rows_text_escapes_like_write_csv():
    assert csv_rows_text([["a", "-1"], ["=1+1", 2]]) == "a,-1\n'=1+1,2\n"


def test_a_formula_in_a_collision_reaches_collisions_csv_as_text(tmp_path):
    runs = tmp_path / "runs"
    coll = f"collision time ticks: 400 run_time_number: 0 waypoints: 2 last_action: {FORMULA}\n"
    hand_run(runs, collisions=coll)
    assert evaluate_cli(runs, tmp_path / "out", None, 1, True) == 0
    rows = (tmp_path / "out" / "collisions.csv").read_text(encoding="utf-8").splitlines()
    assert rows[1].endswith(",'=cmd|' /C calc'!A0")
    assert (runs / "DC/hand/collision_1.txt").read_text() == coll  # the input is untouched


# -- TOML bounds ----------------------------------------------------------------------------------


def test_a_run_toml_dotted_key_50000_parts_deep_is_one_error_line(tmp_path, capsys):
    runs = tmp_path / "runs"
    hand_run(runs, meta=".".join(["a"] * 50_000) + " = 1\n")
    start = time.monotonic()
    assert evaluate_cli(runs, tmp_path / "out", None, 1, True) == 2
    assert time.monotonic() - start < 10
    assert one_error_line(capsys) == (
        f"error: {runs}/DC/hand/run.toml:1: a dotted key or table name of 50000 parts; at most {MAX_TOML_KEY_PARTS}"
    )
    assert not (tmp_path / "out").exists()


def test_dotted_keys_and_table_names_are_bounded_and_numbers_are_not_keys():
    with pytest.raises(ConfigError, match=r"f.toml:3: a dotted key or table name of 101 parts"):
        parse_toml("x = 1\n\n[" + ".".join(['"p.q"'] * 101) + "]\n", "f.toml")
    ok = "a.b.c = 1\nv = [" + ", ".join(["1.5"] * 500) + "]\ns = '" + "." * 1000 + "'\n"
    assert parse_toml(ok, "f.toml")["a"]["b"]["c"] == 1


def test_load_toml_bounded_takes_regular_files_of_bounded_size_only(tmp_path):
    os.symlink("/dev/zero", tmp_path / "zero.toml")
    with pytest.raises(ConfigError, match="zero.toml: not a regular file"):
        load_toml_bounded(tmp_path / "zero.toml")
    os.mkfifo(tmp_path / "fifo.toml")
    with pytest.raises(ConfigError, match="fifo.toml: not a regular file"):
        load_toml_bounded(tmp_path / "fifo.toml")
    (tmp_path / "big.toml").write_text("# " + "x" * 2000 + "\n")
    with pytest.raises(ConfigError, match="big.toml: 2003 bytes, more than the 1000 a TOML file may have"):
        load_toml_bounded(tmp_path / "big.toml", max_bytes=1000)
    assert load_toml_bounded(tmp_path / "big.toml")[0] == {}


# -- only regular files, no silent skips ---------------------------------------------------------


def test_a_self_referential_run_folder_link_fails_that_run(tmp_path):
    hand_run(tmp_path)
    os.symlink("loop", tmp_path / "DC" / "loop")
    ev = evaluate(tmp_path)
    loop = run_of(ev, "DC/loop")
    assert loop.status == "failed"
    assert loop.reasons == ["DC/loop: a symbolic link that loops; a run folder must be a folder"]
    assert run_of(ev, "DC/hand").status == "ok"


def test_a_self_referential_condition_folder_link_is_one_error_line(tmp_path, capsys):
    runs = tmp_path / "runs"
    hand_run(runs)
    os.symlink("DN", runs / "DN")
    assert evaluate_cli(runs, tmp_path / "out", None, 1, True) == 2
    assert one_error_line(capsys) == (
        f"error: {runs}/DN: a symbolic link that loops; a condition folder must be a folder"
    )


@pytest.mark.parametrize("name", ["gpt_log_2.csv", "canbus_log_1.csv", "run.toml"])
def test_a_log_linked_to_dev_zero_fails_the_run(tmp_path, name):
    folder = hand_run(tmp_path)
    (folder / name).unlink(missing_ok=True)
    os.symlink("/dev/zero", folder / name)
    r = run_of(evaluate(tmp_path), "DC/hand")
    assert r.status == "failed"
    assert r.reasons == [f"DC/hand/{name}: a character device; a log must be a regular file"]


def test_a_fifo_or_folder_named_as_a_log_fails_the_run(tmp_path):
    folder = hand_run(tmp_path)
    os.mkfifo(folder / "gpt_log_9.csv")
    hand_run(tmp_path, "DN/dir")
    (tmp_path / "DN/dir/times_1.txt").unlink()
    (tmp_path / "DN/dir/times_1.txt").mkdir()
    ev = evaluate(tmp_path)
    assert run_of(ev, "DC/hand").reasons == ["DC/hand/gpt_log_9.csv: a FIFO; a log must be a regular file"]
    assert run_of(ev, "DN/dir").reasons == ["DN/dir/times_1.txt: a folder; a log must be a regular file"]


def test_a_runs_toml_file_that_is_a_fifo_fails_its_run(tmp_path):
    # (a link to /dev/zero leaves the runs folder: runs.toml refuses it, test_safety_evaluate)
    hand_run(tmp_path, "a")
    os.mkfifo(tmp_path / "a" / "fifo.csv")
    write(
        tmp_path,
        "runs.toml",
        '[[run]]\nid = "x"\ncondition = "DC"\ncanbus = "a/canbus_log_1.csv"\ngpt = "a/fifo.csv"\n',
    )
    r = run_of(evaluate(tmp_path), "x")
    assert r.status == "failed" and r.reasons == ["a/fifo.csv: a FIFO; a log must be a regular file"]


def test_a_runs_toml_run_naming_canbus_and_telemetry_fails_and_the_others_are_scored(tmp_path, capsys):
    runs = tmp_path / "runs"
    hand_run(runs, "a")
    generic_run(runs, "b")
    write(
        runs,
        "runs.toml",
        '[[run]]\nid = "both"\ncondition = "DC"\ncanbus = "a/canbus_log_1.csv"\ntelemetry = "b/telemetry.csv"\n'
        '[[run]]\nid = "good"\ncondition = "DC"\ncanbus = "a/canbus_log_1.csv"\ntimes = "a/times_1.txt"\n'
        'collision = "a/collision_1.txt"\nfixed_step_s = 0.001\nfinal_ticks = 1000\n',
    )
    assert evaluate_cli(runs, tmp_path / "out", None, 1, True) == 0
    assert "Traceback" not in capsys.readouterr().err
    ev = evaluate(runs)
    assert run_of(ev, "both").reasons == [
        "runs.toml run both: both canbus and telemetry; a run has one kind of telemetry"
    ]
    assert run_of(ev, "good").status == "ok"
