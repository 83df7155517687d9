"""What every reader shares: the :class:`Reader` protocol (one signature for every format),
opening (gzip or not, bounded), the chunk size and the limits that keep a small hostile file from
costing gigabytes."""

from __future__ import annotations

import gzip
import io
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from mad_data.core.errors import InputError

if TYPE_CHECKING:  # numpy and the frame record only for the annotations: base stays light
    import numpy as np

    from mad_data.can.frames import FrameChunk

#: ``keep(ids, extended) -> mask``: the frames whose payloads a caller wants
Keep = Callable[["np.ndarray", "np.ndarray"], "np.ndarray"]

#: frames per chunk for the binary readers; text readers cut blocks of bytes instead
CHUNK_FRAMES = 262_144

#: a compressed log may always inflate to this much, however well it compresses
MIN_INFLATED_BYTES = 64 << 20


@dataclass(frozen=True)
class Limits:
    """Bounds on what one log may cost (``can.max_line_bytes``, ``can.max_inflated_bytes``,
    ``can.max_inflate_ratio``; the defaults are :class:`mad_data.core.options.can.CanSection`'s)."""

    max_line_bytes: int = 64 << 10
    max_inflated_bytes: int = 16 << 30
    max_inflate_ratio: float = 100.0

    @classmethod
    def of(cls, can) -> Limits:
        return cls(can.max_line_bytes, can.max_inflated_bytes, can.max_inflate_ratio)

    def inflated_cap(self, compressed_bytes: int) -> int:
        """The most a file of ``compressed_bytes`` may inflate to."""
        return int(min(self.max_inflated_bytes, max(MIN_INFLATED_BYTES, self.max_inflate_ratio * compressed_bytes)))

    def describe_cap(self, compressed_bytes: int) -> str:
        cap = self.inflated_cap(compressed_bytes)
        if cap == self.max_inflated_bytes:
            return f"can.max_inflated_bytes = {self.max_inflated_bytes}"
        if cap == MIN_INFLATED_BYTES:
            return f"{MIN_INFLATED_BYTES} bytes (the least any compressed log may inflate to)"
        return (
            f"{cap} bytes = can.max_inflate_ratio ({self.max_inflate_ratio:g}) x the {compressed_bytes} "
            "compressed bytes"
        )


DEFAULT_LIMITS = Limits()

_GZIP_ERRORS: tuple[type[BaseException], ...] = (EOFError, OSError, zlib.error)
try:
    from isal import isal_zlib as _isal_zlib

    _GZIP_ERRORS += (_isal_zlib.error,)
except ImportError:  # pragma: no cover
    pass


class BoundedGzip(io.RawIOBase):
    """A gzip file read with its inflated size capped; a truncated, corrupt or non-gzip stream
    (and a stream past the cap) is an :class:`InputError` naming the file."""

    def __init__(self, path: Path, limits: Limits = DEFAULT_LIMITS):
        self.path = Path(path)
        compressed = self.path.stat().st_size
        self.cap = limits.inflated_cap(compressed)
        self.cap_text = limits.describe_cap(compressed)
        try:  # ISA-L's gzip reader is about twice as fast as the standard library's
            from isal import igzip

            self._inner = igzip.open(self.path, "rb")  # noqa: SIM115 (closed by close())
        except ImportError:  # pragma: no cover
            self._inner = gzip.open(self.path, "rb")  # noqa: SIM115 (closed by close())
        self.inflated = 0
        self.max_line = limits.max_line_bytes

    def readable(self) -> bool:
        return True

    def _guard(self, call, *args):
        try:
            data = call(*args)
        except InputError:
            raise
        except EOFError:
            raise InputError(
                self.path,
                f"truncated gzip: the compressed stream ends after {self.inflated} inflated "
                "bytes, before its end marker",
            ) from None
        except _GZIP_ERRORS as exc:
            raise InputError(
                self.path, f"not a valid gzip file ({type(exc).__name__}: {exc}) after {self.inflated} inflated bytes"
            ) from None
        self.inflated += len(data)
        if self.inflated > self.cap:
            raise InputError(
                self.path,
                f"inflates to more than {self.cap_text}; a decompression bomb? "
                "(raise the limit in the [can] section if the log is real)",
            )
        return data

    def read(self, size: int = -1) -> bytes:
        if size is None or size < 0:
            chunks = []
            while True:
                data = self.read(1 << 20)
                if not data:
                    return b"".join(chunks)
                chunks.append(data)
        return self._guard(self._inner.read, size)

    def readinto(self, buffer) -> int:
        data = self.read(len(buffer))
        buffer[: len(data)] = data
        return len(data)

    def readline(self, size: int = -1) -> bytes:
        return self._guard(self._inner.readline, size if size is not None and size >= 0 else self.max_line + 1)

    def close(self) -> None:
        try:
            self._inner.close()
        finally:
            super().close()


def open_binary(path: Path, limits: Limits = DEFAULT_LIMITS):
    if path.suffix.lower() == ".gz":
        return BoundedGzip(path, limits)
    return open(path, "rb")


class ReadChunks(Protocol):
    """The one signature of a format's chunk reader, ``read(path, *, limits, keep)``: the path
    first, everything else by keyword, so no caller can pass ``limits`` where ``keep`` goes.

    ``limits`` bounds what the log may cost; ``keep(ids, extended) -> mask``, when given, lets a
    reader skip parsing and checking the payloads of frames nobody wants (the text readers do;
    the others read every frame and may ignore it). Chunks come in file order; error and remote
    frames are never in them; a malformed frame is in a chunk's ``bad``; a file that cannot be
    read at all is an :class:`InputError` naming it."""

    def __call__(
        self, path: Path, /, *, limits: Limits = ..., keep: Keep | None = None
    ) -> Iterator[FrameChunk]: ...  # pragma: no cover - a protocol


@runtime_checkable
class Reader(Protocol):
    """A log format as the dispatcher sees it (:data:`.formats.READERS` holds one per suffix):
    its name in reports (python-can's for the same suffix), how it is read, the reader's name in
    the ingest report, and for a text format the check of one line (``None`` otherwise)."""

    format: str
    read: ReadChunks
    line_problem: Callable[[str], str | None] | None

    def describe(self, path: Path) -> str: ...  # pragma: no cover - a protocol
