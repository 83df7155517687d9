"""Which runs a runs folder holds, and which files belong to each.

Two layouts:

- folders: ``RUNS/<condition>/<run>/`` (the condition by its code or ``<method>-<style>``); a
  condition folder holding log files itself is one run too. Run ids are ``<code>/<run>``.
- ``RUNS/runs.toml``: ``[[run]]`` tables naming the files of each run (paths relative to RUNS).

A layout problem that concerns the whole folder (an unknown condition folder, a bad
``runs.toml``) is an :class:`InputError`; a problem of one run (no telemetry, two canbus logs)
makes that run ``failed`` and is reported with it.
"""

from __future__ import annotations

import errno
import fnmatch
import functools
import os
import re
import stat
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from mad_data.core.conditions import CONDITIONS, condition_order, expected_names, parse_condition
from mad_data.core.config import resolve_in
from mad_data.core.errors import InputError
from mad_data.evaluate.readers import load_toml

RUNS_TOML = "runs.toml"
RUN_META = "run.toml"
#: file roles and the names that play them; a run has at most one of each, except gpt logs
PATTERNS = {
    "canbus": ("canbus_log*.csv", "canbus_log*.csv.gz"),
    "collision": ("collision*.txt", "collision*.txt.gz"),
    "times": ("times*.txt", "times*.txt.gz"),
    "gpt": ("gpt_log*.csv", "gpt_log*.csv.gz"),
    "telemetry": ("telemetry*.csv", "telemetry*.csv.gz", "telemetry*.parquet"),
    "events": ("events*.csv", "events*.csv.gz", "events*.parquet"),
}
SINGLE = ("canbus", "collision", "times", "telemetry", "events")


@dataclass(frozen=True)
class RunSpec:
    run_id: str
    condition: str
    source: str  # the run folder (or runs.toml entry), relative to RUNS
    files: dict[str, tuple[str, ...]] = field(default_factory=dict)  # role → paths relative to RUNS
    meta: str | None = None  # run.toml of the run folder, relative to RUNS
    fixed_step_s: float | None = None  # from runs.toml
    final_ticks: int | None = None  # from runs.toml
    problem: str | None = None  # why the run cannot be scored, found while laying out

    @property
    def kind(self) -> str | None:
        if self.files.get("canbus"):
            return "framework"
        if self.files.get("telemetry"):
            return "generic"
        return None


def _role(name: str) -> str | None:
    lower = name.lower()
    for role, patterns in PATTERNS.items():
        if any(fnmatch.fnmatchcase(lower, p) for p in patterns):
            return role
    return None


LOOPS, NOWHERE = "a symbolic link that loops", "a symbolic link to nothing"
_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISSOCK, "a socket"),
)


def irregular(path: Path) -> str | None:
    """What ``path`` is when it is not a regular file (a device like ``/dev/zero`` behind a link, a
    FIFO, a folder, a link that loops or leads nowhere); None for a regular file or a missing
    path (a missing file is reported where it is read)."""
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return LOOPS
        if os.path.islink(path):
            return NOWHERE
        return None
    if stat.S_ISREG(mode):
        return None
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def _has_logs(folder: Path) -> bool:
    return any(p.is_file() and _role(p.name) for p in folder.iterdir())


def _outside(root: Path, path: Path) -> Path | None:
    """Where ``path`` really is when that is outside ``root`` (a symbolic link out of the runs
    folder, at any level), else None."""
    real = path.resolve()
    base = _real(root)
    return None if real == base or base in real.parents else real


@functools.lru_cache(maxsize=8)
def _real(root: Path) -> Path:
    """``root`` resolved, once per discovery rather than twice per run folder (the links in a
    runs folder's own path do not change while it is listed)."""
    return root.resolve()


def _escape(root: Path, path: Path) -> str:
    return (
        f"{path.relative_to(root).as_posix()}: a symbolic link to {_outside(root, path)}, outside the runs folder; "
        "files found by listing a folder must be inside it"
    )


def _folder_run(root: Path, folder: Path, run_id: str, code: str, inside: bool = False) -> RunSpec:
    """The run of ``folder``; ``inside``: the caller knows it is inside ``root`` (a folder, not a
    link, listed in a condition folder that is), so it is not resolved."""
    files: dict[str, list[str]] = {}
    escapes: list[str] = []
    source = folder.relative_to(root).as_posix()
    if not inside and _outside(root, folder):
        return RunSpec(run_id, code, source, {}, None, problem=_escape(root, folder))
    # the folder is inside the runs folder, so an entry of it can only leave by being a link
    # itself: resolving is needed for links alone (os.scandir knows which, without a call)
    with os.scandir(folder) as entries:
        listed = sorted(entries, key=lambda e: e.name)
    meta_entry = None
    for entry in listed:
        named = _role(entry.name)
        if not named and entry.name != RUN_META:
            continue
        path = folder / entry.name
        # a regular file, not a link (the listing's own type: no call): nothing irregular about it
        plain = entry.is_file(follow_symlinks=False)
        what = None if plain else irregular(path)
        if what:
            # a log name on something that is no file must not be passed over in silence
            escapes.append(f"{path.relative_to(root).as_posix()}: {what}; a log must be a regular file")
            continue
        if not plain and entry.is_symlink() and _outside(root, path):
            escapes.append(_escape(root, path))
            continue
        if entry.name == RUN_META:
            meta_entry = entry
        if named and (plain or entry.is_file()):
            files.setdefault(named, []).append(f"{source}/{entry.name}" if source != "." else entry.name)
    problem = escapes[0] if escapes else None
    doubled = [(role, names) for role, names in files.items() if role in SINGLE and len(names) > 1]
    if problem:
        pass
    elif doubled:
        role, names = doubled[0]
        problem = (
            f"{source}: {len(names)} files match {PATTERNS[role][0]} ({', '.join(Path(n).name for n in names)}); "
            f"a run folder holds one (map files to runs in {RUNS_TOML})"
        )
    elif files.get("canbus") and files.get("telemetry"):
        problem = f"{source}: both framework logs (canbus_log*.csv) and generic telemetry; a run folder holds one kind"
    elif not files.get("canbus") and not files.get("telemetry"):
        problem = f"{source}: no telemetry: expected canbus_log*.csv (framework) or telemetry*.csv|.parquet (generic)"
    # the folder is inside the runs folder (checked above): its run.toml leaves it only as a link,
    # refused above; a run.toml kept is a regular file or a link to one inside. Not listed under
    # that very name, it may still be there by another case (a case-insensitive file system)
    if meta_entry is not None:
        keep_meta = meta_entry.is_file()
    else:
        meta = folder / RUN_META
        keep_meta = meta.is_file() and not (meta.is_symlink() and _outside(root, meta))
    return RunSpec(
        run_id,
        code,
        source,
        {k: tuple(v) for k, v in files.items()},
        f"{source}/{RUN_META}" if keep_meta and source != "." else RUN_META if keep_meta else None,
        problem=problem,
    )


def _condition_runs(root: Path, entry: Path, code: str):
    """The runs of one condition folder: itself when it holds logs, and each run folder in it
    (one at a time: a fleet's condition folder holds thousands)."""
    if _has_logs(entry):
        yield _folder_run(root, entry, code, code)
    with os.scandir(entry) as listing:  # each entry's type from the listing, not a call per run
        found = sorted(((e.name, e) for e in listing if not e.name.startswith(".")), key=lambda pair: pair[0])
    for name, item in found:
        run = entry / name
        link = item.is_symlink()
        if link and irregular(run) in (LOOPS, NOWHERE):
            # a run folder that cannot be opened is a run that fails, not one left out
            rel = run.relative_to(root).as_posix()
            problem = f"{rel}: {irregular(run)}; a run folder must be a folder"
            yield RunSpec(f"{code}/{name}", code, rel, {}, None, problem=problem)
        elif item.is_dir():
            # a folder (not a link) in a condition folder inside the runs folder is inside it too
            yield _folder_run(root, run, f"{code}/{name}", code, inside=not link)


# -- the specs of a fleet, packed ----------------------------------------------------------------
# A RunSpec costs ~1.1 KB of Python objects; a fleet's are held, between discovery and their
# batches, as one string each (~0.2 KB): its fields joined by NUL (no file name holds one), the
# condition's study order first so that the strings sort as (condition order, run id) do, and the
# files of its run folder named relative to it.
_SEP, _ROLE, _HERE = "\0", "\1", "\2"


def pack(spec: RunSpec) -> str:
    """``spec`` as one string (:func:`unpack` gives it back, equal)."""
    head = chr(0x21 + condition_order(spec.condition)) + spec.run_id
    fields = [
        head,
        spec.source,
        spec.meta or "",
        "" if spec.fixed_step_s is None else repr(spec.fixed_step_s),
        "" if spec.final_ticks is None else str(spec.final_ticks),
        spec.problem or "",
    ]
    inside = spec.source + "/"
    for role, paths in spec.files.items():
        for path in paths:
            fields.append(role + _ROLE + (_HERE + path[len(inside) :] if path.startswith(inside) else path))
    return _SEP.join(fields)


def unpack(text: str) -> RunSpec:
    head, source, meta, step, ticks, problem, *named = text.split(_SEP)
    files: dict[str, list[str]] = {}
    for item in named:
        role, path = item.split(_ROLE, 1)
        files.setdefault(role, []).append(f"{source}/{path[1:]}" if path.startswith(_HERE) else path)
    return RunSpec(
        head[1:],
        CONDITIONS[ord(head[0]) - 0x21],
        source,
        {k: tuple(v) for k, v in files.items()},
        meta or None,
        float(step) if step else None,
        int(ticks) if ticks else None,
        problem or None,
    )


def run_id_of(text: str) -> str:
    return text[1 : text.index(_SEP)]


class RunSpecs(Sequence):
    """A fleet's run specs, packed (:func:`pack`), in output order; indexing unpacks."""

    def __init__(self, packed: list[str]):
        self.packed = packed

    def __len__(self) -> int:
        return len(self.packed)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [unpack(t) for t in self.packed[index]]
        return unpack(self.packed[index])


def discover(runs_dir: str | Path) -> RunSpecs:
    """The runs of ``runs_dir``, sorted by condition (study order) and run id; held packed
    (:class:`RunSpecs`) from the moment each is found."""
    root = Path(runs_dir)
    if not root.is_dir():
        raise InputError(root, "not a folder of runs")
    _real.cache_clear()  # resolved afresh for each discovery
    packed: list[str] = []
    seen: set[str] = set()
    doubled: tuple[RunSpec, int] | None = None  # the first run whose id an earlier run has, and where

    def found(spec: RunSpec) -> None:
        nonlocal doubled
        if spec.run_id in seen:
            doubled = doubled or (spec, len(packed))
        seen.add(spec.run_id)
        packed.append(pack(spec))

    if (root / RUNS_TOML).is_file():
        for spec in _from_toml(root, root / RUNS_TOML):
            found(spec)
    else:
        for entry in sorted(root.iterdir(), key=lambda p: p.name):
            if entry.name.startswith("."):
                continue
            if entry.is_symlink() and irregular(entry) in (LOOPS, NOWHERE) and parse_condition(entry.name):
                raise InputError(entry, f"{irregular(entry)}; a condition folder must be a folder")
            if not entry.is_dir():
                continue
            code = parse_condition(entry.name)
            if code is None:
                raise InputError(entry, f"not a condition folder; expected {expected_names()}")
            if _outside(root, entry):
                raise InputError(
                    entry,
                    f"a symbolic link to {_outside(root, entry)}, outside the runs folder; "
                    "a condition folder must be inside it",
                )
            for spec in _condition_runs(root, entry, code):
                found(spec)
    seen.clear()  # ~0.1 KB a run, not kept past the listing
    if not packed:
        raise InputError(
            root, f"no runs here: expected <condition>/<run>/ folders ({expected_names()}) or a {RUNS_TOML}"
        )
    if doubled is not None:
        spec, at = doubled
        first = next(unpack(t) for t in packed[:at] if run_id_of(t) == spec.run_id)
        raise InputError(root / spec.source, f"run id {spec.run_id} twice (also {first.source})")
    packed.sort()  # as (condition order, run id): see pack
    return RunSpecs(packed)


class _Entry(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    id: str = Field(min_length=1, pattern=r"^[A-Za-z0-9][A-Za-z0-9_./-]*$")
    condition: str
    canbus: str | None = None
    collision: str | None = None
    times: str | None = None
    gpt: str | list[str] | None = None
    telemetry: str | None = None
    events: str | None = None
    fixed_step_s: float | None = Field(default=None, gt=0, le=1)
    final_ticks: int | None = Field(default=None, ge=0)

    @field_validator("condition")
    @classmethod
    def _code(cls, value: str) -> str:
        code = parse_condition(value)
        if code is None:
            raise ValueError(f"{value!r} is not a condition; expected {expected_names()}")
        return code


def _entry_lines(text: str) -> list[int]:
    return [n for n, line in enumerate(text.splitlines(), 1) if re.match(r"\s*\[\[\s*run\s*\]\]", line)]


def _key_line(text: str, start: int, key: str) -> int:
    for n, line in enumerate(text.splitlines()[start:], start + 1):
        if n > start and re.match(r"\s*\[", line):
            break
        if re.match(rf"\s*{re.escape(key)}\s*=", line):
            return n
    return start


def _from_toml(root: Path, path: Path):
    data, text = load_toml(path)
    extra = sorted(set(data) - {"run"})
    if extra:
        raise InputError(path, f"unknown table or key {extra[0]!r}; runs are [[run]] tables", field=extra[0])
    entries = data.get("run", [])
    if not isinstance(entries, list):
        raise InputError(path, "runs are [[run]] tables", field="run")
    lines = _entry_lines(text)
    for number, raw in enumerate(entries):
        start = lines[number] if number < len(lines) else None
        try:
            entry = _Entry.model_validate(raw)
        except ValidationError as exc:
            first = exc.errors()[0]
            key = str(first["loc"][0]) if first["loc"] else "run"
            line = _key_line(text, start, key) if start else None
            raise InputError(path, first["msg"].removeprefix("Value error, "), line=line, field=key) from None
        files: dict[str, tuple[str, ...]] = {}
        for role in PATTERNS:
            value = getattr(entry, role)
            if value is None:
                continue
            names = [value] if isinstance(value, str) else list(value)
            for name in names:
                resolve_in(root, name, path, field=role, line=_key_line(text, start, role) if start else None)
            files[role] = tuple(Path(n).as_posix() for n in names)
        odd = [(n, irregular(root / n)) for names in files.values() for n in names if irregular(root / n)]
        problem = None
        if odd:
            problem = f"{odd[0][0]}: {odd[0][1]}; a log must be a regular file"
        elif entry.canbus and entry.telemetry:
            problem = f"{RUNS_TOML} run {entry.id}: both canbus and telemetry; a run has one kind of telemetry"
        elif not entry.canbus and not entry.telemetry:
            problem = f"{RUNS_TOML} run {entry.id}: no telemetry: give canbus (framework) or telemetry (generic)"
        yield (
            RunSpec(
                entry.id,
                entry.condition,
                f"{RUNS_TOML}#{entry.id}",
                files,
                None,
                entry.fixed_step_s,
                entry.final_ticks,
                problem,
            )
        )
