"""The JSON Schema files in ``schemas/``, generated from :mod:`mad_data.models`."""

from __future__ import annotations

import json
from pathlib import Path

from mad_data.models import json_schemas


def schema_texts() -> dict[str, str]:
    return {f"{name}.schema.json": json.dumps(schema, indent=2, sort_keys=True, ensure_ascii=False) + "\n"
            for name, schema in sorted(json_schemas().items())}


def write_schemas(out: str | Path) -> list[Path]:
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in schema_texts().items():
        path = folder / name
        path.write_text(text, encoding="utf-8")
        written.append(path)
    return written
