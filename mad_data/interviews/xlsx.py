"""The interview dataset's spreadsheet layout (``driving-thinking.xlsx``).

One workbook, any number of sheets, each laid out the same way:

* the first non-empty row heads the columns: a corner cell (``司机编号/工况类别``), then one
  driving condition per column (``转弯``, ``进入主路`` ... or bilingual ``转弯 Turning``);
* on a bilingual sheet each condition heads two columns and the next row says which is which
  (``Chinese``, ``English Translation``);
* then one row per driver: the id and type in the first column (``D01（普通司机 ordinary
  driver）``; the type in Chinese, sometimes English, with typos such as ``oridinary``), the
  driver's answer for each condition in its column; many cells are empty.

The workbook is opened read-only (openpyxl, with defusedxml guarding the XML) after checking its
size and the uncompressed size of its parts; sheets with more cells than ``max_cells`` (an empty
row counts as one), cells longer than ``max_cell_chars`` and workbooks that cut into more than
``max_units`` decision processes are refused, so memory and time stay proportional to what is kept.
"""

from __future__ import annotations

import difflib
import re
import zipfile
from pathlib import Path

from mad_data.core.driving_conditions import KEYS, Extra, condition_of_header, extra_phrases
from mad_data.core.errors import InputError
from mad_data.core.options.interviews import InterviewOptions
from mad_data.interviews.align import Side, pair
from mad_data.interviews.model import InterviewUnit

_DRIVER = re.compile(r"^\s*([A-Za-z]\d+)")
_CJK = re.compile(r"[\u3400-\u4dbf\u4e00-\u9fff]")
_GROUPS_ZH = (("普通", "ordinary"), ("专家", "professional"), ("职业", "professional"), ("专业", "professional"))
_GROUPS_EN = ("ordinary", "professional")
_LANGUAGE_LABELS = {"chinese": "zh", "中文": "zh", "english translation": "en", "english": "en", "英文": "en"}


def _letter(column: int) -> str:
    from openpyxl.utils import get_column_letter

    return get_column_letter(column)


def _check_size(path: Path, options: InterviewOptions) -> None:
    size = path.stat().st_size
    if size > options.max_file_bytes:
        raise InputError(path, f"{size} bytes is more than interviews.max_file_bytes ({options.max_file_bytes})")
    try:
        with zipfile.ZipFile(path) as archive:
            unpacked = sum(info.file_size for info in archive.infolist())
    except zipfile.BadZipFile:
        raise InputError(path, "not an xlsx workbook (not a zip archive)") from None
    if unpacked > options.max_file_bytes:
        raise InputError(
            path,
            f"its parts unpack to {unpacked} bytes, more than interviews.max_file_bytes ({options.max_file_bytes})",
        )


def parse_group(text: str, where: str) -> tuple[str | None, list[str]]:
    """Driver type from the id cell: Chinese first, else English matched loosely (typos)."""
    warnings = []
    zh = next((group for word, group in _GROUPS_ZH if word in text), None)
    en = None
    for word in re.findall(r"[A-Za-z]{4,}", text):
        close = difflib.get_close_matches(word.lower(), _GROUPS_EN, n=1, cutoff=0.75)
        if close:
            en = close[0]
            if word.lower() != en:
                warnings.append(f"{where}: read {word!r} as {en!r}")
            break
    if zh and en and zh != en:
        warnings.append(f"{where}: Chinese says {zh}, English says {en}; kept {zh}")
    return zh or en, warnings


def read_xlsx(
    path: str | Path,
    options: InterviewOptions | None = None,
    source: str | None = None,
) -> tuple[list[InterviewUnit], list[str]]:
    """Every decision process of every sheet, with sheet, cell and span; and warnings."""
    options = options or InterviewOptions()
    path = Path(path)
    source = source or path.name
    _check_size(path, options)
    try:
        import openpyxl
    except ImportError:  # pragma: no cover - openpyxl is a dependency
        raise InputError(path, "reading .xlsx needs openpyxl (pip install openpyxl defusedxml)") from None
    try:
        workbook = openpyxl.load_workbook(path, read_only=True, data_only=True)
    except Exception as exc:  # openpyxl raises many types for a damaged workbook
        raise InputError(path, f"cannot open the workbook: {exc}") from None
    units: list[InterviewUnit] = []
    warnings: list[str] = []
    try:
        for sheet in workbook.worksheets:
            try:
                rows = _rows(path, sheet, options)
            except InputError:
                raise
            except Exception as exc:  # a damaged sheet part: XML, zip or value errors from openpyxl
                raise InputError(path, f"sheet {sheet.title!r} is damaged: {type(exc).__name__}: {exc}") from None
            sheet_units, sheet_warnings = _read_sheet(path, source, sheet.title, rows, options, len(units))
            units.extend(sheet_units)
            warnings.extend(sheet_warnings)
    finally:
        workbook.close()
    return units, warnings


def _rows(path: Path, sheet, options: InterviewOptions) -> list[tuple]:
    rows, cells = [], 0
    for row in sheet.iter_rows(values_only=True):
        # an empty row counts too: openpyxl yields one for every row number skipped (r="900000000")
        cells += max(len(row), 1)
        if cells > options.max_cells:
            raise InputError(
                path,
                f"sheet {sheet.title!r} has more than interviews.max_cells "
                f"({options.max_cells}) cells (an empty row counts as one)",
                field=f"{sheet.title}!A{len(rows) + 1}",
            )
        for c, value in enumerate(row):
            if isinstance(value, str) and len(value) > options.max_cell_chars:
                raise InputError(
                    path,
                    f"{len(value)} characters, more than interviews.max_cell_chars ({options.max_cell_chars})",
                    field=f"{sheet.title}!{_letter(c + 1)}{len(rows) + 1}",
                )
        rows.append(row)
    while rows and all(_text(v) == "" for v in rows[-1]):
        rows.pop()
    return rows


def _text(value) -> str:
    if value is None:
        return ""
    return value if isinstance(value, str) else str(value)


def _condition_columns(path: Path, title: str, header: tuple, top: int, extra: Extra = ()) -> dict[int, str]:
    """0-based column -> condition key, from the header row (a condition's label spans the columns
    after it up to the next label: its translations)."""
    columns: dict[int, str] = {}
    current = None
    for c, value in enumerate(header):
        if c == 0:
            continue
        label = _text(value).strip()
        if label:
            current = condition_of_header(label, extra)
            if current is None:
                raise InputError(
                    path,
                    f"unknown driving condition {label!r}; expected one of {list(KEYS)}",
                    field=f"{title}!{_letter(c + 1)}{top + 1}",
                )
        if current is not None:
            columns[c] = current
    return columns


def _languages(rows: list[tuple], first_data: int, columns: dict[int, str]) -> tuple[dict[int, str], int]:
    """The language of each answer column, when the row under the header labels them (then the
    answers start a row later), and the first answer row."""
    if first_data < len(rows):
        sub = rows[first_data]
        labels = {c: _LANGUAGE_LABELS.get(_text(v).strip().lower()) for c, v in enumerate(sub) if c in columns}
        if not _text(sub[0]).strip() and any(labels.values()):
            return {c: lang for c, lang in labels.items() if lang}, first_data + 1
    return {}, first_data


def _answer_cells(
    path: Path, title: str, row: tuple, excel_row: int, columns: dict[int, str], languages: dict[int, str]
) -> dict[str, dict[str, int]]:
    """condition -> language -> column of the row's answers (a bilingual sheet reads only the
    labelled columns; otherwise the language is told by the script)."""
    by_condition: dict[str, dict[str, int]] = {}
    for c in columns:
        if languages and c not in languages:
            continue
        value = _text(row[c]) if c < len(row) else ""
        if not value.strip():
            continue
        language = languages.get(c) or ("zh" if _CJK.search(value) else "en")
        slot = by_condition.setdefault(columns[c], {})
        if language in slot:
            raise InputError(
                path,
                f"two {language} answers for {columns[c]} in one row",
                field=f"{title}!{_letter(c + 1)}{excel_row}",
            )
        slot[language] = c
    return by_condition


def _units(
    source: str,
    title: str,
    row: tuple,
    excel_row: int,
    driver: str,
    group,
    condition: str,
    slot: dict[str, int],
    options: InterviewOptions,
) -> tuple[list[InterviewUnit], dict[str, str]]:
    """The decision processes of one driver's answer to one condition, paired across languages,
    and the cell of each language."""
    sides = {lang: Side(_text(row[c])) for lang, c in slot.items()}
    cells = {lang: f"{_letter(c + 1)}{excel_row}" for lang, c in slot.items()}
    units = []
    for p in pair(sides.get("zh"), sides.get("en"), options):
        main, language = (p.en, "en") if p.en is not None else (p.zh, "zh")
        zh = p.zh
        beside = zh is not None and language == "en"  # the Chinese original of an English unit
        units.append(
            InterviewUnit(
                unit_id=f"{source}#{title}!{cells[language]}.{main.index}",
                driver_id=driver,
                group=group,
                condition=condition,
                language=language,
                text=main.text,
                text_en=p.en.text if p.en is not None else None,
                text_zh=zh.text if zh is not None else None,
                alignment=p.alignment,
                source=source,
                sheet=title,
                cell=cells[language],
                span_start=main.start,
                span_end=main.end,
                zh_cell=cells["zh"] if beside else None,
                zh_span_start=zh.start if beside else None,
                zh_span_end=zh.end if beside else None,
                index=main.index,
                marker=main.marker,
                heading=main.heading or (zh.heading if zh else None),
            )
        )
    return units, cells


def _read_sheet(path: Path, source: str, title: str, rows: list[tuple], options: InterviewOptions, before: int = 0):
    units: list[InterviewUnit] = []
    warnings: list[str] = []
    top = next((r for r, row in enumerate(rows) if any(_text(v).strip() for v in row)), None)
    if top is None:
        return units, [f"{source}: sheet {title!r} is empty"]
    columns = _condition_columns(path, title, rows[top], top, extra_phrases(options.condition_phrases))
    languages, first_data = _languages(rows, top + 1, columns)
    seen: dict[str, int] = {}
    for r in range(first_data, len(rows)):
        row = rows[r]
        excel_row = r + 1
        head = _text(row[0] if row else None).strip()
        if not head:
            if any(c < len(row) and _text(row[c]).strip() for c in columns):
                warnings.append(f"{source}: {title}!A{excel_row}: answers without a driver id; row skipped")
            continue
        driver = _driver_of(path, title, head, excel_row, seen)
        group, notes = parse_group(head, f"{source}: {title}!A{excel_row}")
        warnings.extend(notes)
        by_condition = _answer_cells(path, title, row, excel_row, columns, languages)
        for condition in (k for k in KEYS if k in by_condition):
            found, cells = _units(
                source, title, row, excel_row, driver, group, condition, by_condition[condition], options
            )
            units.extend(found)
            if before + len(units) > options.max_units:
                raise InputError(
                    path,
                    f"more than interviews.max_units ({options.max_units}) decision processes",
                    field=f"{title}!{next(iter(cells.values()))}",
                )
    return units, warnings


def _driver_of(path: Path, title: str, head: str, excel_row: int, seen: dict[str, int]) -> str:
    """The driver id opening a row (``D01``), once per sheet."""
    match = _DRIVER.match(head)
    if not match:
        raise InputError(path, f"expected a driver id such as D01, got {head!r}", field=f"{title}!A{excel_row}")
    driver = match.group(1).upper()
    if driver in seen:
        raise InputError(path, f"driver {driver} again (first in row {seen[driver]})", field=f"{title}!A{excel_row}")
    seen[driver] = excel_row
    return driver
