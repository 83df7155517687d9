"""The stages of ``mad-data build``, each declaring what it reads and writes; their order is
derived from those declarations (:mod:`mad_data.study_plan.dag`), not listed here.

ingest/<driver>  CAN log → ``telemetry/driver=<id>/part-0.parquet`` + ``ingest/<id>.json``
drivers          roster + telemetry + MDSI → ``drivers.parquet``, ``drivers.csv``, ``cohort.json``
demonstrations   interviews + labels → ``demonstrations/*.jsonl``, ``units.parquet``, ``prompts/*.txt``
report           the cohort and demonstrations part of the report → ``report/``
(then)           the dataset card: ``README.md``, ``croissant.json``, ``SHA256SUMS``
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from mad_data.core.catalog import Processed, driver_columns
from mad_data.core.errors import ConfigError
from mad_data.core.files import config_key_error
from mad_data.core.records import MDSI_COLUMNS, DriverRow, DriverStats
from mad_data.core.roster import read_drivers
from mad_data.core.writers import write_csv, write_json, write_parquet
from mad_data.engine.runner import Stage
from mad_data.study_plan.config import CONFIG_NAME, Config, declared, load_config
from mad_data.study_plan.dag import derive

telemetry_path = Processed.rel_telemetry
ingest_report_path = Processed.rel_ingest_report


#: the modules each stage runs (mad_data.engine.code follows their imports); this module's own
#: bytes count for every stage whose function lives here
INGEST_CODE = ("mad_data.can.database", "mad_data.can.ingest", "mad_data.core.writers")
DRIVERS_CODE = (
    "mad_data.core.records",
    "mad_data.core.roster",
    "mad_data.core.writers",
    "mad_data.labels",
    "mad_data.survey.mdsi",
)


def plan(raw: Path, config: Config, overrides: tuple = ()) -> list[list[Stage]]:
    """The build's stages, level by level, in the order derived from what each declares it reads
    and writes (:func:`mad_data.study_plan.dag.derive`); ``overrides`` (``(dotted key, value)``
    pairs from the command line) reach every stage, and are part of its fingerprint. A stage whose
    inputs the study does not have is left out (the drivers stage says which, see
    :func:`skipped_inputs`)."""
    return derive(stages(raw, config, overrides)).levels


def stages(raw: Path, config: Config, overrides: tuple = ()) -> list[Stage]:
    """Every stage of the study, each with its own declaration of what it reads and writes. The
    list's order is no run order (the DAG follows from the declarations); it only orders the
    stages within one level, which run side by side."""
    drivers = read_drivers(raw, config)
    logged = [d for d in drivers if d.can_log]
    if logged and config.can is None:
        raise ConfigError(
            raw / CONFIG_NAME,
            f"{config.study.drivers} names CAN logs ({logged[0].can_log}, ...) but there is no [can] section",
            field="can",
        )
    if logged:
        check_database(raw, config)
    found = [ingest_stage(config, d.driver_id, d.can_log, overrides) for d in logged]
    found.append(drivers_stage(raw, config, [d.driver_id for d in logged], overrides))
    interviews = has_interviews(raw, config)  # after [mdsi]'s paths: the first missing one is named
    if interviews:
        found.append(demonstrations_stage(raw, config, overrides))
    found.append(report_stage(config, interviews, overrides))
    return found


def ingest_stage(config: Config, driver_id: str, can_log: str, overrides: tuple = ()) -> Stage:
    """One driver's CAN log and the database → the driver's telemetry and ingest report."""
    return Stage(
        name=f"ingest/{driver_id}",
        function=stage_ingest,
        params=(driver_id, can_log, overrides),
        inputs=(can_log, config.can.database),
        outputs=(telemetry_path(driver_id), ingest_report_path(driver_id)),
        config_sha256=ingest_digest(config, driver_id),
        code=INGEST_CODE,
        revision="3",  # 2: telemetry rows carry their driver_id; 3: the report counts values out of range
    )


def drivers_stage(raw: Path, config: Config, logged: list[str], overrides: tuple = ()) -> Stage:
    """The roster, the MDSI answers and every logged driver's telemetry and ingest report → the
    driver table and the cohort."""
    mdsi = (config.mdsi.answers, config.mdsi.key) if has_mdsi(raw, config) else ()
    return Stage(
        name="drivers",
        function=stage_drivers,
        params=(overrides,),
        inputs=(config.study.drivers, *mdsi),
        upstream=tuple(rel for d in logged for rel in (telemetry_path(d), ingest_report_path(d))),
        outputs=(Processed.DRIVERS_PARQUET, Processed.DRIVERS_CSV, Processed.COHORT_JSON),
        config_sha256=config.section_digest("study", "driver_stats", "mdsi", "style"),
        code=DRIVERS_CODE,
        revision="2",  # 2: cohort.json carries the label sensitivity and the questionnaire counts
    )


def demonstrations_stage(raw: Path, config: Config, overrides: tuple = ()) -> Stage:
    """The interviews and the driver labels → the demonstrations and prompts (:mod:`mad_data.demos.stage`)."""
    from mad_data.demos.stage import OUTPUTS, READS, REVISION, demonstration_inputs, stage_demonstrations

    return Stage(
        name="demonstrations",
        function=stage_demonstrations,
        revision=REVISION,
        params=(overrides,) if overrides else (),
        inputs=demonstration_inputs(raw, config),
        upstream=READS,
        outputs=OUTPUTS,
        config_sha256=config.section_digest("interviews", "demos"),
        code=("mad_data.demos.stage",),
    )


def report_stage(config: Config, interviews: bool, overrides: tuple = ()) -> Stage:
    """The driver table, the cohort and (with interviews) the demonstrations → ``report/``."""
    from mad_data.demos.stage import OUTPUTS as DEMONSTRATIONS

    return Stage(
        name="report",
        function=stage_report,
        params=(overrides,) if overrides else (),
        upstream=(Processed.DRIVERS_CSV, Processed.COHORT_JSON, *(DEMONSTRATIONS if interviews else ())),
        output_dirs=(Processed.REPORT_DIR,),
        config_sha256=config.section_digest("report"),
        code=("mad_data.report.build",),
        revision="3",  # 2: the cohort section shows the label sensitivity and the questionnaire counts; 3: contents
    )


def has_mdsi(raw: Path, config: Config) -> bool:
    """Whether the study has MDSI answers and key; a file named in ``[mdsi]`` that is missing is
    an error, a default path that is missing means the study has no questionnaire."""
    for field in ("answers", "key"):
        rel = getattr(config.mdsi, field)
        if not os.path.lexists(raw / rel):  # present but a FIFO or a folder: refused when read
            if declared(config.mdsi, field):
                raise config_key_error(raw / CONFIG_NAME, f"mdsi.{field}", f"{rel!r} not found")
            return False
    return True


def check_database(raw: Path, config: Config) -> None:
    """Refuse a signal database that is missing at its line of mad-data.toml (the build's ingest
    stages read it; validate checks it first)."""
    if config.can is not None and not os.path.lexists(raw / config.can.database):  # a FIFO: refused when read
        raise config_key_error(raw / CONFIG_NAME, "can.database", f"signal database {config.can.database!r} not found")


def has_interviews(raw: Path, config: Config) -> bool:
    """Whether the study has interviews: a folder holding anything but hidden files. An empty
    folder (``mad-data init`` makes one) is an absent input, not a stage that writes empty prompt
    files; a folder declared in ``[interviews]`` and missing is an error."""
    return _interview_folder(raw, config) == "present"


def _interview_folder(raw: Path, config: Config) -> str:
    """``present``, ``empty`` or ``missing`` (declared and missing: a ConfigError)."""
    folder = raw / config.interviews.folder
    if folder.is_dir():
        return "present" if any(not p.name.startswith(".") for p in folder.iterdir()) else "empty"
    if declared(config.interviews, "folder"):
        raise config_key_error(
            raw / CONFIG_NAME, "interviews.folder", f"interview folder {config.interviews.folder!r} not found"
        )
    return "missing"


def skipped_inputs(raw: Path, config: Config, drivers) -> list[str]:
    """One line per input the study lacks: which stages it skips and why."""
    lines = []
    if not any(d.can_log for d in drivers):
        lines.append(
            f"no CAN logs ({config.study.drivers} names none): ingest skipped; no driving statistics, "
            "labels only as given in drivers.csv"
        )
    if not has_mdsi(raw, config):
        hint = (
            "; set [style] require_questionnaire = false to label by the driving alone"
            if any(d.can_log for d in drivers)
            else ""
        )
        lines.append(
            f"no MDSI answers ({config.mdsi.answers} or {config.mdsi.key} not found): the label rule "
            + (
                f"cannot label anyone (style.require_questionnaire = true{hint})"
                if config.style.require_questionnaire
                else "uses the driving alone (style.require_questionnaire = false)"
            )
        )
    state = _interview_folder(raw, config)
    if state != "present":
        why = "is empty" if state == "empty" else "not found"
        lines.append(f"no interviews ({config.interviews.folder}/ {why}): demonstrations and prompts skipped")
    return lines


def stage_report(raw_dir: str, work_dir: str, tmp_dir: str, overrides: tuple = ()) -> list[str]:
    """The cohort and demonstrations part of the report, into ``report/``."""
    from mad_data.report import build_report

    config = load_config(Path(raw_dir), overrides)
    build_report(Path(work_dir), None, None, Processed(Path(tmp_dir)).report_dir, config.report, guard=False)
    return []


def finalize(staging: Path, config: Config) -> list[str]:
    """After every stage and the manifest: the dataset card, Croissant metadata and the
    checksums of every file (which is why this comes last)."""
    from mad_data.dataset.card import write_dataset_card

    return write_dataset_card(staging, config.dataset, stated_study_name(config))


def stated_study_name(config: Config) -> str | None:
    """``[study].name`` when the study states it (the default name is no one's claim)."""
    return config.study.name if "name" in config.study.model_fields_set else None


def ingest_digest(config: Config, driver_id: str) -> str:
    """sha256 of the options one driver's ingest depends on: the study's CAN options with that
    driver's own channel map and bus, and the resampling (another driver's exception is not
    among them)."""
    import hashlib

    can = config.can.model_dump(mode="json", exclude={"drivers", "channels", "bus"})
    can["channels"] = {k: v.model_dump(mode="json") for k, v in sorted(config.can.channels_for(driver_id).items())}
    can["bus"] = config.can.bus_for(driver_id)
    data = {"can": can, "resample": config.resample.model_dump(mode="json")}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def stage_ingest(
    raw_dir: str, work_dir: str, tmp_dir: str, driver_id: str, can_log: str, overrides: tuple = ()
) -> list[str]:
    from mad_data.can.compiled import load_compiled
    from mad_data.can.ingest import ingest_log, map_driver_channels

    raw = Path(raw_dir)
    config = load_config(raw, overrides)
    database_path = raw / config.can.database
    # compiled once for all the build's workers (the others wait for it, then read the cache)
    database, warnings = load_compiled(database_path)
    warnings = [w.replace(str(raw) + "/", "", 1) for w in warnings]  # paths relative to the raw folder
    mapped = map_driver_channels(database, config.can, driver_id, database_path, config_file=raw / CONFIG_NAME)
    table, report = ingest_log(driver_id, raw / can_log, can_log, database, mapped, config.can, config.resample)
    warnings += report.warnings  # values outside their range
    report = report.model_copy(update={"warnings": warnings})
    tmp = Path(tmp_dir)
    write_parquet(table, tmp / telemetry_path(driver_id))
    write_json(report.model_dump(mode="json"), tmp / ingest_report_path(driver_id))
    return [f"{driver_id}: {w}" for w in warnings]


def driver_stats(driver_id: str, group: str, source: str, telemetry, config: Config) -> DriverStats:
    """Means of one drive under ``config.driver_stats``."""
    import numpy as np  # numpy and pandas load when a stage runs, not when the plan is made

    options = config.driver_stats
    speed = telemetry["speed_mps"].to_numpy()
    used = ~np.isnan(speed)
    if options.stationary == "exclude":
        used &= speed >= options.stationary_speed_mps

    def mean(column: str) -> float | None:
        values = telemetry[column].to_numpy()[used]
        values = values[~np.isnan(values)]
        return float(values.mean()) if values.size else None

    duration = float(telemetry["t_s"].iloc[-1]) if len(telemetry) else 0.0
    return DriverStats(
        driver_id=driver_id,
        group=group,
        samples=len(telemetry),
        samples_used=int(used.sum()),
        duration_s=duration,
        mean_speed_mps=mean("speed_mps"),
        mean_throttle_pct=mean("throttle_pct"),
        mean_brake_pct=mean("brake_pct"),
        stationary=options.stationary,
        source=source,
    )


def _drive_row(driver, work: Path, config: Config) -> dict:
    """The drive columns of one driver: from the telemetry, or empty without a CAN log."""
    if not driver.can_log:
        empty = dict.fromkeys(("samples", "samples_used", "duration_s", "source"))
        means = dict.fromkeys(("mean_speed_mps", "mean_throttle_pct", "mean_brake_pct"))
        return {
            "driver_id": driver.driver_id,
            "group": driver.group,
            **empty,
            **means,
            "stationary": config.driver_stats.stationary,
        }
    import pandas as pd

    telemetry = pd.read_parquet(work / telemetry_path(driver.driver_id))
    report = json.loads((work / ingest_report_path(driver.driver_id)).read_text(encoding="utf-8"))
    return driver_stats(driver.driver_id, driver.group, report["log"], telemetry, config).model_dump()


def _given_labels(rows: list[dict], drivers, driving: bool) -> list[str]:
    """Apply the labels drivers.csv gives; keep the rule's as ``computed_label``. Returns the
    warning listing disagreements."""
    given = {d.driver_id: d.label for d in drivers}
    disagree = []
    for row in rows:
        computed, reason = row["label"], row["label_reason"]
        row["computed_label"] = computed if driving else None
        label = given[row["driver_id"]]
        if label is None:
            row["label_source"] = "computed"
            if not driving:
                row["label_reason"] = "no label given in drivers.csv and no CAN data"
            continue
        row["label"], row["label_source"] = label, "given"
        row["label_reason"] = "given in drivers.csv" + (f"; the rule: {computed} ({reason})" if driving else "")
        if driving and computed != label:
            disagree.append(f"{row['driver_id']} given {label}, computed {computed}")
    if not disagree:
        return []
    return [f"given labels disagree with the label rule for {len(disagree)} driver(s): {'; '.join(disagree)}"]


def _mdsi_columns(row: dict, found, key) -> None:
    row["mdsi_answered"] = sum(found.answered.values()) if found else 0
    row["mdsi_risky_score"] = found.risky if found else None
    row["mdsi_cautious_score"] = found.cautious if found else None
    row["mdsi_style"] = found.style if found else None
    for factor in key.factors() if key else ():
        row[MDSI_COLUMNS[factor]] = found.factors[factor] if found else None


def stage_drivers(raw_dir: str, work_dir: str, tmp_dir: str, overrides: tuple = ()) -> list[str]:
    import pandas as pd

    from mad_data.labels import assess_cohort
    from mad_data.survey.mdsi import study_mdsi

    raw, work, tmp = Path(raw_dir), Path(work_dir), Path(tmp_dir)
    config = load_config(raw, overrides)
    drivers = sorted(read_drivers(raw, config), key=lambda d: d.driver_id)
    warnings = skipped_inputs(raw, config, drivers)
    mdsi = has_mdsi(raw, config)
    key, scores = study_mdsi(raw, config, {d.driver_id for d in drivers}) if mdsi else (None, {})
    rows = [_drive_row(driver, work, config) for driver in drivers]
    assessed, cohort = assess_cohort(rows, scores, config.style)
    warnings.extend(_given_labels(assessed, drivers, any(d.can_log for d in drivers)))
    for row in assessed:
        found = scores.get(row["driver_id"])
        row["outlier_test"] = config.style.speed_test
        _mdsi_columns(row, found, key)
        if found:
            warnings.extend(found.warnings)
        elif mdsi:
            warnings.append(f"driver {row['driver_id']}: no MDSI answers in {config.mdsi.answers}")
        DriverRow.model_validate(row)  # the published record, checked before it is written
    columns = driver_columns(key.factors() if key else ())
    frame = pd.DataFrame(assessed, columns=columns)
    for column in columns:  # keep numeric columns numeric when some drivers have no value
        if frame[column].dtype == object and column.endswith(("_stat", "_crit", "_p", "_pct", "_z", "_score", "_s")):
            frame[column] = frame[column].astype("float64")
    for column in ("samples", "samples_used"):
        if frame[column].dtype == object:
            frame[column] = frame[column].astype("Int64")
    write_parquet(frame, Processed(tmp).drivers_parquet)
    write_csv(frame, Processed(tmp).drivers_csv)
    options = config.mdsi
    cohort.update(
        {
            "mdsi": {
                "key": config.mdsi.key,
                "structure": key.structure,
                "rule": options.style_rule,
                "threshold": options.style_threshold,
                "min_answered": options.min_answered,
            }
            if key
            else None,
            "stationary": config.driver_stats.stationary,
            "labels": {
                label: sorted(r["driver_id"] for r in assessed if r["label"] == label)
                for label in ("risky", "cautious", "unlabelled")
            },
            "warnings": warnings,
        }
    )
    write_json(cohort, Processed(tmp).cohort_json)
    return warnings


def finalize_intact(out: Path) -> list[str] | None:
    """finalize's outputs in ``out`` when its ``SHA256SUMS`` still holds for every file (the card
    and the Croissant file included); None: they are written again."""
    from mad_data.dataset.checksums import checksums_hold

    return [rel for rel in finalize.outputs if (out / rel).is_file()] if checksums_hold(out) else None


#: the files finalize writes (the build counts them as its own when it replaces the folder)
finalize.outputs = (Processed.DEMONSTRATIONS_PARQUET, Processed.CARD, Processed.CROISSANT, Processed.SHA256SUMS)
finalize.code = ("mad_data.dataset.card",)  # with this module: the manifest's "finalize" fingerprint
finalize.intact = finalize_intact  # a build that changed nothing keeps the card instead of writing it
plan.finalize = finalize  # run_build calls it after the manifest
plan.load_config = load_config  # and this before the plan: the engine below knows no study config
