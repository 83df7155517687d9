"""Reading the report's inputs: CSV and JSON files of ``processed/`` and ``results/``, checked
where the report relies on them, every problem an :class:`InputError` with file, line and field."""

from __future__ import annotations

import math
from pathlib import Path

from mad_data.core.errors import InputError
from mad_data.core.files import csv_reader, parse_json, sha256_file


class Inputs:
    """Every file the report read: name (``<input>/<relative path>``) → sha256."""

    def __init__(self) -> None:
        self.files: dict[str, str] = {}

    def note(self, role: str, root: Path, path: Path) -> None:
        self.files[f"{role}/{path.relative_to(root).as_posix()}"] = sha256_file(path)


def read_json(path: Path):
    if not path.is_file():
        raise InputError(path, "not found")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(path, "not UTF-8 text") from None
    return parse_json(text, path)  # nesting bounded: metrics.json 1,000 deep was a RecursionError


def read_csv(path: Path, required: tuple[str, ...]) -> list[tuple[int, dict[str, str]]]:
    """Rows as (line, {column: text}); the header must have ``required``."""
    if not path.is_file():
        raise InputError(path, "not found")
    try:
        with open(path, newline="", encoding="utf-8-sig") as handle:
            reader = csv_reader(handle, path)
            try:
                header = [h.strip() for h in next(reader)]
            except StopIteration:
                raise InputError(path, "empty file", line=1) from None
            missing = [c for c in required if c not in header]
            if missing:
                raise InputError(path, f"missing column(s) {', '.join(missing)}", line=1, field=missing[0])
            rows = []
            for line, cells in reader.records(len(header)):
                rows.append((line, dict(zip(header, (c.strip() for c in cells), strict=True))))
    except UnicodeDecodeError:
        raise InputError(path, "not UTF-8 text") from None
    return rows


def number(path: Path, line: int, field: str, text: str | None) -> float | None:
    """A float cell; empty (and NaN) is missing."""
    if text is None or text == "" or text.lower() == "nan":
        return None
    try:
        value = float(text)
    except ValueError:
        raise InputError(path, f"expected a number, got {text!r}", line=line, field=field) from None
    if not math.isfinite(value):
        raise InputError(path, f"expected a finite number, got {text!r}", line=line, field=field)
    return value


def flag(path: Path, line: int, field: str, text: str | None) -> bool | None:
    if text is None or text == "":
        return None
    lowered = text.lower()
    if lowered in ("true", "1", "yes"):
        return True
    if lowered in ("false", "0", "no"):
        return False
    raise InputError(path, f"expected True or False, got {text!r}", line=line, field=field)


def get(data, path: Path, *keys, required: bool = True, kind=None):
    """``data[k1][k2]…`` of a JSON document, or an InputError naming the dotted field."""
    value = data
    for i, key in enumerate(keys):
        if (
            isinstance(value, dict)
            and key in value
            or isinstance(value, list)
            and isinstance(key, int)
            and 0 <= key < len(value)
        ):
            value = value[key]
        else:
            if not required:
                return None
            raise InputError(path, "missing", field=".".join(str(k) for k in keys[: i + 1]))
    if kind is not None and value is not None and not isinstance(value, kind):
        raise InputError(
            path,
            f"expected {getattr(kind, '__name__', kind)}, got {type(value).__name__}",
            field=".".join(str(k) for k in keys),
        )
    return value
