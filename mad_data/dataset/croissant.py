"""The Croissant 1.1 description (``croissant.json``) of a built ``processed/`` folder: every data
file with its sha256, and the record sets (drivers, telemetry, demonstrations) with their fields."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from mad_data import __version__
from mad_data.core.catalog import Processed, members
from mad_data.core.errors import InputError
from mad_data.core.files import sha256_file
from mad_data.core.options.dataset import DatasetSection
from mad_data.core.records import DriverRow

CROISSANT = Processed.CROISSANT
CROISSANT_VERSION = "http://mlcommons.org/croissant/1.1"
LICENSE_URLS = {
    "cc-by-4.0": "https://creativecommons.org/licenses/by/4.0/",
    "cc-by-sa-4.0": "https://creativecommons.org/licenses/by-sa/4.0/",
    "cc-by-nc-4.0": "https://creativecommons.org/licenses/by-nc/4.0/",
    "cc0-1.0": "https://creativecommons.org/publicdomain/zero/1.0/",
    "mit": "https://opensource.org/licenses/MIT",
    "odc-by": "https://opendatacommons.org/licenses/by/1-0/",
}
ENCODINGS = {
    ".csv": "text/csv",
    ".parquet": "application/x-parquet",
    ".json": "application/json",
    ".jsonl": "application/jsonlines",
    ".txt": "text/plain",
    ".md": "text/markdown",
    ".tex": "application/x-tex",
    ".png": "image/png",
    ".pdf": "application/pdf",
    ".html": "text/html",
}


def _data_type(arrow_type) -> str:
    if pa.types.is_boolean(arrow_type):
        return "sc:Boolean"
    if pa.types.is_integer(arrow_type):
        return "sc:Integer"
    if pa.types.is_floating(arrow_type):
        return "sc:Float"
    return "sc:Text"


def _descriptions() -> dict[str, str]:
    return {name: f.description for name, f in DriverRow.model_fields.items() if f.description}


TELEMETRY_FIELDS = {
    "driver_id": ("sc:Text", "the driver (also the partition folder driver=<id>)"),
    "t_s": ("sc:Float", "time since the log's first frame, on the resampling grid (s)"),
    "speed_mps": ("sc:Float", "vehicle speed (m/s)"),
    "throttle_pct": ("sc:Float", "accelerator pedal (%, 0–100)"),
    "brake_pct": ("sc:Float", "brake pedal (%, 0–100)"),
    "steering_deg": ("sc:Float", "steering wheel angle (deg)"),
}
DEMONSTRATION_FIELDS = {
    "Situation": ("sc:Text", "the circumstances before the driver acts"),
    "Reasoning": ("sc:Text", "the decision process, in the driver's words"),
    "Action": ("sc:Text", "one of the framework's atomic actions"),
    "style": ("sc:Text", "cautious or risky"),
    "rank": ("sc:Integer", "order in the prompt"),
    "driver_id": ("sc:Text", "the interviewed driver"),
    "condition": ("sc:Text", "the driving condition the unit is about"),
}


def _field(record: str, name: str, data_type: str, description: str | None, source: dict) -> dict:
    out = {"@type": "cr:Field", "@id": f"{record}/{name}", "name": name, "dataType": data_type, "source": source}
    if description:
        out["description"] = description
    return out


class _Distribution:
    """The ``distribution`` of the document: file objects and file sets, and which files they cover."""

    def __init__(self, processed: Path) -> None:
        self.processed = processed
        self.items: list[dict[str, Any]] = []
        self.described: set[str] = set()

    def file_object(self, rel: str, description: str) -> None:
        self.items.append(
            {
                "@type": "cr:FileObject",
                "@id": rel,
                "name": rel,
                "description": description,
                "contentUrl": rel,
                "encodingFormat": ENCODINGS.get(Path(rel).suffix, "application/octet-stream"),
                "sha256": sha256_file(self.processed / rel),
            }
        )
        self.described.add(rel)

    def file_set(self, identifier: str, pattern: str, encoding: str, description: str, members: list[str]) -> None:
        self.items.append(
            {
                "@type": "cr:FileSet",
                "@id": identifier,
                "name": identifier,
                "description": description,
                "encodingFormat": encoding,
                "includes": pattern,
            }
        )
        self.described.update(members)


def _drivers(processed: Path, files: list[str], distribution: _Distribution) -> list[dict]:
    table = Processed.DRIVERS_PARQUET if Processed.DRIVERS_PARQUET in files else None
    if Processed.DRIVERS_CSV in files:
        distribution.file_object(
            Processed.DRIVERS_CSV, "one row per driver: means, deviations, outlier tests, MDSI scores, label, reason"
        )
    if not table:
        return []
    distribution.file_object(table, f"the driver table in Parquet (same rows and columns as {Processed.DRIVERS_CSV})")
    schema = pq.read_schema(processed / table)
    descriptions = _descriptions()
    fields = [
        _field(
            "drivers",
            f.name,
            _data_type(f.type),
            descriptions.get(f.name),
            {"fileObject": {"@id": table}, "extract": {"column": f.name}},
        )
        for f in schema
        if not f.name.startswith("__")
    ]
    return [
        {
            "@type": "cr:RecordSet",
            "@id": "drivers",
            "name": "drivers",
            "description": "the drivers of the study, their driving and questionnaire statistics and the style label",
            "key": {"@id": "drivers/driver_id"},
            "field": fields,
        }
    ]


def _telemetry(processed: Path, files: list[str], distribution: _Distribution) -> list[dict]:
    telemetry = members(files, Processed.TELEMETRY_GLOB)
    if not telemetry:
        return []
    distribution.file_set(
        "telemetry-files",
        Processed.TELEMETRY_GLOB,
        "application/x-parquet",
        "tidy telemetry per driver, hive-partitioned by driver",
        telemetry,
    )
    schema = pq.read_schema(processed / telemetry[0])
    fields = []
    fields += [
        _field(
            "telemetry",
            f.name,
            TELEMETRY_FIELDS.get(f.name, (_data_type(f.type), None))[0],
            TELEMETRY_FIELDS.get(f.name, (None, None))[1],
            {"fileSet": {"@id": "telemetry-files"}, "extract": {"column": f.name}},
        )
        for f in schema
        if not f.name.startswith("__")
    ]
    return [
        {
            "@type": "cr:RecordSet",
            "@id": "telemetry",
            "name": "telemetry",
            "description": "the drives as time series on the resampling grid",
            "field": fields,
        }
    ]


def _demonstrations(processed: Path, files: list[str], distribution: _Distribution) -> list[dict]:
    demos = members(files, Processed.DEMONSTRATIONS_GLOB)
    if not demos:
        return []
    distribution.file_set(
        "demonstration-files",
        Processed.DEMONSTRATIONS_GLOB,
        "application/jsonlines",
        "the chosen demonstrations, one memory unit per line, in prompt order",
        demos,
    )
    present = _demonstration_keys(processed, demos)
    fields = [
        _field(
            "demonstrations", name, kind, text, {"fileSet": {"@id": "demonstration-files"}, "extract": {"column": name}}
        )
        for name, (kind, text) in DEMONSTRATION_FIELDS.items()
        if name in present
    ]
    return [
        {
            "@type": "cr:RecordSet",
            "@id": "demonstrations",
            "name": "demonstrations",
            "description": "memory units {Situation, Reasoning, Action} with their style and provenance",
            "field": fields,
        }
    ]


def croissant(
    processed: Path, files: list[str], options: DatasetSection, counts: dict[str, int], own_files: tuple[str, ...] = ()
) -> dict:
    """The Croissant 1.1 JSON-LD of the folder; ``own_files`` (the card, this file, the checksums)
    are not described."""
    distribution = _Distribution(processed)
    record_sets = _drivers(processed, files, distribution)
    for rel, text in (
        (Processed.COHORT_JSON, "cohort figures behind the driver table: means, sd, every outlier test"),
        (Processed.MANIFEST, "the build: sha256 of every input, option and output; tool versions"),
    ):
        if rel in files:
            distribution.file_object(rel, text)
    record_sets += _telemetry(processed, files, distribution)
    ingest = members(files, Processed.INGEST_GLOB)
    if ingest:
        distribution.file_set(
            "ingest-reports",
            Processed.INGEST_GLOB,
            "application/json",
            "per CAN log: frames read and decoded, unknown ids, gaps, bad frames",
            ingest,
        )
    record_sets += _demonstrations(processed, files, distribution)
    if Processed.UNITS_PARQUET in files:
        distribution.file_object(
            Processed.UNITS_PARQUET,
            "every decision unit read from the interviews, structured and scored, with why it was or was not chosen",
        )
    reviews = members(files, Processed.REVIEW_GLOB)
    if reviews:
        distribution.file_set(
            "review-files",
            Processed.REVIEW_GLOB,
            "text/csv",
            "per style, its drivers' units as ranked, with flags and the curation lines that would pin, rewrite or "
            "exclude each",
            reviews,
        )
    prompts = members(files, Processed.PROMPTS_GLOB)
    if prompts:
        distribution.file_set(
            "prompt-files",
            Processed.PROMPTS_GLOB,
            "text/plain",
            "driver and coach prompt files with the demonstrations",
            prompts,
        )
    for rel in files:
        if rel not in distribution.described and rel not in own_files:
            distribution.file_object(rel, "a file of the build")
    return _document(options, counts, distribution.items, record_sets)


def _document(
    options: DatasetSection, counts: dict[str, int], distribution: list[dict], record_sets: list[dict]
) -> dict:
    license_url = options.license_url or (
        LICENSE_URLS.get(options.license.lower(), options.license) if options.license else None
    )
    document = {
        "@context": _context(),
        "@type": "sc:Dataset",
        "conformsTo": CROISSANT_VERSION,
        "name": options.name or "dataset (name not stated)",
        "description": _summary(options, counts),
        "version": __version__,
        "keywords": options.tags,
        "isLiveDataset": False,
        "distribution": distribution,
        "recordSet": record_sets,
    }
    if license_url:  # no licence stated: none claimed
        document["license"] = license_url
    if options.language:
        document["inLanguage"] = options.language
    if options.url:
        document["url"] = options.url
    if options.citation:
        document["citeAs"] = options.citation
    return document


def _demonstration_keys(processed: Path, files: list[str]) -> set[str]:
    """Keys that every demonstration record has (a field must exist in all of them)."""
    common: set[str] | None = None
    for rel in files:
        for number, line in enumerate((processed / rel).read_text(encoding="utf-8").splitlines(), 1):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
            except json.JSONDecodeError as exc:
                raise InputError(processed / rel, f"not a JSON object: {exc.msg}", line=number) from None
            keys = set(record) if isinstance(record, dict) else set()
            common = keys if common is None else common & keys
    return common or set()


def _context() -> dict:
    """The Croissant 1.1 JSON-LD context."""
    return {
        "@language": "en",
        "@vocab": "https://schema.org/",
        "arrayShape": "cr:arrayShape",
        "citeAs": "cr:citeAs",
        "column": "cr:column",
        "conformsTo": "dct:conformsTo",
        "containedIn": "cr:containedIn",
        "cr": "http://mlcommons.org/croissant/",
        "rai": "http://mlcommons.org/croissant/RAI/",
        "data": {"@id": "cr:data", "@type": "@json"},
        "dataType": {"@id": "cr:dataType", "@type": "@vocab"},
        "dct": "http://purl.org/dc/terms/",
        "description": {"@container": "@language"},
        "equivalentProperty": "cr:equivalentProperty",
        "examples": {"@id": "cr:examples", "@type": "@json"},
        "extract": "cr:extract",
        "field": "cr:field",
        "fileProperty": "cr:fileProperty",
        "fileObject": "cr:fileObject",
        "fileSet": "cr:fileSet",
        "format": "cr:format",
        "includes": "cr:includes",
        "isArray": "cr:isArray",
        "isLiveDataset": "cr:isLiveDataset",
        "jsonPath": "cr:jsonPath",
        "key": "cr:key",
        "md5": "cr:md5",
        "name": {"@container": "@language"},
        "parentField": "cr:parentField",
        "path": "cr:path",
        "recordSet": "cr:recordSet",
        "references": "cr:references",
        "regex": "cr:regex",
        "repeated": "cr:repeated",
        "replace": "cr:replace",
        "samplingRate": "cr:samplingRate",
        "sc": "https://schema.org/",
        "separator": "cr:separator",
        "source": "cr:source",
        "subField": "cr:subField",
        "transform": "cr:transform",
    }


def _summary(options: DatasetSection, counts: dict[str, int]) -> str:
    text = (
        f"Naturalistic driving data turned into driving-style labels and demonstrations for LLM driver agents: "
        f"{counts['drivers']} drivers, {counts['telemetry_rows']} telemetry rows, "
        f"{counts['demonstrations']} demonstrations. Built by mad-data {__version__}."
    )
    if options.synthetic:
        text = "SYNTHETIC SAMPLE: no real driver is in it. " + text
    return text


def write_croissant(
    processed: Path, files: list[str], options: DatasetSection, counts: dict[str, int], own_files: tuple[str, ...] = ()
) -> str:
    """Write ``croissant.json`` into ``processed``; returns its name."""
    document = croissant(processed, files, options, counts, own_files)
    (processed / CROISSANT).write_text(json.dumps(document, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
    return CROISSANT
