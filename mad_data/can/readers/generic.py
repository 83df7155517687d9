"""Any format python-can's ``LogReader`` reads (TRC, SQLite, python-can CSV, …), in chunks of
``Message`` objects turned into arrays. Slower than the dedicated readers, but complete."""

from __future__ import annotations

from pathlib import Path

from mad_data.can.frames import from_messages
from mad_data.can.readers.base import CHUNK_FRAMES
from mad_data.errors import InputError


def iter_chunks(path: Path, chunk_frames: int = CHUNK_FRAMES, **options):
    import can

    try:
        reader = can.LogReader(str(path), **options)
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
            if len(batch) == chunk_frames:
                yield from_messages(batch, count - len(batch))
                batch = []
        if batch:
            yield from_messages(batch, count - len(batch))
    finally:
        reader.stop()
