"""Text of a batch's rows made from its plain columns, without a pandas frame or the pure-Python
JSON encoder: the bytes ``csv_safe_frame(frame).to_csv(...)`` and ``json.dumps(indent=2)`` write
for them (``tests/test_evaluate_rowtext.py`` holds both side by side on tricky values). At a
fleet's scale pandas' CSV writer and json's indented encoder cost more per run than scoring it."""

from __future__ import annotations

import csv
import io
import json
import math
from itertools import repeat

from mad_data.core.conditions import condition_order
from mad_data.core.writers import CSV_FLOAT_FORMAT, CSV_P_FORMAT, FORMULA_STARTS, P_COLUMN, csv_text_cell

#: columns of the answers table by how pandas writes them
_ANSWER_INTS = ("line", "guideline_chars")
_ANSWER_FLOATS = ("latency_s",)


def sorted_order(columns: dict[str, list], *keys: str) -> list[int] | None:
    """The row order that sorts the rows by condition order then ``keys`` (a stable sort, as
    ``batches._sorted`` sorts a frame), None when they are sorted already (the usual case)."""
    conditions = columns["condition"]
    if not conditions:
        return None
    orders = {c: condition_order(c) for c in set(conditions)}
    rows = list(zip([orders[c] for c in conditions], *(columns[k] for k in keys), strict=True))
    if all(a <= b for a, b in zip(rows, rows[1:], strict=False)):
        return None
    return sorted(range(len(rows)), key=rows.__getitem__)


def _text_column(values: list) -> list | None:
    """A text column as the csv module should write it: strings and None (the csv module writes
    None empty, as pandas does) pass as they are, a formula start is escaped (csv_text_cell);
    None when a cell is of another type. The type check and the formula scan run in C (set,
    map): a call per cell was most of the rows' cost."""
    kinds = set(map(type, values))
    if not kinds <= _TEXT_KINDS:
        return None
    if NoneType in kinds:
        starts = [v is not None and v.startswith(FORMULA_STARTS) for v in values]
    else:
        starts = list(map(str.startswith, values, repeat(FORMULA_STARTS, len(values))))
    if not any(starts):
        return values
    return [csv_text_cell(v) if start else v for v, start in zip(values, starts, strict=True)]


def _int_column(values: list) -> list | None:
    """An int column: ints as ``str`` writes them (the csv module's own), None empty; not a bool."""
    return values if set(map(type, values)) <= _INT_KINDS else None


def _float_cell(value) -> str | None:
    if value is None or value != value:
        return ""
    if isinstance(value, float):
        return CSV_FLOAT_FORMAT % value
    return None


def _float_column(values: list) -> list | None:
    column = [_float_cell(v) for v in values]
    return None if None in column else column


NoneType = type(None)
_TEXT_KINDS = frozenset((str, NoneType))
_INT_KINDS = frozenset((int, NoneType))


def csv_rows(columns: dict[str, list], names: list[str], ints=_ANSWER_INTS, floats=_ANSWER_FLOATS) -> str | None:
    """The rows of ``columns`` (in ``names`` order) as ``write_csv_parts`` writes them without
    the header: text cells escaped (``csv_text_cell``), None and NaN empty, floats as
    ``CSV_FLOAT_FORMAT``, through the csv module with pandas' dialect; None when a cell is of a
    type not handled here (the caller falls back to pandas)."""
    cells = []
    for name in names:
        kind = _int_column if name in ints else _float_column if name in floats else _text_column
        column = kind(columns[name])
        if column is None:
            return None  # the later columns are not made: pandas writes the rows
        cells.append(column)
    return _written(cells)


def _written(cells: list[list]) -> str:
    """The rows of the columns ``cells`` through the csv module with pandas' dialect."""
    if not cells or not cells[0]:
        return ""
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerows(zip(*cells, strict=True))
    return buffer.getvalue()


def typed_rows(rows: list[dict], names: list[str], as_int: set[str], as_float: set[str]) -> str | None:
    """Rows (dicts, ``names`` their columns in order) as ``write_csv_parts`` writes the frame
    ``runstore.write_runs_csv`` types of them, without the header: ``as_int`` columns (whole
    numbers, none missing: Int64) as ``str`` writes them, ``as_float`` columns as float64 (whole
    numbers too) in ``CSV_FLOAT_FORMAT`` (p-value columns, :data:`P_COLUMN`, in ``CSV_P_FORMAT``),
    None and NaN empty; the other columns text (escaped), booleans or None. None when a cell is
    of a type not handled here (the caller falls back to pandas)."""
    cells = []
    for name in names:
        values = [row.get(name) for row in rows]
        if name in as_int:
            column = _int_column(values)
        elif name in as_float:
            form = CSV_P_FORMAT if P_COLUMN.search(str(name)) else CSV_FLOAT_FORMAT
            column = _number_column(values, form)
        else:
            kinds = set(map(type, values))
            column = values if kinds <= _FLAG_KINDS else _text_column(values)
        if column is None:
            return None
        cells.append(column)
    return _written(cells)


def _number_column(values: list, form: str) -> list | None:
    """A float64 column's cells: numbers (ints as the floats pandas makes of them) in ``form``,
    None and NaN empty; None for any other cell."""
    if not set(map(type, values)) <= _NUMBER_KINDS:
        return None
    return ["" if v is None or v != v else form % float(v) for v in values]


_FLAG_KINDS = frozenset((bool, NoneType))
_NUMBER_KINDS = frozenset((int, float, NoneType))


# -- JSON, indented as json.dumps(indent=2, sort_keys=True, ensure_ascii=False) ---------------------

_string = json.encoder.encode_basestring  # the C encoder when present: ensure_ascii=False's


def _scalar(value) -> str:
    if isinstance(value, str):
        return _string(value)
    if value is None:
        return "null"
    if value is True:
        return "true"
    if value is False:
        return "false"
    if isinstance(value, int):
        return int.__repr__(value)
    if isinstance(value, float):
        if value != value:
            return "NaN"
        if math.isinf(value):
            return "Infinity" if value > 0 else "-Infinity"
        return float.__repr__(value)
    raise TypeError(f"Object of type {type(value).__name__} is not JSON serializable")


def _indented(value, pad: str, out: list[str]) -> None:
    """Append ``value``'s text at indentation ``pad`` (its first line is already placed)."""
    if isinstance(value, dict):
        if not value:
            out.append("{}")
            return
        inner = pad + "  "
        out.append("{")
        first = True
        for key in sorted(value):
            out.append("\n" + inner if first else ",\n" + inner)
            first = False
            if not isinstance(key, str):
                raise TypeError("keys must be str here")  # json's own key coercion is not mirrored
            out.append(_string(key) + ": ")
            _indented(value[key], inner, out)
        out.append("\n" + pad + "}")
    elif isinstance(value, (list, tuple)):
        if not value:
            out.append("[]")
            return
        inner = pad + "  "
        out.append("[")
        first = True
        for item in value:
            out.append("\n" + inner if first else ",\n" + inner)
            first = False
            _indented(item, inner, out)
        out.append("\n" + pad + "]")
    else:
        out.append(_scalar(value))


def indented_json(value, pad: str = "") -> str:
    """``json.dumps(value, indent=2, sort_keys=True, ensure_ascii=False)`` with every line after
    the first indented by ``pad`` more (a run record as an item of metrics.json's ``runs``)."""
    out: list[str] = []
    _indented(value, pad, out)
    return "".join(out)
