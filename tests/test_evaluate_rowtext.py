"""The batch's row texts made without pandas or json's indenting encoder are the bytes those write."""

from __future__ import annotations

import json
import math

import pandas as pd

from mad_data.evaluate.batches import _answers, answer_frame, csv_body
from mad_data.evaluate.gptstats import ANSWER_COLUMNS
from mad_data.evaluate.rowtext import csv_rows, indented_json, sorted_order
from mad_data.evaluate.runstore import record_texts

TRICKY_TEXT = [
    "plain",
    "comma, inside",
    'a "quoted" word',
    "two\nlines",
    "carriage\rreturn",
    "=SUM(A1)",
    "-1.5",
    "+cmd",
    "@at",
    "\ttab",
    "ünïcødé ✓ 日本",
    "",
    " spaced ",
    None,
]


def _columns(n: int) -> dict[str, list]:
    texts = [TRICKY_TEXT[i % len(TRICKY_TEXT)] for i in range(n)]
    floats = [0.1 + 0.2, 1e-7, float("nan"), 123456789.123456789, -0.0, 5e-7, 0.0000005, 1e20, float("inf"), 2.5]
    return {
        "run_id": ["MC/run-1"] * n,
        "condition": ["MC"] * n,
        "file": [f"MC/run-1/gpt, log {t}.csv" if t else "MC/run-1/g.csv" for t in texts],
        "line": list(range(2, 2 + n)),
        "role": ["driver" if i % 3 else "coach" for i in range(n)],
        "parse": ["json", "repaired", "failed"] * (n // 3) + ["json"] * (n % 3),
        "action": texts,
        "evaluation": [None if i % 2 else "good" for i in range(n)],
        "guideline_chars": [None if i % 4 == 0 else 2**62 + i if i % 5 == 0 else 17 * i for i in range(n)],
        "latency_s": [floats[i % len(floats)] for i in range(n)],
        "error": list(reversed(texts)),
    }


def test_answer_rows_are_the_bytes_pandas_writes_for_tricky_values():
    columns = _columns(40)
    expected = csv_body(answer_frame([columns]))
    text = csv_rows(columns, ANSWER_COLUMNS)
    assert text == expected
    assert '"MC/run-1/gpt, log comma, inside.csv"' in text and "'=SUM(A1)" in text and ",0.300000," in text
    assert ",0.000000," in text and ",100000000000000000000.000000," in text and ",inf," in text


def test_an_unhandled_cell_falls_back_to_pandas():
    columns = _columns(3)
    columns["action"][1] = 7  # not a str: csv_rows does not guess how pandas writes it
    assert csv_rows(columns, ANSWER_COLUMNS) is None
    frame, text = _answers([columns])
    assert text == csv_body(frame)


def test_unsorted_answer_rows_are_sorted_as_the_frame_was():
    a, b = _columns(5), _columns(4)
    b["run_id"] = ["MC/run-0"] * 4
    c = _columns(3)
    c["condition"], c["run_id"] = ["DC"] * 3, ["DC/run-9"] * 3  # DC comes before MC
    frame, text = _answers([a, b, c])
    reference = pd.concat([answer_frame([p]) for p in (a, b, c)], ignore_index=True)
    from mad_data.evaluate.batches import _sorted

    reference = _sorted(reference, "run_id", "file", "line")
    pd.testing.assert_frame_equal(frame, reference)
    assert text == csv_body(reference)
    assert frame["run_id"].tolist()[:3] == ["DC/run-9"] * 3


def test_sorted_rows_need_no_order():
    assert sorted_order(_columns(1) | {"file": ["a"], "line": [3]}, "run_id", "file", "line") is None
    two = {"condition": ["MC", "MC"], "run_id": ["r", "r"], "line": [5, 4]}
    assert sorted_order(two, "run_id", "line") == [1, 0]


RECORD = {
    "run_id": "MC/run-ü",
    "b": [1, 2.5, None, True, False, 'x\ny"z', [], {}],
    "a": {"z": 0.1 + 0.2, "y": 1e-7, "x": 10**30, "w": -0.0, "nested": [{"k": 1e16, "j": 123456789.0}]},
    "nan": math.nan,
    "inf": [math.inf, -math.inf],
    "emoji": "✓ \u2028 \x00 \\",
    "empty": "",
}


def test_indented_json_is_json_dumps_indent_2_sorted():
    assert indented_json(RECORD) == json.dumps(RECORD, indent=2, sort_keys=True, ensure_ascii=False)
    for value in ([], {}, None, 1.0, "s", [[]], {"a": {}}):
        assert indented_json(value) == json.dumps(value, indent=2, sort_keys=True, ensure_ascii=False)


def test_record_texts_are_the_two_dumps():
    line, item = record_texts(RECORD)
    assert line == json.dumps(RECORD, ensure_ascii=False)
    body = json.dumps(RECORD, indent=2, sort_keys=True, ensure_ascii=False)
    assert item == "    " + body.replace("\n", "\n    ")


def test_runs_csv_in_one_pass_is_the_whole_table_written_by_pandas(tmp_path):
    from mad_data.core.writers import write_csv
    from mad_data.evaluate.api import _typed
    from mad_data.evaluate.runstore import RunStore, write_runs_csv

    rows = [
        {"run_id": "MC/a", "n": 3, "gap": 1, "f": 0.1 + 0.2, "flag": True, "mixed": 1, "text": 'q"uo,te\nx'},
        {"run_id": "MC/b", "n": 4, "gap": None, "f": math.nan, "flag": False, "mixed": "one", "text": "=1+1"},
        {"run_id": "MC/c", "n": 2**40, "gap": 7, "f": 1e-7, "flag": None, "mixed": 2.5, "text": "ü", "late": 5},
    ]
    store = RunStore()
    try:
        for row in rows:
            store.add(row)
        write_runs_csv(store, dict, tmp_path / "runs.csv")
    finally:
        store.close()
    write_csv(_typed(list(rows)), tmp_path / "expected.csv")
    text = (tmp_path / "runs.csv").read_text(encoding="utf-8")
    assert text == (tmp_path / "expected.csv").read_text(encoding="utf-8")
    assert text.splitlines()[1].startswith("MC/a,3,1.000000,0.300000,True,1,")


def test_runs_csv_rows_made_from_their_cells_are_the_bytes_pandas_writes(tmp_path, monkeypatch):
    """Over several parts (512 rows each) of handled cells, the rows are made without pandas and
    are still the whole table as pandas writes it: Int64 columns, float64 ones with whole numbers
    and gaps, a p-value column in six significant digits, flags, escaped texts, a late column."""
    from mad_data.core.writers import write_csv
    from mad_data.evaluate import runstore
    from mad_data.evaluate.api import _typed
    from mad_data.evaluate.rowtext import typed_rows

    floats = [0.1 + 0.2, 1e-7, math.nan, 123456789.123456789, -0.0, 5e-7, 1e20, math.inf, -math.inf, 2.5, 3]
    rows = []
    for i in range(1200):
        row = {
            "run_id": f"MC/run-{i:04d}",
            "samples": i * 7,
            "gap": None if i % 5 == 0 else i,  # whole numbers with gaps: float64
            "value": floats[i % len(floats)],
            "p_holm": [4.7e-08, 0.05, None, 1.0][i % 4],
            "flag": [True, False, None][i % 3],
            "text": TRICKY_TEXT[i % len(TRICKY_TEXT)],
        }
        if i >= 700:
            row["late"] = i / 3
        rows.append(row)
    fallbacks = []
    original = runstore.csv_safe_frame
    monkeypatch.setattr(runstore, "csv_safe_frame", lambda f: fallbacks.append(len(f)) or original(f), raising=False)
    store = runstore.RunStore()
    try:
        for row in rows:
            store.add(row)
        runstore.write_runs_csv(store, dict, tmp_path / "runs.csv")
    finally:
        store.close()
    write_csv(_typed(list(rows)), tmp_path / "expected.csv")
    assert (tmp_path / "runs.csv").read_bytes() == (tmp_path / "expected.csv").read_bytes()
    assert fallbacks == []  # every part made from its cells
    names = list(rows[0]) + ["late"]
    assert typed_rows(rows[:3], names, {"samples"}, {"gap", "value", "p_holm", "late"}) == (
        "MC/run-0000,0,,0.300000,4.7e-08,True,plain,\n"
        'MC/run-0001,7,1.000000,0.000000,0.05,False,"comma, inside",\n'
        'MC/run-0002,14,2.000000,,,,"a ""quoted"" word",\n'
    )
    assert typed_rows([{"x": [1]}], ["x"], set(), set()) is None  # a list: pandas' to write


def test_a_text_column_without_gaps_is_escaped_and_a_bool_or_subclass_falls_back():
    columns = _columns(6)
    columns["role"] = ["=1+1", "driver", "-x", "-2", "coach", "@me"]  # all str: the scan without None
    expected = csv_body(answer_frame([columns]))
    assert csv_rows(columns, ANSWER_COLUMNS) == expected
    assert "'=1+1" in expected and ",'-x," in expected and ",-2," in expected
    columns["guideline_chars"][1] = True  # pandas writes a bool its own way: not guessed here
    assert csv_rows(columns, ANSWER_COLUMNS) is None
    columns = _columns(6)

    class Text(str):
        pass

    columns["role"][0] = Text("driver")
    assert csv_rows(columns, ANSWER_COLUMNS) is None


def test_clean_keeps_plain_values_and_cleans_numpy_and_non_finite_ones():
    import numpy as np

    from mad_data.evaluate.batches import _clean

    class Code(str):
        pass

    record = {
        "a": [1, True, None, "x", Code("y"), 2.5, float("nan"), -math.inf],
        "b": (np.float64(1.5), np.float64("nan"), np.int64(3), np.bool_(True), {"c": np.float32(0.5)}),
        "n": 2**70,
    }
    cleaned = _clean(record)
    assert cleaned == {
        "a": [1, True, None, "x", "y", 2.5, None, None],
        "b": [1.5, None, 3, True, {"c": 0.5}],
        "n": 2**70,
    }
    assert [type(v) for v in cleaned["b"][:4]] == [float, type(None), int, bool]
    assert type(cleaned["a"][4]) is Code and type(cleaned["a"][1]) is bool
