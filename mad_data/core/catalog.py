"""The catalog: every path of the folders the toolkit writes, and the columns of their tables.

``processed/`` (``mad-data build``), ``results/`` (``mad-data evaluate``) and ``report/``
(``mad-data report``, and ``processed/report/``) are laid out here and nowhere else: a stage asks
``processed(root).drivers_csv`` instead of spelling ``root / "drivers.csv"``, so a file is renamed
in one line and ``tests/test_catalog.py`` fails on a path literal anywhere else in the package.

Each folder is one class. Its UPPER-case class attributes and ``rel_*`` static methods are names
relative to the folder, as posix strings (what the manifest, ``SHA256SUMS`` and ``croissant.json``
list); an instance, made from the folder's root, gives the same entries as :class:`~pathlib.Path`
(lower-case attributes and methods). ``*_GLOB`` patterns match relative names with
:func:`matches` (``*`` crosses ``/``, as in the Croissant file sets that quote them).

This module is on the ground floor: it imports only :mod:`mad_data.core.records` (the column
names of the MDSI factors and of the outlier tests' p-values are spelled there, with their types).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from fnmatch import fnmatchcase
from pathlib import Path
from typing import ClassVar

#: written last into results/ and report/ (processed/ has its manifest instead): which command
#: wrote the folder and every file it holds, so a later run replaces only its own output
OUTPUT_MARKER = ".mad-data-output.json"


def matches(rel: str, pattern: str) -> bool:
    """Whether the relative name ``rel`` matches a ``*_GLOB`` of the catalog (case-sensitive)."""
    return fnmatchcase(rel, pattern)


def members(files: Iterable[str], pattern: str) -> list[str]:
    """The names of ``files`` that match ``pattern``, in their order."""
    return [rel for rel in files if fnmatchcase(rel, pattern)]


@dataclass(frozen=True)
class Report:
    """A report folder: ``mad-data report --out`` and ``processed/report/``."""

    INDEX_MD: ClassVar[str] = "index.md"
    INDEX_HTML: ClassVar[str] = "index.html"
    REPORT_JSON: ClassVar[str] = "report.json"
    TABLES_DIR: ClassVar[str] = "tables"
    FIGURES_DIR: ClassVar[str] = "figures"

    root: Path

    @staticmethod
    def rel_table(name: str) -> str:
        return f"{Report.TABLES_DIR}/{name}.tex"

    @staticmethod
    def rel_figure(name: str, suffix: str) -> str:
        """``suffix`` without its dot: ``png``, ``pdf``."""
        return f"{Report.FIGURES_DIR}/{name}.{suffix}"

    @property
    def index_md(self) -> Path:
        return self.root / self.INDEX_MD

    @property
    def index_html(self) -> Path:
        return self.root / self.INDEX_HTML

    @property
    def report_json(self) -> Path:
        return self.root / self.REPORT_JSON

    @property
    def tables_dir(self) -> Path:
        return self.root / self.TABLES_DIR

    @property
    def figures_dir(self) -> Path:
        return self.root / self.FIGURES_DIR

    def table(self, name: str) -> Path:
        return self.root / self.rel_table(name)

    def figure(self, name: str, suffix: str) -> Path:
        return self.root / self.rel_figure(name, suffix)


@dataclass(frozen=True)
class Processed:
    """The build's folder (``processed/``); its files are described in docs/outputs.md."""

    TELEMETRY_DIR: ClassVar[str] = "telemetry"
    INGEST_DIR: ClassVar[str] = "ingest"
    DRIVERS_CSV: ClassVar[str] = "drivers.csv"
    DRIVERS_PARQUET: ClassVar[str] = "drivers.parquet"
    COHORT_JSON: ClassVar[str] = "cohort.json"
    DEMONSTRATIONS_DIR: ClassVar[str] = "demonstrations"
    UNITS_PARQUET: ClassVar[str] = f"{DEMONSTRATIONS_DIR}/units.parquet"
    DEMONSTRATIONS_PARQUET: ClassVar[str] = "demonstrations.parquet"  # both styles as one table: the card's config
    PROMPTS_DIR: ClassVar[str] = "prompts"
    REPORT_DIR: ClassVar[str] = "report"
    CARD: ClassVar[str] = "README.md"
    CROISSANT: ClassVar[str] = "croissant.json"
    SHA256SUMS: ClassVar[str] = "SHA256SUMS"
    MANIFEST: ClassVar[str] = "manifest.json"

    #: the styles with demonstrations (and review files), and those with prompt files (both kinds)
    STYLES: ClassVar[tuple[str, ...]] = ("cautious", "risky")
    PROMPT_STYLES: ClassVar[tuple[str, ...]] = ("cautious", "risky", "not-aligned")
    PROMPT_KINDS: ClassVar[tuple[str, ...]] = ("demonstration", "feedback")  # the driver's, the coach's

    TELEMETRY_GLOB: ClassVar[str] = f"{TELEMETRY_DIR}/driver=*/part-0.parquet"
    INGEST_GLOB: ClassVar[str] = f"{INGEST_DIR}/*.json"
    DEMONSTRATIONS_GLOB: ClassVar[str] = f"{DEMONSTRATIONS_DIR}/*.jsonl"
    REVIEW_GLOB: ClassVar[str] = f"{DEMONSTRATIONS_DIR}/review_*.csv"
    PROMPTS_GLOB: ClassVar[str] = f"{PROMPTS_DIR}/*.txt"

    root: Path

    @staticmethod
    def rel_telemetry(driver_id: str) -> str:
        """One driver's part of the hive-partitioned telemetry dataset."""
        return f"{Processed.TELEMETRY_DIR}/driver={driver_id}/part-0.parquet"

    @staticmethod
    def rel_ingest_report(driver_id: str) -> str:
        return f"{Processed.INGEST_DIR}/{driver_id}.json"

    @staticmethod
    def rel_demonstrations(style: str) -> str:
        """The chosen units of one style, in prompt order (``cautious``, ``risky``)."""
        return f"{Processed.DEMONSTRATIONS_DIR}/{style}.jsonl"

    @staticmethod
    def rel_review(style: str) -> str:
        return f"{Processed.DEMONSTRATIONS_DIR}/review_{style}.csv"

    @staticmethod
    def rel_prompt(style: str, kind: str) -> str:
        """A framework prompt file: ``kind`` ``demonstration`` (driver) or ``feedback`` (coach)."""
        return f"{Processed.PROMPTS_DIR}/{kind}_{style}.txt"

    @property
    def telemetry_dir(self) -> Path:
        return self.root / self.TELEMETRY_DIR

    @property
    def ingest_dir(self) -> Path:
        return self.root / self.INGEST_DIR

    @property
    def drivers_csv(self) -> Path:
        return self.root / self.DRIVERS_CSV

    @property
    def drivers_parquet(self) -> Path:
        return self.root / self.DRIVERS_PARQUET

    @property
    def cohort_json(self) -> Path:
        return self.root / self.COHORT_JSON

    @property
    def demonstrations_dir(self) -> Path:
        return self.root / self.DEMONSTRATIONS_DIR

    @property
    def units_parquet(self) -> Path:
        return self.root / self.UNITS_PARQUET

    @property
    def demonstrations_parquet(self) -> Path:
        return self.root / self.DEMONSTRATIONS_PARQUET

    @property
    def prompts_dir(self) -> Path:
        return self.root / self.PROMPTS_DIR

    @property
    def report_dir(self) -> Path:
        return self.root / self.REPORT_DIR

    @property
    def report(self) -> Report:
        return Report(self.report_dir)

    @property
    def card(self) -> Path:
        return self.root / self.CARD

    @property
    def croissant(self) -> Path:
        return self.root / self.CROISSANT

    @property
    def sha256sums(self) -> Path:
        return self.root / self.SHA256SUMS

    @property
    def manifest(self) -> Path:
        return self.root / self.MANIFEST

    def telemetry(self, driver_id: str) -> Path:
        return self.root / self.rel_telemetry(driver_id)

    def ingest_report(self, driver_id: str) -> Path:
        return self.root / self.rel_ingest_report(driver_id)

    def demonstrations(self, style: str) -> Path:
        return self.root / self.rel_demonstrations(style)

    def review(self, style: str) -> Path:
        return self.root / self.rel_review(style)

    def prompt(self, style: str, kind: str) -> Path:
        return self.root / self.rel_prompt(style, kind)


@dataclass(frozen=True)
class Results:
    """The evaluation's folder (``results/``); its files are described in docs/evaluate.md."""

    METRICS_JSON: ClassVar[str] = "metrics.json"
    RUNS_CSV: ClassVar[str] = "runs.csv"
    CONDITIONS_CSV: ClassVar[str] = "conditions.csv"
    PER_MINUTE_CSV: ClassVar[str] = "per_minute.csv"
    CONDITION_MINUTES_CSV: ClassVar[str] = "condition_minutes.csv"
    COLLISIONS_CSV: ClassVar[str] = "collisions.csv"
    GPT_ANSWERS_CSV: ClassVar[str] = "gpt_answers.csv"
    COMPARISONS_DIR: ClassVar[str] = "comparisons"
    STEPS_DIR: ClassVar[str] = "steps"  # the per-step dataset, hive-partitioned by condition and run
    FIGURES_DIR: ClassVar[str] = "figures"

    root: Path

    @staticmethod
    def rel_comparison(name: str) -> str:
        """One table of the comparisons (``kruskal_wallis``, ``pairwise``, ``contrasts``, ...)."""
        return f"{Results.COMPARISONS_DIR}/{name}.csv"

    @staticmethod
    def rel_step_part(condition: str, run: str) -> str:
        """One run's part of the per-step dataset; ``condition`` and ``run`` already URI-encoded
        as pyarrow's hive partitioning reads them."""
        return f"{Results.STEPS_DIR}/condition={condition}/run={run}/part-0.parquet"

    @property
    def metrics_json(self) -> Path:
        return self.root / self.METRICS_JSON

    @property
    def runs_csv(self) -> Path:
        return self.root / self.RUNS_CSV

    @property
    def conditions_csv(self) -> Path:
        return self.root / self.CONDITIONS_CSV

    @property
    def per_minute_csv(self) -> Path:
        return self.root / self.PER_MINUTE_CSV

    @property
    def condition_minutes_csv(self) -> Path:
        return self.root / self.CONDITION_MINUTES_CSV

    @property
    def collisions_csv(self) -> Path:
        return self.root / self.COLLISIONS_CSV

    @property
    def gpt_answers_csv(self) -> Path:
        return self.root / self.GPT_ANSWERS_CSV

    @property
    def comparisons_dir(self) -> Path:
        return self.root / self.COMPARISONS_DIR

    @property
    def steps_dir(self) -> Path:
        return self.root / self.STEPS_DIR

    @property
    def figures_dir(self) -> Path:
        return self.root / self.FIGURES_DIR

    def comparison(self, name: str) -> Path:
        return self.root / self.rel_comparison(name)


def processed(root: str | Path) -> Processed:
    return Processed(Path(root))


def results(root: str | Path) -> Results:
    return Results(Path(root))


def report(root: str | Path) -> Report:
    return Report(Path(root))


# -- the columns of the tables ------------------------------------------------------------------------

#: the channels of the driver table's cohort columns and outlier tests, and the tests
DRIVER_CHANNELS = ("speed", "throttle")
OUTLIER_TESTS = ("esd", "z", "iqr")


def driver_columns(key_factors: Iterable[str]) -> list[str]:
    """Column order of ``drivers.csv`` / ``drivers.parquet``: the drive, the cohort, the
    questionnaire, the label (the types and descriptions: :class:`~mad_data.core.records.DriverRow`).
    ``key_factors``: the MDSI key's factors, in its order (the other factors have no column)."""
    # the records (pydantic) where a column is named, not with the catalog: checking an output
    # path (mad_data.engine.guard) for a single log's ingest needs neither
    from mad_data.core.records import MDSI_COLUMNS, p_column

    tests = [
        p_column(channel, test) if part == "p" else f"{channel}_{test}_{part}"
        for channel in DRIVER_CHANNELS
        for test in OUTLIER_TESTS
        for part in ("stat", "crit", "p", "outlier")
    ]
    return [
        "driver_id",
        "group",
        "samples",
        "samples_used",
        "duration_s",
        "mean_speed_mps",
        "mean_throttle_pct",
        "mean_brake_pct",
        "speed_dev_pct",
        "throttle_dev_pct",
        "speed_z",
        "throttle_z",
        *tests,
        *[MDSI_COLUMNS[f] for f in key_factors],
        "mdsi_answered",
        "mdsi_risky_score",
        "mdsi_cautious_score",
        "mdsi_style",
        "label",
        "label_reason",
        "label_source",
        "computed_label",
        "outlier_test",
        "stationary",
        "source",
    ]


#: the columns every driver table has whatever the study (the report reads no table without them)
DRIVER_REQUIRED = (
    "driver_id",
    "mean_speed_mps",
    "mean_throttle_pct",
    "speed_dev_pct",
    "throttle_dev_pct",
    "label",
    "label_reason",
)
