"""The stages of ``mad-data build`` and the plan that wires them.

ingest/<driver>  CAN log → ``telemetry/driver=<id>/part-0.parquet`` + ``ingest/<id>.json``
drivers          roster + telemetry → ``drivers.parquet`` + ``drivers.csv``
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from mad_data.build import Stage
from mad_data.config import Config, load_config
from mad_data.models import DriverStats
from mad_data.outputs import write_csv, write_json, write_parquet
from mad_data.study import read_drivers


def telemetry_path(driver_id: str) -> str:
    return f"telemetry/driver={driver_id}/part-0.parquet"


def ingest_report_path(driver_id: str) -> str:
    return f"ingest/{driver_id}.json"


def plan(raw: Path, config: Config) -> list[list[Stage]]:
    drivers = read_drivers(raw, config)
    can_sha = config.section_digest("can", "resample")
    ingest = [
        Stage(
            name=f"ingest/{d.driver_id}",
            function=stage_ingest,
            params=(d.driver_id, d.can_log),
            inputs=(d.can_log, config.can.database),
            outputs=(telemetry_path(d.driver_id), ingest_report_path(d.driver_id)),
            config_sha256=can_sha,
        )
        for d in drivers
    ]
    upstream = tuple(out for stage in ingest for out in stage.outputs)
    table = Stage(
        name="drivers",
        function=stage_drivers,
        inputs=(config.study.drivers,),
        upstream=upstream,
        outputs=("drivers.parquet", "drivers.csv"),
        config_sha256=config.section_digest("study", "driver_stats"),
    )
    return [ingest, [table]]


def stage_ingest(raw_dir: str, work_dir: str, tmp_dir: str, driver_id: str, can_log: str) -> None:
    from mad_data.can.ingest import ingest_log, load_database, map_channels

    raw = Path(raw_dir)
    config = load_config(raw)
    database_path = raw / config.can.database
    database = load_database(database_path)
    mapped = map_channels(database, config.can, database_path)
    table, report = ingest_log(driver_id, raw / can_log, can_log, database, mapped, config.can, config.resample)
    tmp = Path(tmp_dir)
    write_parquet(table, tmp / telemetry_path(driver_id))
    write_json(report.model_dump(mode="json"), tmp / ingest_report_path(driver_id))


def driver_stats(driver_id: str, group: str, source: str, telemetry: pd.DataFrame, config: Config) -> DriverStats:
    """Means of one drive under ``config.driver_stats``."""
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
        driver_id=driver_id, group=group, samples=len(telemetry), samples_used=int(used.sum()),
        duration_s=duration, mean_speed_mps=mean("speed_mps"), mean_throttle_pct=mean("throttle_pct"),
        mean_brake_pct=mean("brake_pct"), stationary=options.stationary, source=source,
    )


def stage_drivers(raw_dir: str, work_dir: str, tmp_dir: str) -> None:
    raw, work, tmp = Path(raw_dir), Path(work_dir), Path(tmp_dir)
    config = load_config(raw)
    rows = []
    for driver in sorted(read_drivers(raw, config), key=lambda d: d.driver_id):
        telemetry = pd.read_parquet(work / telemetry_path(driver.driver_id))
        report = json.loads((work / ingest_report_path(driver.driver_id)).read_text(encoding="utf-8"))
        stats = driver_stats(driver.driver_id, driver.group, report["log"], telemetry, config)
        rows.append(stats.model_dump(mode="json"))
    frame = pd.DataFrame(rows, columns=list(DriverStats.model_fields))
    write_parquet(frame, tmp / "drivers.parquet")
    write_csv(frame, tmp / "drivers.csv")
