"""Are two output folders the same build? Text and JSON byte for byte, Parquet by content,
figures by presence (their numbers are in report.json), checksums and Croissant metadata on the
files whose bytes do not depend on library versions.

Parquet bytes carry the writer's version, and the manifest records tool versions and (through
the Parquet hashes) fingerprints that follow from them; so the manifest is compared on what does
not depend on the machine: stage names, raw input hashes, config hashes, and the hashes of every
output that is not Parquet.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mad_data.core.catalog import Processed
from mad_data.engine.runner import MANIFEST


def _files(root: Path) -> set[str]:
    return {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()}


def _manifest_essentials(path: Path) -> dict[str, Any]:
    data = json.loads(path.read_text(encoding="utf-8"))
    return {
        "config_sha256": data["config_sha256"],
        "stages": {
            name: {
                "config_sha256": stage["config_sha256"],
                "inputs": stage["inputs"],
                "outputs": {k: v for k, v in stage["outputs"].items() if not k.endswith(".parquet")},
                "parquet": sorted(k for k in stage["outputs"] if k.endswith(".parquet")),
            }
            for name, stage in data["stages"].items()
        },
    }


#: files whose bytes depend on library versions (Parquet writer, matplotlib), not on the inputs
_VERSIONED = (".parquet", ".png", ".pdf")


def _versioned(name: str) -> bool:
    return name.endswith(_VERSIONED) or name in (MANIFEST, Processed.CROISSANT, Processed.SHA256SUMS)


def _checksums(path: Path) -> dict[str, str]:
    """SHA256SUMS without the lines of version-dependent files."""
    lines = [line.split(None, 1) for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
    return {name.strip(): digest for digest, name in lines if not _versioned(name.strip())}


def _croissant(path: Path) -> dict[str, Any]:
    """croissant.json without the sha256 of version-dependent files."""
    data: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    for item in data.get("distribution", []):
        if _versioned(str(item.get("contentUrl", ""))):
            item.pop("sha256", None)
    return data


def _same_table(x: Path, y: Path) -> bool:
    """Same schema and values; Arrow compares nested columns (lists of structs), which pandas'
    ``equals`` cannot once they hold arrays; the file metadata (writer versions) is not compared."""
    import pyarrow.parquet as pq

    left, right = pq.read_table(x), pq.read_table(y)
    return bool(left.schema.equals(right.schema, check_metadata=False) and left.equals(right))


def diff_outputs(a: str | Path, b: str | Path) -> list[str]:
    """Human-readable differences between output folders ``a`` and ``b`` (empty: the same)."""
    a, b = Path(a), Path(b)
    left, right = _files(a), _files(b)
    problems = [f"only in {a}: {name}" for name in sorted(left - right)]
    problems += [f"only in {b}: {name}" for name in sorted(right - left)]
    for name in sorted(left & right):
        if name == MANIFEST:
            if _manifest_essentials(a / name) != _manifest_essentials(b / name):
                problems.append(f"{name}: stages, inputs, config or text outputs differ")
        elif name.endswith(".parquet"):
            if not _same_table(a / name, b / name):
                problems.append(f"{name}: table content differs")
        elif name.endswith((".png", ".pdf")):
            continue  # drawn by matplotlib: same figure, bytes of its version; report.json holds the numbers
        elif name.endswith(Processed.SHA256SUMS):
            if _checksums(a / name) != _checksums(b / name):
                problems.append(f"{name}: checksums of the version-independent files differ")
        elif name.endswith(Processed.CROISSANT):
            if _croissant(a / name) != _croissant(b / name):
                problems.append(f"{name}: metadata differs")
        elif (a / name).read_bytes() != (b / name).read_bytes():
            problems.append(f"{name}: bytes differ")
    return problems
