"""An interview folder: which files it holds, each read by the reader its suffix names."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path

from mad_data.core.errors import InputError, input_file, regular_file
from mad_data.core.options.interviews import InterviewOptions
from mad_data.interviews.jsonl import read_jsonl
from mad_data.interviews.model import InterviewUnit
from mad_data.interviews.transcript import read_transcript
from mad_data.interviews.xlsx import read_xlsx

Reader = Callable[..., tuple[list[InterviewUnit], list[str]]]

#: suffix → reader
READERS: dict[str, Reader] = {".xlsx": read_xlsx, ".txt": read_transcript, ".jsonl": read_jsonl}


def read_interview_file(
    path: str | Path,
    options: InterviewOptions | None = None,
    source: str | None = None,
) -> tuple[list[InterviewUnit], list[str]]:
    """Read one interview file with the reader its suffix names."""
    path = Path(path)
    reader = READERS.get(path.suffix.lower())
    if reader is None:
        raise InputError(path, f"not an interview format; expected one of {sorted(READERS)}")
    input_file(path, "interview file not found", "an interview file (a regular file)")
    return reader(path, options or InterviewOptions(), source=source)


def interview_files(
    folder: str | Path,
    skip: Iterable[str | Path] = (),
    root: str | Path | None = None,
) -> tuple[list[Path], list[str]]:
    """The interview files of a folder (not recursive), sorted by name, and warnings for the
    files no reader takes. A file (or link) that resolves outside ``root`` (the raw folder;
    default: ``folder`` itself) is refused, and so are two names that differ only in case."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(folder, "interview folder not found (interviews.folder)")
    inside = Path(root if root is not None else folder).resolve()
    skipped = {Path(p).resolve() for p in skip}
    files, warnings = [], []
    names: dict[str, Path] = {}  # casefolded name -> file
    for path in sorted(folder.iterdir(), key=lambda p: p.name):
        if path.name.startswith(".") or path.resolve() in skipped:
            continue
        if path.suffix.lower() in READERS:
            # a FIFO would block the read, a link to /dev/zero never end it, a folder cannot be read
            regular_file(path, "an interview file (a regular file)")
            if inside not in path.resolve().parents:
                raise InputError(path, "is a link that leaves the raw folder; interview files must be inside it")
            other = names.get(path.name.casefold())
            if other is not None:
                raise InputError(
                    path, f"its name differs from {other} only in case: the same interview twice? Rename or remove one"
                )
            names[path.name.casefold()] = path
            files.append(path)
        elif path.is_file():
            warnings.append(f"{path}: not an interview format ({', '.join(sorted(READERS))}); skipped")
    return files, warnings


def read_interviews(
    folder: str | Path,
    options: InterviewOptions | None = None,
    *,
    prefix: str | None = None,
    skip: Iterable[str | Path] = (),
    root: str | Path | None = None,
) -> tuple[list[InterviewUnit], list[str]]:
    """Every unit of every interview file in ``folder``, in file order. Sources are named
    ``<prefix>/<file name>`` (``prefix`` defaults to the folder's name); files must resolve
    inside ``root`` (default: ``folder``)."""
    folder = Path(folder)
    prefix = folder.name if prefix is None else prefix
    files, warnings = interview_files(folder, skip, root)
    options = options or InterviewOptions()
    units: list[InterviewUnit] = []
    for path in files:
        source = f"{prefix}/{path.name}" if prefix else path.name
        found, notes = read_interview_file(path, options, source=source)
        units.extend(found)
        warnings.extend(notes)
        if len(units) > options.max_units:
            raise InputError(
                path,
                f"the interviews so far cut into {len(units)} decision processes, more than "
                f"interviews.max_units ({options.max_units})",
            )
    return units, warnings
