"""``mad-data validate``: every problem of a raw folder at once."""

from __future__ import annotations

from pathlib import Path

from mad_data.can.database import database_alone
from mad_data.can.ingest import ingest_log, map_driver_channels
from mad_data.can.readers import disguised, log_format, scan_text_log
from mad_data.can.readers.base import Limits
from mad_data.core.errors import InputError
from mad_data.core.roster import check_drivers, roster_ids, valid_drivers
from mad_data.engine.executor import run_all
from mad_data.interviews import interview_files, read_interview_file
from mad_data.study_plan.config import CONFIG_NAME, load_config
from mad_data.survey.mdsi import study_mdsi

#: malformed lines listed per log; past that, one line says how many more there are
MAX_PROBLEMS_PER_FILE = 3


def _check_log(raw_dir: str, driver_id: str, can_log: str) -> list[InputError | str]:
    """The log's problems, or (when it ingests) its warnings as strings: values outside their range."""

    raw = Path(raw_dir)
    config = load_config(raw)
    path = raw / can_log
    try:
        fmt = log_format(path)
        problem = disguised(path, fmt)
        if problem:
            return [InputError(path, problem, field="offset 0")]
        problems, count = scan_text_log(path, fmt, Limits.of(config.can), keep_first=MAX_PROBLEMS_PER_FILE)
        if count > len(problems):
            problems.append(
                InputError(
                    path,
                    f"{count} malformed lines in all, {count - len(problems)} more not listed "
                    f"(the first {len(problems)} are above)",
                )
            )
        if problems:
            return problems
        database = database_alone(raw / config.can.database)
        database_path = raw / config.can.database
        mapped = map_driver_channels(database, config.can, driver_id, database_path, config_file=raw / CONFIG_NAME)
        _, report = ingest_log(driver_id, path, can_log, database, mapped, config.can, config.resample)
    except InputError as exc:
        return [exc]
    return [f"{driver_id}: {w}" for w in report.warnings]


def _check_interviews(raw: Path, config) -> list[InputError]:
    """Every interview file read as the build reads it, each file's first problem reported."""

    found = []
    files, _ = interview_files(raw / config.interviews.folder)
    for path in files:
        try:
            read_interview_file(path, config.interviews)
        except InputError as exc:
            found.append(exc)
    return found


def _check_channels(raw: Path, config, drivers) -> list[InputError]:
    """The signal database, then every mapped channel on its own, as the build maps them: the
    study's map, and each logged driver's (``[can.drivers.<id>.channels]`` merged over it). Three
    misspelt signals are three problems, each with its line of mad-data.toml and the closest names."""
    from mad_data.study_plan.plan import check_database

    database_path = raw / config.can.database
    try:
        check_database(raw, config)
        database = database_alone(database_path)
    except InputError as exc:
        return [exc]
    found: list[InputError] = []
    for driver_id in (None, *(d.driver_id for d in drivers)):
        problems: list[InputError] = []
        map_driver_channels(
            database, config.can, driver_id, database_path, config_file=raw / CONFIG_NAME, problems=problems
        )
        seen = {str(exc) for exc in found}  # a study channel's problem once, not once per driver
        found.extend(exc for exc in problems if str(exc) not in seen)
    return found


def _check_plan_inputs(raw: Path, config) -> list[InputError]:
    """The build's own plan, and every raw input its stages read that is not a file, each named by
    the first stage that reads it, as the build refuses it."""
    from mad_data.engine.runner import missing_input
    from mad_data.study_plan.plan import plan

    try:
        stages = [stage for level in plan(raw, config) for stage in level]
    except InputError as exc:
        return [exc]
    missing: dict = {}
    for stage in stages:
        for rel in stage.inputs:
            if not (raw / rel).is_file():
                missing.setdefault(rel, stage)
    return [missing_input(raw / rel, stage) for rel, stage in missing.items()]


def notes(raw_dir: str | Path) -> list[str]:
    """One line per input the study lacks (what the build will skip), for a study without problems."""
    from mad_data.study_plan.plan import skipped_inputs

    raw = Path(raw_dir)
    config = load_config(raw)
    return skipped_inputs(raw, config, valid_drivers(raw, config))


def validate(raw_dir: str | Path, jobs: int = 1, progress=None, warnings: list[str] | None = None) -> list[InputError]:
    """Check config, roster, signal database and every CAN log; return all problems found.

    ``progress(label, total)``, when given, returns a function called once per log checked;
    ``warnings``, when given, receives what the build would warn about (values outside their range)."""

    raw = Path(raw_dir)
    try:
        config = load_config(raw)
    except InputError as exc:
        return [exc]
    from mad_data.study_plan.plan import has_interviews, has_mdsi, plan  # a missing optional input is no problem

    problems = check_drivers(raw, config)
    drivers = [d for d in valid_drivers(raw, config) if d.can_log]  # fine rows still get their logs checked
    if config.can is not None:
        mapping = _check_channels(raw, config, drivers)
        if mapping:
            return problems + mapping
    elif drivers:
        try:
            plan(raw, config)  # the plan's own refusal of logs without a [can] section
        except InputError as exc:
            return problems + [exc]
    try:
        if has_mdsi(raw, config):
            study_mdsi(raw, config, roster_ids(raw, config))
    except InputError as exc:
        problems.append(exc)
    try:
        if has_interviews(raw, config):
            problems.extend(_check_interviews(raw, config))
    except InputError as exc:
        problems.append(exc)
    if not problems:  # the inputs every stage of the build's own plan reads (a curation file, a template)
        problems = _check_plan_inputs(raw, config)
    tick = progress("checking CAN logs", len(drivers)) if progress else None
    for found in run_all(_check_log, [(str(raw), d.driver_id, d.can_log) for d in drivers], jobs=jobs, progress=tick):
        problems.extend(f for f in found if isinstance(f, InputError))
        if warnings is not None:
            warnings.extend(f for f in found if isinstance(f, str))
    return problems


def unstated_card_fields(raw_dir: str | Path) -> list[str]:
    """What the study's dataset card will have to call unstated (a licence above all)."""
    from mad_data.dataset.card import card_options, unstated
    from mad_data.study_plan.plan import stated_study_name

    config = load_config(Path(raw_dir))
    return unstated(card_options(config.dataset, stated_study_name(config)))
