"""``SHA256SUMS`` of a built folder: the sha256 of every file but itself, as ``sha256sum -c``
reads them."""

from __future__ import annotations

from pathlib import Path

from mad_data.core.catalog import Processed
from mad_data.core.files import sha256_file

SUMS = Processed.SHA256SUMS


def data_files(processed: Path) -> list[str]:
    """Every file of the folder, relative, sorted; hidden files and folders are left out."""
    out = []
    for path in processed.rglob("*"):
        rel = path.relative_to(processed)
        if path.is_file() and not any(part.startswith(".") for part in rel.parts):
            out.append(rel.as_posix())
    return sorted(out)


def write_checksums(processed: Path) -> str:
    """Write ``SHA256SUMS`` listing every file of ``processed`` (hidden ones and itself excepted);
    returns its name. Written last, so that it covers the card and the Croissant file too."""
    listed = [f for f in data_files(processed) if f != SUMS]
    (processed / SUMS).write_text("".join(f"{sha256_file(processed / f)}  {f}\n" for f in listed), encoding="utf-8")
    return SUMS
