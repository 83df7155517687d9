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


def checksums_text(processed: Path) -> str:
    """What ``SHA256SUMS`` says of the folder's files now: ``<sha256>  <path>`` for each, sorted."""
    return "".join(f"{sha256_file(processed / f)}  {f}\n" for f in data_files(processed) if f != SUMS)


def write_checksums(processed: Path) -> str:
    """Write ``SHA256SUMS`` listing every file of ``processed`` (hidden ones and itself excepted);
    returns its name. Written last, so that it covers the card and the Croissant file too."""
    (processed / SUMS).write_text(checksums_text(processed), encoding="utf-8")
    return SUMS


def checksums_hold(processed: Path) -> bool:
    """Whether ``SHA256SUMS`` lists exactly the folder's files (no more, no fewer) with their
    sha256 now: the files it lists, the card among them, are as they were when it was written."""
    path = processed / SUMS
    try:
        return path.is_file() and path.read_bytes() == checksums_text(processed).encode()
    except OSError:  # a file that vanished or cannot be read while hashing
        return False
