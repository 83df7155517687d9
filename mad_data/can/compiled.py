"""A signal database compiled once into the decoder's own model, kept on disk by its sha256.

cantools stays the parser: the first time a database file is seen, :func:`load_compiled` loads
it through :func:`mad_data.can.database.load_database` (its checks, its warnings) and keeps of
every message and signal only what the fast ingest path, ``mad-data inspect`` and the channel
mapping read — ids, lengths, bit positions, byte order, sign, float, scale, offset, range, unit,
multiplexing. That model is written as JSON to ``$XDG_CACHE_HOME/mad-data/dbc/<sha256>.json``
(``~/.cache`` without the variable), so a later run on the same file, in any process, reads it
instead of importing cantools (about 0.7 s: cantools imports python-can, which imports asammdf).

The entry is written atomically (a temporary file renamed into place), stamped with a format
number, mad-data's and cantools' versions and the file's sha256; an entry that does not match,
does not parse or does not hold what it should is ignored and rebuilt. While one process
compiles a file the others wait on a lock beside the entry, so the workers of a build that share
a database compile it once. A cache folder that cannot be written only costs the speed.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any

#: the entry's layout; bump it when a field is added or changes meaning
FORMAT = 1
#: databases compiled or read by this process, by (resolved path, sha256)
_MEMO: dict[tuple[str, str], tuple[CompiledDatabase, list[str]]] = {}
_MEMO_SIZE = 4

_SIGNAL_FIELDS = (
    "name",
    "start",
    "length",
    "byte_order",
    "is_signed",
    "is_float",
    "scale",
    "offset",
    "minimum",
    "maximum",
    "unit",
    "is_multiplexer",
    "multiplexer_ids",
    "multiplexer_signal",
)


class CompiledSignal:
    """The attributes of a cantools ``Signal`` the decoder's plans are compiled from."""

    __slots__ = _SIGNAL_FIELDS
    name: str
    start: int
    length: int
    byte_order: str
    is_signed: bool
    is_float: bool
    scale: float
    offset: float
    minimum: float | None
    maximum: float | None
    unit: str | None
    is_multiplexer: bool
    multiplexer_ids: list[int] | None
    multiplexer_signal: str | None

    def __init__(self, values: list) -> None:
        if len(values) != len(_SIGNAL_FIELDS):
            raise ValueError("a signal entry of the wrong length")
        for name, value in zip(_SIGNAL_FIELDS, values, strict=True):
            setattr(self, name, value)
        if self.multiplexer_ids is not None:
            self.multiplexer_ids = [int(v) for v in self.multiplexer_ids]

    def __repr__(self) -> str:
        return f"CompiledSignal({self.name!r}, start={self.start}, length={self.length})"


class CompiledMessage:
    """The attributes of a cantools ``Message`` the ingest path reads, and its signals."""

    __slots__ = ("name", "frame_id", "is_extended_frame", "length", "protocol", "signals", "_by_name")

    def __init__(self, entry: dict) -> None:
        self.name = str(entry["name"])
        self.frame_id = int(entry["frame_id"])
        self.is_extended_frame = bool(entry["extended"])
        self.length = int(entry["length"])
        self.protocol = entry["protocol"]
        self.signals = [CompiledSignal(list(values)) for values in entry["signals"]]
        self._by_name = {s.name: s for s in self.signals}  # as cantools: a later namesake wins

    def get_signal_by_name(self, name: str) -> CompiledSignal:
        return self._by_name[name]

    def __repr__(self) -> str:
        return f"CompiledMessage({self.name!r}, 0x{self.frame_id:X}, {self.length} bytes)"


class CompiledDatabase:
    """What :mod:`mad_data.can.ingest` and :mod:`mad_data.can.tools` ask of a cantools
    ``Database``: its messages, found by name or by frame id as cantools finds them."""

    def __init__(self, entry: dict, path: Path) -> None:
        self.path = path
        self.messages = [CompiledMessage(m) for m in entry["messages"]]
        mask = int(entry["frame_id_mask"])
        self._mask = mask
        self._by_name = {m.name: m for m in self.messages}
        self._by_id = {}
        for message in self.messages:  # cantools' masked ids; a later message of an id wins
            self._by_id[(message.frame_id & mask) | (0x80000000 if message.is_extended_frame else 0)] = message

    def get_message_by_name(self, name: str) -> CompiledMessage:
        return self._by_name[name]

    def get_message_by_frame_id(self, frame_id: int, force_extended_id: bool = False) -> CompiledMessage:
        if force_extended_id or frame_id > 0x7FF:
            frame_id |= 0x80000000
        return self._by_id[frame_id & (0x80000000 | self._mask)]

    def cantools(self):
        """The cantools database of the same file (the python-can reference path decodes with it)."""
        from mad_data.can.database import load_database

        return load_database(self.path)[0]


def as_cantools(database):
    """``database`` as a cantools database (itself when it is one already)."""
    return database.cantools() if isinstance(database, CompiledDatabase) else database


def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/mad-data/dbc`` (``~/.cache/mad-data/dbc`` without the variable)."""
    base = os.environ.get("XDG_CACHE_HOME") or ""
    root = Path(base) if os.path.isabs(base) else Path.home() / ".cache"  # the spec: relative is ignored
    return root / "mad-data" / "dbc"


def load_compiled(path: str | Path) -> tuple[CompiledDatabase, list[str]]:
    """``(compiled database, warnings)`` of a DBC, KCD, SYM or ARXML file: the same messages,
    signals and warnings as :func:`mad_data.can.database.load_database`, from the cache when it
    holds this file's content, else parsed by cantools and cached."""
    from mad_data.can.database import read_database

    path = Path(path)
    data = read_database(path)  # the checks that come before any parse (size, message count)
    digest = hashlib.sha256(data).hexdigest()
    key = (str(path.resolve()), digest)
    if key not in _MEMO:
        entry = _cached(digest, path)
        if entry is None:
            with _lock(digest):
                entry = _cached(digest, path)  # another process may have compiled it meanwhile
                if entry is None:
                    entry = compile_entry(path, digest)
                    _store(entry)
        compiled = CompiledDatabase(entry, path)
        while len(_MEMO) >= _MEMO_SIZE:
            _MEMO.pop(next(iter(_MEMO)))
        _MEMO[key] = (compiled, _warnings_for(entry, path))
    compiled, warnings = _MEMO[key]
    return compiled, list(warnings)


def compile_entry(path: Path, digest: str) -> dict:
    """The cache entry of ``path`` (content ``digest``), parsed by cantools."""
    from mad_data.can.database import load_database

    database: Any
    database, warnings = load_database(path)
    messages: list[dict] = []
    for message in database.messages:
        signals = []
        for signal in message.signals:
            values = [getattr(signal, name) for name in _SIGNAL_FIELDS]
            values[3] = str(values[3])  # byte order
            values[12] = None if signal.multiplexer_ids is None else [int(v) for v in signal.multiplexer_ids]
            signals.append(values)
        messages.append(
            {
                "name": message.name,
                "frame_id": int(message.frame_id),
                "extended": bool(message.is_extended_frame),
                "length": int(message.length),
                "protocol": getattr(message, "protocol", None),
                "signals": signals,
            }
        )
    return {
        **_stamp(),
        "sha256": digest,
        "suffix": path.suffix.lower(),
        "path": str(path),
        "frame_id_mask": int(getattr(database, "_frame_id_mask", 0xFFFFFFFF)),
        "warnings": list(warnings),
        "messages": messages,
    }


def _stamp() -> dict:
    from mad_data import __version__

    return {"format": FORMAT, "mad_data": __version__, "cantools": _cantools_version()}


def _cantools_version() -> str | None:
    """``importlib.metadata.version("cantools")``, read from the one ``cantools-*.dist-info``
    beside the installed package when there is one: importing importlib.metadata (email, zipfile,
    csv, ...) cost ~0.03 s of a warm ingest that only checks this stamp."""
    import importlib.util

    spec = importlib.util.find_spec("cantools")  # finds, does not import
    if spec is not None and spec.submodule_search_locations:
        site = Path(next(iter(spec.submodule_search_locations))).parent
        found = list(site.glob("cantools-*.dist-info"))
        if len(found) == 1:
            with contextlib.suppress(OSError, UnicodeDecodeError), open(found[0] / "METADATA", encoding="utf-8") as f:
                for line in f:
                    if line.startswith("Version:"):
                        return line.split(":", 1)[1].strip()
                    if not line.strip():  # the end of the headers
                        break
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("cantools")
    except PackageNotFoundError:  # pragma: no cover - cantools is a dependency
        return None


def _entry_path(digest: str) -> Path:
    return cache_dir() / f"{digest}.json"


def _cached(digest: str, path: Path) -> dict | None:
    """The cache's entry for this content, or ``None`` when there is none, or it is of another
    format or version, another file kind, or unreadable or incomplete (then it is rebuilt)."""
    try:
        entry = json.loads(_entry_path(digest).read_bytes())
        stamp = _stamp()
        if not isinstance(entry, dict) or {k: entry.get(k) for k in stamp} != stamp:
            return None
        if entry.get("sha256") != digest or entry.get("suffix") != path.suffix.lower():
            return None
        CompiledDatabase(entry, path)  # every field there and of its kind
        if not all(isinstance(w, str) for w in entry["warnings"]) or not isinstance(entry["path"], str):
            return None
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None
    return entry


def _store(entry: dict) -> None:
    """Write the entry atomically; a value JSON cannot hold exactly, or a folder that cannot be
    written, leaves the cache without it (the next run compiles again)."""
    try:
        text = json.dumps(entry, allow_nan=True, separators=(",", ":"))
        if json.loads(text) != entry:  # a value of a kind JSON does not keep (a Decimal, a tuple)
            return
    except (TypeError, ValueError):
        return
    target = _entry_path(entry["sha256"])
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        handle, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.stem}.", suffix=".tmp")
        try:
            with os.fdopen(handle, "w", encoding="utf-8") as out:
                out.write(text)
            os.replace(tmp, target)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
    except OSError:
        return


@contextlib.contextmanager
def _lock(digest: str):
    """An exclusive lock on ``<sha256>.lock`` in the cache folder while one process compiles
    (none where the folder cannot be written or the platform has no ``fcntl``)."""
    try:
        import fcntl

        folder = cache_dir()
        folder.mkdir(parents=True, exist_ok=True)
        handle = open(folder / f"{digest}.lock", "a")  # noqa: SIM115 - held across the yield
    except (ImportError, OSError):
        yield
        return
    try:
        with contextlib.suppress(OSError):
            fcntl.flock(handle, fcntl.LOCK_EX)
        yield
    finally:
        handle.close()


def _warnings_for(entry: dict, path: Path) -> list[str]:
    """The entry's warnings naming ``path`` as given now, where they named the path the file
    was compiled from (the same content may sit at another path)."""
    before, now = entry["path"], str(path)
    if before == now:
        return list(entry["warnings"])
    return [now + w[len(before) :] if w.startswith(before + ":") else w for w in entry["warnings"]]
