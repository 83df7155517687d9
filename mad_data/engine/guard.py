"""What a command may write: one guard for every command that writes (issue 26).

Every writer follows the build's rule: never an input, never inside another command's output, never
a file or folder it did not write unless ``--force``; a refusal is one :class:`InputError` before
any work. A command knows what it wrote by a marker in its output:

- the build: ``manifest.json`` (it lists every stage's files; the card and checksums beside it);
- ``evaluate`` and ``report``: :data:`MARKER` (``.mad-data-output.json``), written last into the
  staging folder: ``{"command": …, "files": [every other file, sorted]}``;
- ``sample``: its ``README.md`` (the sample is deterministic: the files a sample writes are the
  files this run writes, so a folder holding others is refused unless ``--force``).

Single files (``ingest --out``, ``prompts --out``, the schema files) carry no marker: an existing
file is replaced only with ``--force`` (schemas: unless it is an earlier version of the same
schema), and a missing parent folder is refused (a typo in a path should not become a folder).
This module imports no stage.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mad_data.core.catalog import OUTPUT_MARKER, Processed
from mad_data.core.errors import InputError
from mad_data.engine.commit import _files, _relation, resolve_out

MARKER = OUTPUT_MARKER
BUILD_MANIFEST = Processed.MANIFEST


def write_marker(staging: Path, command: str) -> None:
    """Mark ``staging`` as ``command``'s output, listing every file in it (call it last)."""
    files = sorted(rel for rel in _files(staging) if rel != MARKER)
    text = json.dumps({"command": command, "files": files}, indent=2) + "\n"
    (staging / MARKER).write_text(text, encoding="utf-8")


def _json(path: Path) -> Any:
    try:
        if path.is_file() and path.stat().st_size < 64 << 20:
            return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        pass
    return None


def owner(folder: Path) -> tuple[str, set[str] | None] | None:
    """``(command, files it wrote or None when unknown)`` when ``folder`` is a command's output."""
    marker = _json(folder / MARKER)
    if isinstance(marker, dict) and isinstance(marker.get("command"), str):
        files = marker.get("files")
        listed = {str(f) for f in files} | {MARKER} if isinstance(files, list) else None
        return marker["command"], listed
    manifest = _json(folder / BUILD_MANIFEST)
    if isinstance(manifest, dict) and isinstance(manifest.get("stages"), dict) and "tool_versions" in manifest:
        return "build", None
    return None


def enclosing_output(target: Path) -> tuple[str, Path] | None:
    """The nearest folder above ``target`` that is a command's output (its command and path)."""
    for parent in target.parents:
        found = owner(parent)
        if found is not None:
            return found[0], parent
        if parent.parent == parent:
            break
    return None


def check_inputs(out: Path, target: Path, inputs: dict[str, Path | None], what: str) -> None:
    """Refuse a ``target`` that is, holds or lies inside one of the command's ``inputs``."""
    for name, path in inputs.items():
        if path is None:
            continue
        source = Path(path).resolve()
        relation = _relation(target, source)
        if relation == "is" or (relation is None and target.exists() and source.exists() and _same(target, source)):
            raise InputError(out, f"is the {name} {path}; the {what} would replace its own input. Choose another --out")
        if relation == "inside":
            raise InputError(out, f"is inside the {name} {path}; write the {what} elsewhere")
        if relation == "above":
            raise InputError(
                out, f"holds the {name} {path}; the {what} would replace its own input. Choose another --out"
            )


def _same(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def check_not_inside_output(out: Path, target: Path, what: str) -> None:
    found = enclosing_output(target)
    if found is not None:
        command, folder = found
        raise InputError(
            out,
            f"is inside {folder}, the output of mad-data {command}, which replaces it whole; write the {what} elsewhere",
        )


def check_out_folder(out: Path, command: str, inputs: dict[str, Path | None], force: bool = False) -> Path:
    """Refuse an ``out`` folder ``command`` must not replace; return the folder it will write.

    Always refused: one of ``inputs`` (or a folder inside or above one), a folder inside another
    command's output, another command's output, an existing file. Refused unless ``force``: a
    non-empty folder that is no earlier output of ``command``, and an earlier one that holds files
    its marker does not list."""
    target = resolve_out(out)
    what = {"evaluate": "results", "report": "report", "sample": "sample"}.get(command, "output")
    check_inputs(out, target, inputs, what)
    if target.parent == target:
        raise InputError(out, "is the file system's root; choose another --out")
    check_not_inside_output(out, target, what)
    if target.exists() and not target.is_dir():
        raise InputError(out, "exists and is a file, not a folder; choose another --out")
    if not target.is_dir() or not any(target.iterdir()):
        return target
    found = owner(target)
    if found is not None and found[0] != command:
        raise InputError(out, f"is the output of mad-data {found[0]}, not of {command}; choose another --out")
    if force:
        return target
    if found is None:
        noun = {"evaluate": "an evaluation output", "report": "a report"}.get(command, f"a {command} output")
        raise InputError(
            out,
            f"exists and is not {noun} (no {MARKER}); {command} replaces its --out whole, so it writes "
            "only into an empty or a new folder or an earlier output of its own. Choose another --out "
            "or pass --force",
        )
    foreign = sorted(rel for rel in _files(target) if found[1] is not None and rel not in found[1])
    if foreign:
        raise foreign_error(out, foreign, f"the last {command}", command)
    return target


def foreign_files(target: Path, written: Path) -> list[str]:
    """Files of ``target`` that the finished staging tree ``written`` does not hold."""
    if not target.is_dir():
        return []
    ours = set(_files(written))
    return sorted(rel for rel in _files(target) if rel not in ours)


def check_out_file(
    out: Path,
    inputs: dict[str, Path | None],
    force: bool,
    what: str,
    replaceable: Callable[[Path], bool] | None = None,
) -> Path:
    """Refuse an ``out`` file: an input, inside a command's output folder, a folder, a missing
    parent folder, an existing file unless ``force`` (or ``replaceable(path)`` says it is the
    command's own). A symbolic link is refused too: writing would replace the link, not its target."""
    out = Path(out)
    absolute = Path(os.path.abspath(out))
    target = absolute.parent.resolve() / absolute.name if absolute.parent.exists() else absolute
    check_inputs(out, target, inputs, what)
    if not absolute.parent.is_dir():
        raise InputError(out, f"its folder {out.parent} does not exist; create it first or choose another --out")
    check_not_inside_output(out, target, what)
    if target.is_symlink():
        raise InputError(out, "is a symbolic link; name the file itself or choose another --out")
    if target.exists() and not target.is_file():
        raise InputError(out, "exists and is not a file; choose another --out")
    if target.exists() and not force and not (replaceable and replaceable(target)):
        raise InputError(
            out, f"exists; the {what} would replace it. Pass --force to replace it or choose another --out"
        )
    return target


def write_file_atomic(path: Path, write: Callable[[Path], object]) -> None:
    """``write(temporary)`` then rename it to ``path``; the temporary file goes on any failure
    (a full disk, Ctrl-C), so nothing half-written stays."""
    path = Path(path)
    temporary = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write(temporary)
        os.replace(temporary, path)
    except BaseException:
        if temporary.is_dir() and not temporary.is_symlink():
            shutil.rmtree(temporary, ignore_errors=True)
        else:
            temporary.unlink(missing_ok=True)
        raise


def _shown(paths: list[str]) -> str:
    return ", ".join(paths[:3]) + (f" and {len(paths) - 3} more" if len(paths) > 3 else "")


def foreign_error(
    out: Path, foreign: list[str], who: str, replacer: str, force: bool = True, tense: str = "did not write"
) -> InputError:
    """The refusal of an ``out`` folder holding ``foreign`` files that ``who`` ("the last build")
    did not write, since ``replacer`` ("the build") replaces the folder whole."""
    advice = ", choose another --out or pass --force" if force else " or choose another --out"
    return InputError(
        out,
        f"holds files {who} {tense} ({_shown(foreign)}); {replacer} replaces the folder whole, "
        f"so move them away{advice}",
    )


def check_build_out(raw: Path, out: Path, manifest_name: str, known_files: Callable[[Path], set[str] | None]) -> Path:
    """Refuse an ``out`` the build must not replace; return the folder it will write.

    ``known_files(out)`` returns the set of files (relative paths) an earlier build wrote into
    ``out`` according to its manifest, or None when ``out`` holds no readable manifest."""
    target = resolve_out(out)
    raw_resolved = Path(raw).resolve()
    relation = _relation(target, raw_resolved)
    if relation == "is":
        raise InputError(
            out, f"is the raw folder {raw}; the build would replace the study with its output. Choose another --out"
        )
    if relation == "inside":
        raise InputError(out, f"is inside the raw folder {raw}; write the build elsewhere")
    if relation == "above":
        raise InputError(
            out, f"holds the raw folder {raw}; the build would replace the study with its output. Choose another --out"
        )
    if target.parent == target:
        raise InputError(out, "is the file system's root; choose another --out")
    if target.exists() and not target.is_dir():
        raise InputError(out, "exists and is a file, not a folder; choose another --out")
    check_not_inside_output(out, target, "build")  # results/processed, report/x: replaced whole by another
    if target.is_dir() and any(target.iterdir()):
        known = known_files(target)
        if known is None:
            raise InputError(
                out,
                f"is a folder that holds no earlier build (no readable {manifest_name}); "
                "the build replaces its --out whole, so it writes only into an empty or a new "
                "folder or an earlier build's. Choose another --out",
            )
        foreign = sorted(rel for rel in _files(target) if rel not in known)
        if foreign:
            raise foreign_error(out, foreign, "the last build", "the build", force=False)
    return target
