"""Records that cross module boundaries. ``schemas/`` holds their JSON Schema (see
:func:`mad_data.schemas.json_schemas`); a test fails when the two drift."""

from __future__ import annotations

from enum import Enum
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, create_model

DRIVER_ID = r"^[A-Za-z][A-Za-z0-9_-]*$"
#: a roster group is the study's own word (the sample's ordinary and professional, or novice,
#: taxi, ...): one to 40 characters, letters, digits, ``_``, ``-`` and inner spaces
GROUP = r"^[^\W_](?:[\w -]{0,38}[\w-])?$"


class Record(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Provenance(Record):
    """Where a derived record came from."""

    source: str = Field(description="file, relative to the raw folder")
    line: int | None = Field(default=None, description="1-based line, where the source has lines")
    offset: int | None = Field(default=None, description="byte or character offset, where known")
    sheet: str | None = None
    cell: str | None = None


class Driver(Record):
    """One row of the study's ``drivers.csv``."""

    driver_id: str = Field(pattern=DRIVER_ID, description="string id such as D01")
    group: str = Field(pattern=GROUP)  # no description: croissant.json of processed/ stays as it was
    can_log: str | None = Field(
        default=None, description="CAN log of the drive, relative to the raw folder; none: no CAN data"
    )
    label: Literal["cautious", "risky"] | None = Field(  # the order demos.records uses: typing caches equal Literals
        default=None, description="a label given by hand, used as given; none: the label rule decides"
    )


class ValueRange(Record):
    """The decoded samples of one signal or channel against the range they can take."""

    minimum: float | None = Field(description="the least value accepted; none: no lower bound")
    maximum: float | None = Field(description="the greatest value accepted; none: no upper bound")
    unit: str | None = Field(description="the unit of the bounds and values")
    source: str = Field(description="where the range comes from: the database, or the can.bounds option")
    samples: int = Field(ge=0, description="decoded samples (frames carrying the value, before resampling)")
    outside: int = Field(ge=0, description="samples outside [minimum, maximum], not-a-number ones included")
    observed_min: float | None = Field(description="the least finite sample; none: no finite sample")
    observed_max: float | None = Field(description="the greatest finite sample; none: no finite sample")


class IngestReport(Record):
    """What ingesting one CAN log found."""

    driver_id: str = Field(pattern=DRIVER_ID)
    log: str = Field(description="the log, relative to the raw folder")
    log_format: str = Field(description="reader used, by suffix: blf, asc, log, csv, trc, mf4, db")
    reader: str = Field(description="the code path that read the frames")
    start_unix_s: float | None = Field(description="timestamp of the first frame (seconds since 1970)")
    duration_s: float = Field(ge=0)
    frames_read: int = Field(ge=0)
    frames_decoded: dict[str, int] = Field(description="mapped messages: frames decoded per message")
    unknown_ids: dict[str, int] = Field(description="ids the channel map does not use: frames per id (hex)")
    frames_longer_than_database: dict[str, int] = Field(
        description="mapped messages: frames with more data bytes than the database defines (decoded; the rest ignored)"
    )
    bad_frames: int = Field(ge=0, description="frames or lines skipped as malformed")
    gaps: dict[str, int] = Field(description="per channel: frame gaps longer than resample.max_gap_s")
    samples: int = Field(ge=0, description="rows of the resampled telemetry")
    rate_hz: float = Field(gt=0)
    max_gap_s: float = Field(gt=0)
    bus: int | None = Field(description="the bus kept (can.bus), none for all")
    id_match: str = Field(description="how ids found database messages (can.id_match)")
    signal_ranges: dict[str, ValueRange] = Field(
        default={},
        description="per mapped signal (MESSAGE.SIGNAL): its decoded values against the range the database states",
    )
    channel_ranges: dict[str, ValueRange] = Field(
        default={}, description="per mapped channel: its values, converted, against the physical bounds (can.bounds)"
    )
    warnings: list[str] = Field(
        default=[], description="forgiven defects of the signal database; values outside their range"
    )


class DriverStats(Record):
    """One row of ``processed/drivers.csv``: the drive of one driver, summarised."""

    driver_id: str = Field(pattern=DRIVER_ID)
    group: str = Field(pattern=GROUP)  # no description: croissant.json of processed/ stays as it was
    samples: int = Field(ge=0, description="resampled telemetry rows")
    samples_used: int = Field(ge=0, description="rows with a speed value that the means count")
    duration_s: float = Field(ge=0)
    mean_speed_mps: float | None
    mean_throttle_pct: float | None
    mean_brake_pct: float | None
    stationary: Literal["include", "exclude"] = Field(description="driver_stats.stationary used")
    source: str = Field(description="the driver's CAN log, relative to the raw folder")


def p_column(channel: str, test: str) -> str:
    """The column of a driver's p under an outlier test. The generalised ESD's p is the Grubbs p of
    the step that removed the driver, not the p of the decision (which compares every step's
    statistic with its critical value, up to the last step that exceeds it), so its name says
    ``step``: ``speed_esd_step_p`` (``speed_esd_p`` until issue 23; no alias is kept)."""
    return f"{channel}_{test}_step_p" if test == "esd" else f"{channel}_{test}_p"


_P_DESCRIPTIONS = {
    "esd": "generalised ESD: the two-sided Grubbs p (Bonferroni bound) of the step that removed the driver, "
    "not the p of the outlier decision (formerly speed_esd_p / throttle_esd_p); none for a driver no step removed",
    "z": "z-score: two-sided normal p of the driver's z",
    "iqr": "IQR fences: no p-value (none)",
}


def _test_fields(channel: str) -> dict[str, Any]:
    fields = {}
    for test, what in (("esd", "generalised ESD"), ("z", "z-score"), ("iqr", "IQR fences")):
        step = " of the step that removed the driver" if test == "esd" else ""
        fields[f"{channel}_{test}_stat"] = (float | None, Field(description=f"{what}: the driver's statistic{step}"))
        fields[f"{channel}_{test}_crit"] = (float | None, Field(description=f"{what}: critical value{step}"))
        fields[p_column(channel, test)] = (float | None, Field(description=_P_DESCRIPTIONS[test]))
        fields[f"{channel}_{test}_outlier"] = (
            bool | None,
            Field(description=f"{what}: outlier at the configured level"),
        )
    return fields


MDSI_COLUMNS = {
    "dissociative": "mdsi_dissociative",
    "anxious": "mdsi_anxious",
    "risky": "mdsi_risky",
    "angry": "mdsi_angry",
    "high-velocity": "mdsi_high_velocity",
    "distress-reduction": "mdsi_distress_reduction",
    "patient": "mdsi_patient",
    "careful": "mdsi_careful",
    "reckless-careless": "mdsi_reckless_careless",
    "angry-hostile": "mdsi_angry_hostile",
    "patient-careful": "mdsi_patient_careful",
}


class DriverRow(Record):
    """One row of ``processed/drivers.csv``: the drive, its place in the cohort, the
    questionnaire, and the label. Columns of MDSI factors the key does not use are left out."""

    driver_id: str = Field(pattern=DRIVER_ID)
    group: str = Field(pattern=GROUP)  # no description: croissant.json of processed/ stays as it was
    samples: int | None = Field(ge=0, description="none: the driver has no CAN log")
    samples_used: int | None = Field(ge=0)
    duration_s: float | None = Field(ge=0)
    mean_speed_mps: float | None
    mean_throttle_pct: float | None
    mean_brake_pct: float | None
    speed_dev_pct: float | None = Field(description="deviation from the cohort mean, %")
    throttle_dev_pct: float | None = Field(description="deviation from the cohort mean, %")
    speed_z: float | None
    throttle_z: float | None
    outlier_test: Literal["esd", "z", "iqr"] = Field(description="style.speed_test: the test the label uses")
    mdsi_answered: int = Field(ge=0, description="items answered")
    mdsi_risky_score: float | None = Field(description="mean of the risky-style factors")
    mdsi_cautious_score: float | None = Field(description="mean of the cautious-style factors")
    mdsi_style: Literal["risky", "cautious", "none"] | None = Field(description="self-reported; none: neither")
    label: Literal["risky", "cautious", "unlabelled"]
    label_reason: str
    label_source: Literal["given", "computed"] = Field(
        description="given: the label column of the study's drivers.csv; computed: the label rule"
    )
    computed_label: Literal["risky", "cautious", "unlabelled"] | None = Field(
        description="what the label rule gives (equal to label when computed); none: no CAN data in the study"
    )
    stationary: Literal["include", "exclude"]
    source: str | None = Field(description="the driver's CAN log; none: no CAN log")


DriverRow = create_model(  # type: ignore[misc,call-overload]  # the outlier-test and MDSI columns, spelled out once (mypy: a class rebound to its extension)
    "DriverRow",
    __base__=DriverRow,
    **_test_fields("speed"),
    **_test_fields("throttle"),
    **{
        column: (float | None, Field(default=None, description=f"MDSI factor score: {factor}"))
        for factor, column in MDSI_COLUMNS.items()
    },
)


class Action(str, Enum):
    """The alignment framework's atomic actions."""

    stop = "stop"
    lane_changing_left = "lane_changing_left"
    lane_changing_right = "lane_changing_right"
    normal_behavior = "normal_behavior"
    maintain_speed = "maintain_speed"
    speed_up = "speed_up"
    speed_down = "speed_down"


class MemoryUnit(Record):
    """A decision process as the Driver Agent's memory holds it."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    situation: str = Field(alias="Situation", min_length=1)
    reasoning: str = Field(alias="Reasoning", min_length=1)
    action: Action = Field(alias="Action")


class StageRecord(Record):
    """One stage's entry in ``processed/manifest.json``."""

    fingerprint: str = Field(
        description="sha256 over inputs, upstream outputs, config, toolkit version and the bytes of the stage's code and packaged data"
    )
    config_sha256: str
    inputs: dict[str, str] = Field(description="raw input (relative to the raw folder) → sha256")
    upstream: dict[str, str] = Field(description="output of an earlier stage → sha256")
    outputs: dict[str, str] = Field(description="output (relative to processed/) → sha256")


class Manifest(Record):
    format: Literal[1] = 1
    tool_versions: dict[str, str]
    config_sha256: str
    stages: dict[str, StageRecord]
    finalize: str | None = Field(
        default=None,
        description="sha256 over the code of the build's last step (the dataset card, Croissant file and "
        "checksums, written after this file); with the rest of this file unchanged, its outputs are current",
    )


#: Records whose JSON Schema is published in ``schemas/``.
PUBLIC_RECORDS: dict[str, type[BaseModel]] = {
    "driver": Driver,
    "driver_stats": DriverStats,
    "driver_row": DriverRow,
    "ingest_report": IngestReport,
    "memory_unit": MemoryUnit,
    "manifest": Manifest,
    "provenance": Provenance,
}
