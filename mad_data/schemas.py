"""The JSON Schema files in ``schemas/``, generated from the public records: those of
:mod:`mad_data.core.records` and the ones defined beside the code that makes them (demonstrations,
interview units, the evaluator's records), and the config."""

from __future__ import annotations

import json
from pathlib import Path

from mad_data.core.config import Config
from mad_data.core.records import PUBLIC_RECORDS
from mad_data.demos.records import CurationEntry, Demonstration
from mad_data.evaluate.models import PUBLIC_RECORDS as EVALUATE_RECORDS
from mad_data.interviews.model import InterviewUnit


def json_schemas() -> dict[str, dict]:
    """The JSON Schema of every public record, keyed by file stem."""
    records = {
        **PUBLIC_RECORDS,
        **EVALUATE_RECORDS,
        "demonstration": Demonstration,
        "interview_unit": InterviewUnit,
        "curation_entry": CurationEntry,
    }
    schemas = {name: model.model_json_schema(by_alias=True) for name, model in records.items()}
    schemas["config"] = Config.model_json_schema()
    return schemas


def schema_texts() -> dict[str, str]:
    return {
        f"{name}.schema.json": json.dumps(schema, indent=2, sort_keys=True, ensure_ascii=False) + "\n"
        for name, schema in sorted(json_schemas().items())
    }


def write_schemas(out: str | Path) -> list[Path]:
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in schema_texts().items():
        path = folder / name
        path.write_text(text, encoding="utf-8")
        written.append(path)
    return written
