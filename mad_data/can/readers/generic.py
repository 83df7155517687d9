"""Any format python-can's ``LogReader`` reads (TRC, SQLite, python-can CSV, …), in chunks of
``Message`` objects turned into arrays. Slower than the dedicated readers, but complete."""

from __future__ import annotations

from pathlib import Path

from mad_data.can.frames import from_messages
from mad_data.can.readers.base import CHUNK_FRAMES, DEFAULT_LIMITS, Limits, open_binary
from mad_data.can.readers.text import read_blocks
from mad_data.core.errors import InputError

#: the reader's name in the ingest report
NAME = "python-can LogReader"


def _scan_gzip(path: Path, limits: Limits) -> None:
    """python-can inflates a ``.gz`` itself, unbounded: read it once through the bounded reader
    first, so a bomb, a truncated or corrupt stream or an endless line is refused by name."""
    with open_binary(path, limits) as handle:
        for _ in read_blocks(handle, 1 << 20, limits.max_line_bytes, path):
            pass


def _chunk(path: Path, batch: list, first: int):
    """A chunk of python-can messages; a field python-can passed through unconverted (a text
    timestamp in a SQLite log, say) is an InputError naming the frame."""
    try:
        return from_messages(batch, first)
    except (TypeError, ValueError, OverflowError) as exc:
        for number, message in enumerate(batch, first):
            for name in ("timestamp", "arbitration_id"):
                value = getattr(message, name, None)
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise InputError(
                        path, f"{name} {str(value)[:40]!r} is not a number", field=f"frame {number}"
                    ) from None
        raise InputError(
            path, f"cannot read frames {first}-{first + len(batch) - 1}: {type(exc).__name__}: {exc}"
        ) from None


def iter_chunks(path: Path, limits: Limits = DEFAULT_LIMITS, keep=None):
    import can  # python-can: only the formats without a reader of their own need it

    if path.suffix.lower() == ".gz":
        _scan_gzip(path, limits)
    try:
        reader = can.LogReader(str(path))
    except Exception as exc:
        raise InputError(path, f"python-can cannot open this log: {exc}") from None
    count = 0
    batch = []
    try:
        iterator = iter(reader)
        while True:
            try:
                message = next(iterator)
            except StopIteration:
                break
            except Exception as exc:
                raise InputError(path, f"cannot read past frame {count}: {type(exc).__name__}: {exc}") from None
            batch.append(message)
            count += 1
            if len(batch) == CHUNK_FRAMES:
                yield _chunk(path, batch, count - len(batch))
                batch = []
        if batch:
            yield _chunk(path, batch, count - len(batch))
    finally:
        reader.stop()
