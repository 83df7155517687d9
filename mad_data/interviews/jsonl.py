"""Units a study already holds in a table: one JSON object per line.

Required: ``driver_id`` (or a driver id in the file name, see ``driver_id_pattern``) and
``text``. Optional: ``condition`` (a key such as ``u_turn`` or a name such as ``掉头`` /
``making a U-turn``), ``text_zh`` (its Chinese original), ``question``, ``group``
(``ordinary`` / ``professional``), ``id`` (kept in the unit id). Blank lines and lines starting
with ``#`` are skipped. Each record is one unit; its span is the whole ``text`` field.
"""

from __future__ import annotations

import re
from pathlib import Path

from mad_data.core.driving_conditions import KEYS, extra_phrases, parse_condition
from mad_data.core.errors import InputError
from mad_data.core.files import jsonl_objects
from mad_data.core.options.interviews import MAX_STEM_CHARS, InterviewOptions
from mad_data.interviews.model import InterviewUnit

_KNOWN = {"driver_id", "text", "condition", "text_zh", "question", "group", "id"}
_CJK = re.compile(r"[\u3400-\u4dbf\u4e00-\u9fff]")


def read_jsonl(
    path: str | Path,
    options: InterviewOptions | None = None,
    source: str | None = None,
) -> tuple[list[InterviewUnit], list[str]]:
    options = options or InterviewOptions()
    path = Path(path)
    source = source or path.name
    size = path.stat().st_size
    if size > options.max_file_bytes:
        raise InputError(path, f"{size} bytes is more than interviews.max_file_bytes ({options.max_file_bytes})")
    try:
        lines = path.read_bytes().decode("utf-8-sig").split("\n")
    except UnicodeDecodeError:
        raise InputError(path, "not UTF-8 text") from None
    fallback = re.search(options.driver_id_pattern, path.stem[:MAX_STEM_CHARS])
    units: list[InterviewUnit] = []
    warnings: list[str] = []
    ids: set[str] = set()
    for number, record in jsonl_objects(path, lines):
        unknown = sorted(set(record) - _KNOWN)
        if unknown:
            raise InputError(path, f"unknown field(s) {unknown}; expected some of {sorted(_KNOWN)}", line=number)
        text = record.get("text")
        if not isinstance(text, str) or not text.strip():
            raise InputError(path, "expected a non-empty string", line=number, field="text")
        driver = record.get("driver_id") or (fallback.group(0) if fallback else None)
        if not isinstance(driver, str) or not re.fullmatch(r"[A-Za-z][A-Za-z0-9_-]*", driver):
            raise InputError(path, "expected a driver id such as D01", line=number, field="driver_id")
        condition = None
        if record.get("condition") not in (None, ""):
            condition = parse_condition(str(record["condition"]), extra_phrases(options.condition_phrases))
            if condition is None:
                raise InputError(
                    path,
                    f"unknown driving condition {record['condition']!r}; expected one of {list(KEYS)}",
                    line=number,
                    field="condition",
                )
        group = record.get("group")
        if group not in (None, "ordinary", "professional"):
            raise InputError(path, "expected ordinary or professional", line=number, field="group")
        local = str(record.get("id") or f"L{number}")
        unit_id = f"{source}#{local}"
        if unit_id in ids:
            raise InputError(path, f"id {local!r} again", line=number, field="id")
        ids.add(unit_id)
        chinese = bool(_CJK.search(text))
        text_zh = record.get("text_zh")
        units.append(
            InterviewUnit(
                unit_id=unit_id,
                driver_id=driver.upper() if re.fullmatch(r"[a-z]\d+", driver) else driver,
                group=group,
                condition=condition,
                language="zh" if chinese else "en",
                text=text,
                text_en=None if chinese else text,
                text_zh=text if chinese else text_zh,
                alignment="chinese_only" if chinese else ("aligned" if text_zh else "english_only"),
                source=source,
                line=number,
                span_start=0,
                span_end=len(text),
                index=1,
                marker="record",
                question=record.get("question"),
            )
        )
    return units, warnings
