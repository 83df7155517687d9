"""Questionnaires: the drivers' MDSI (and, later, the human-evaluation questionnaires)."""

from __future__ import annotations

import csv
from pathlib import Path

from mad_data.errors import InputError


class CheckedReader:
    """A ``csv.reader`` / ``csv.DictReader`` whose ``csv.Error`` (a field over the csv module's
    limit of 131,072 characters, a NUL byte) is an InputError naming the file and line."""

    def __init__(self, reader, path: str | Path) -> None:
        self._reader, self._path = reader, path

    def _refuse(self, exc: csv.Error, start: int) -> InputError:
        return InputError(self._path, f"not readable as CSV: {exc}", line=start)  # the record's first line

    def __iter__(self):
        return self

    def __next__(self):
        start = self._reader.line_num + 1
        try:
            return next(self._reader)
        except csv.Error as exc:
            raise self._refuse(exc, start) from None

    @property
    def line_num(self) -> int:
        return self._reader.line_num

    @property
    def fieldnames(self):
        try:
            return self._reader.fieldnames
        except csv.Error as exc:
            raise self._refuse(exc, 1) from None

    @fieldnames.setter
    def fieldnames(self, value) -> None:
        self._reader.fieldnames = value


def csv_reader(handle, path: str | Path, *, dict_rows: bool = False) -> CheckedReader:
    """``csv.reader(handle)`` (or ``csv.DictReader``) with errors that name ``path`` and the line."""
    return CheckedReader(csv.DictReader(handle) if dict_rows else csv.reader(handle), path)


def study_mdsi(raw: Path, config, driver_ids: set[str]):
    """The study's MDSI key and every answering driver's scores, checked against the roster:
    answers from a driver the roster does not list are an error (naming the line)."""
    from mad_data.survey.mdsi import read_answers, read_key, score_driver

    key = read_key(raw / config.mdsi.key)
    answers = read_answers(raw / config.mdsi.answers, key)
    for driver, line in sorted(answers.lines.items(), key=lambda x: x[1]):
        if driver not in driver_ids:
            raise InputError(raw / config.mdsi.answers, f"driver {driver} answered the MDSI but is not in "
                             f"{config.study.drivers}", line=line, field="driver_id")
    options = config.mdsi
    scores = {d: score_driver(d, row, key, options.min_answered, options.style_rule, options.style_threshold)
              for d, row in answers.rows.items()}
    return key, scores
