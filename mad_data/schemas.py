"""The JSON Schema files in ``schemas/``, generated from the public records: those of
:mod:`mad_data.core.records` and the ones defined beside the code that makes them (demonstrations,
interview units, the evaluator's records), and the config."""

from __future__ import annotations

import json
import os
import shutil
from functools import partial
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from mad_data.core.errors import InputError
from mad_data.core.records import PUBLIC_RECORDS
from mad_data.demos.records import CurationEntry, Demonstration
from mad_data.evaluate.models import PUBLIC_RECORDS as EVALUATE_RECORDS
from mad_data.interviews.model import InterviewUnit
from mad_data.study_plan.config import Config


def json_schemas() -> dict[str, dict[str, Any]]:
    """The JSON Schema of every public record, keyed by file stem."""
    records: dict[str, type[BaseModel]] = {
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


def _earlier_schema(path: Path, text: str) -> bool:
    """Whether ``path`` is an earlier version of the schema ``text`` (the same title): the one
    kind of existing file ``schemas`` replaces without ``--force``."""
    try:
        if path.stat().st_size > 16 << 20:
            return False
        found = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(found, dict) and found.get("title") == json.loads(text)["title"]


def write_schemas(out: str | Path, force: bool = False) -> list[Path]:
    """Write every schema file into ``out`` (made if its parent exists). A same-named file that is
    not an earlier version of that schema is refused unless ``force``; every file is written to a
    temporary name first and all are renamed at the end, so a failure (a full disk, Ctrl-C) leaves
    the folder as it was, and no folder when this call made it."""
    from mad_data.engine.commit import resolve_out
    from mad_data.engine.guard import check_not_inside_output, check_out_file

    folder = Path(out)
    target = resolve_out(folder)
    if not target.parent.is_dir():
        raise InputError(folder, f"its folder {folder.parent} does not exist; create it first or choose another --out")
    if target.exists() and not target.is_dir():
        raise InputError(folder, "exists and is a file, not a folder; choose another --out")
    check_not_inside_output(folder, target, "schemas")
    texts = schema_texts()
    for name, text in texts.items() if target.is_dir() else ():
        check_out_file(folder / name, {}, force, "schema", replaceable=partial(_earlier_schema, text=text))
    created = not target.exists()
    temporaries: list[Path] = []
    try:
        target.mkdir(exist_ok=True)
        for name, text in texts.items():
            temporary = target / f".{name}.tmp-{os.getpid()}"
            temporaries.append(temporary)
            temporary.write_text(text, encoding="utf-8")
        for name, temporary in zip(texts, temporaries, strict=True):
            os.replace(temporary, target / name)
    except BaseException:
        for temporary in temporaries:
            temporary.unlink(missing_ok=True)
        if created:
            shutil.rmtree(target, ignore_errors=True)
        raise
    return [folder / name for name in texts]
