"""The study's roster: ``drivers.csv`` (driver_id, group; optional can_log and label).

``group`` is the study's own name of a driver's group (the sample: ``ordinary``, ``professional``);
the cohort counts and the report show whatever groups the roster names.

``can_log`` absent or empty: the driver has no CAN data. ``label`` (``risky``, ``cautious`` or
empty): a label given by hand, used as given. A ``can_log`` that is named must exist."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Protocol

from pydantic import ValidationError

from mad_data.core.config import resolve_in
from mad_data.core.errors import InputError, input_file, read_text
from mad_data.core.files import config_key_error, csv_reader
from mad_data.core.options.study import StudySection
from mad_data.core.records import Driver

REQUIRED = ("driver_id", "group")
GROUP_EXPECTED = (
    "expected the name of the driver's group, the study's own word (letters, digits, '-', '_' and "
    "inner spaces, at most 40 characters; the sample uses ordinary and professional)"
)
OPTIONAL = ("can_log", "label")


class Study(Protocol):
    """What the roster reads of a study's config: its ``[study]`` table (the study floor's
    :class:`mad_data.study_plan.config.Config` has it)."""

    @property
    def study(self) -> StudySection: ...


def read_drivers(raw_dir: Path, config: Study) -> list[Driver]:
    """Read and check the roster; every problem names its line and column."""
    problems = check_drivers(raw_dir, config)
    if problems:
        raise problems[0]
    return _rows(raw_dir, config)[0]


def check_drivers(raw_dir: Path, config: Study) -> list[InputError]:
    return _rows(raw_dir, config)[1]


def roster_ids(raw_dir: Path, config: Study) -> set[str] | None:
    """Every driver id the roster names, on valid rows or not (so one bad row is one problem);
    None when the roster cannot be read at all (that is its own problem)."""
    path = Path(raw_dir) / config.study.drivers
    try:
        text = read_text(input_file(path, "roster not found", "a CSV file"))
    except InputError:
        return None
    try:
        return {(row.get("driver_id") or "").strip() for row in csv.DictReader(io.StringIO(text, newline=""))}
    except csv.Error:  # reported with its line by _rows
        return set()


def valid_drivers(raw_dir: Path, config: Study) -> list[Driver]:
    """The roster rows that pass their checks (for reporting on everything else)."""
    return _rows(raw_dir, config)[0]


def _rows(raw_dir: Path, config: Study) -> tuple[list[Driver], list[InputError]]:
    path = resolve_in(raw_dir, config.study.drivers, Path(raw_dir) / "mad-data.toml", "study.drivers")
    rel = Path(raw_dir) / config.study.drivers  # as the user would open it
    if not path.exists() and not path.is_symlink():  # named in mad-data.toml: at its line there
        config_file = Path(raw_dir) / "mad-data.toml"
        return [], [config_key_error(config_file, "study.drivers", f"roster {config.study.drivers!r} not found")]
    try:
        input_file(path, "roster not found (study.drivers in mad-data.toml)", "a CSV file")
    except InputError as exc:
        return [], [InputError(rel, exc.message)]
    drivers: list[Driver] = []
    problems: list[InputError] = []
    seen: dict[str, int] = {}
    folded: dict[str, tuple[str, int]] = {}  # casefolded id -> (id, line)
    try:
        text = read_text(path)
    except InputError as exc:
        return [], [exc]
    try:
        _read_rows(raw_dir, rel, text, drivers, problems, seen, folded)
    except InputError as exc:  # the CSV itself is unreadable (a field over the csv module's limit)
        return drivers, problems + [exc]
    if not drivers and not problems:
        problems.append(InputError(rel, "no drivers listed", line=1))
    return drivers, problems


def _read_rows(
    raw_dir: Path,
    rel: Path,
    text: str,
    drivers: list[Driver],
    problems: list[InputError],
    seen: dict[str, int],
    folded: dict[str, tuple[str, int]],
) -> None:
    with io.StringIO(text, newline="") as handle:
        reader = csv_reader(handle, rel, dict_rows=True)
        missing = [c for c in REQUIRED if c not in (reader.fieldnames or [])]
        if missing:
            problems.append(InputError(rel, f"missing column(s) {missing}; expected {list(REQUIRED)}", line=1))
            return
        header = list(reader.fieldnames or [])
        for row in reader:
            line = reader.first_line
            width = len(header) + len(row.get(None) or []) - sum(1 for c in header if row.get(c) is None)
            if width != len(header):  # a short row would silently lose its can_log, a long one shift
                problems.append(
                    InputError(
                        rel,
                        f"{width} cells, expected {len(header)}: {','.join(header)}{reader.span_note()}",
                        line=line,
                    )
                )
                continue
            broken = [c for c in (*REQUIRED, "can_log") if any(e in (row.get(c) or "") for e in "\r\n")]
            if broken:  # no id, group or path holds a line break (another column may)
                problems.append(
                    InputError(rel, f"{broken[0]} holds a line break{reader.span_note()}", line=line, field=broken[0])
                )
                continue
            values = {c: (row.get(c) or "").strip() for c in REQUIRED}
            values.update({c: (row.get(c) or "").strip() or None for c in OPTIONAL})
            try:
                driver = Driver(**values)  # type: ignore[arg-type]  # the label's Literal is checked by pydantic
            except ValidationError as exc:
                first = exc.errors()[0]
                message = GROUP_EXPECTED if first["loc"][0] == "group" else first["msg"]
                problems.append(
                    InputError(
                        rel,
                        f"{message} (got {values.get(str(first['loc'][0]))!r})",
                        line=line,
                        field=str(first["loc"][0]),
                    )
                )
                continue
            if driver.driver_id in seen:
                problems.append(
                    InputError(
                        rel,
                        f"driver {driver.driver_id} already on line {seen[driver.driver_id]}",
                        line=line,
                        field="driver_id",
                    )
                )
                continue
            other = folded.get(driver.driver_id.casefold())
            if other is not None:
                problems.append(
                    InputError(
                        rel,
                        f"driver {driver.driver_id} differs from driver {other[0]} on line "
                        f"{other[1]} only in case; ids must differ in more than case",
                        line=line,
                        field="driver_id",
                    )
                )
                continue
            seen[driver.driver_id] = line
            folded[driver.driver_id.casefold()] = (driver.driver_id, line)
            if driver.can_log is None:
                drivers.append(driver)
                continue
            try:
                log = resolve_in(raw_dir, driver.can_log, rel, "can_log", line)
            except InputError as exc:
                problems.append(exc)
                continue
            try:
                input_file(log, "not found", "a CAN log file")
            except InputError as exc:
                what = exc.message if exc.message.startswith(("not found", "cannot")) else f"is {exc.message}"
                problems.append(InputError(rel, f"CAN log {driver.can_log!r} {what}", line=line, field="can_log"))
                continue
            drivers.append(driver)
