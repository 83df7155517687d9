"""What every reader shares: opening (gzip or not) and the chunk size."""

from __future__ import annotations

import gzip
from pathlib import Path

#: frames per chunk for the binary readers; text readers cut blocks of bytes instead
CHUNK_FRAMES = 262_144


def open_binary(path: Path):
    if path.suffix.lower() == ".gz":
        try:  # ISA-L's gzip reader is about twice as fast as the standard library's
            from isal import igzip

            return igzip.open(path, "rb")
        except ImportError:  # pragma: no cover
            return gzip.open(path, "rb")
    return open(path, "rb")
