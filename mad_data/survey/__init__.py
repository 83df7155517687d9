"""Questionnaires: the drivers' MDSI (and, later, the human-evaluation questionnaires)."""

from __future__ import annotations

from pathlib import Path

from mad_data.errors import InputError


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
