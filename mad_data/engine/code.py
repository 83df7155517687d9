"""The code a stage runs, as a digest: the stage's fingerprint includes it, so an edit to the
toolkit's source or its packaged data within one version reruns the stages it changes.

Which code counts: the *transitive mad_data imports* of the modules a stage names as its code
(:attr:`mad_data.engine.runner.Stage.code`), found by reading their ``import`` statements (at any
indentation: the stages import their heavy modules inside functions), with the ``__init__`` of
every package on the way (Python runs them), plus the file of the stage function itself (not
followed: ``study_plan/plan.py`` holds several stages' functions and imports every stage). The
alternative, every module of the stage's own package, misses the shared code a stage calls
(``core/``, ``stats``) and counts the package's modules the stage never imports; the import
closure is what Python would load, read without importing anything. An import named only in a
string (a lazy export table) is not followed; a string that looks like an import statement is
(harmless: a rerun too many).

Packaged data: a file that is not Python, in a package's folder or in a sub-folder of it that is
not a package, counts for a stage when a module of that package in the stage's closure names it
(its file name, or the name of the sub-folder it lies in): ``demos/lexicon.py`` names
``lexicon.toml``, ``demos/prompts.py`` the ``templates`` folder. Every package's ``__init__`` is in
the closure of anything that imports one of its modules (``study_plan/config.py`` imports every stage's
options), so counting a package's data for its mere presence would rerun the driver table when the
lexicon changes. A test checks that every packaged data file is named by a module of its package.

The digest hashes file bytes (sha256) in the order of their paths relative to the package root,
so it is the same on every machine for the same tree. Files are read once per process (cached),
which keeps a no-op build's cost to reading the toolkit's ~150 small files once.
"""

from __future__ import annotations

import hashlib
import re
from functools import cache
from pathlib import Path

import mad_data

ROOT = Path(mad_data.__file__).resolve().parent
PACKAGE = "mad_data"

#: an import statement naming mad_data (``from mad_data.x import a, b`` with or without
#: parentheses, ``import mad_data.x as y, other``)
_IMPORT = re.compile(
    r"^[ \t]*(?:from[ \t]+(mad_data(?:\.\w+)*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)|import[ \t]+([^\n]*))",
    re.MULTILINE,
)


@cache
def module_file(name: str) -> Path | None:
    """The source file of the mad_data module ``name`` (a package's ``__init__.py``), or None."""
    parts = name.split(".")
    if parts[0] != PACKAGE:
        return None
    base = ROOT.joinpath(*parts[1:])
    for candidate in (base / "__init__.py", base.with_suffix(".py")):
        if candidate.is_file():
            return candidate
    return None


@cache
def file_sha256(path: Path) -> str:
    """sha256 of one file's bytes (read once per process)."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


@cache
def _source(path: Path) -> str:
    return path.read_text(encoding="utf-8")


def _names(text: str) -> set[str]:
    """The mad_data modules an import statement may name: ``from X import a`` names X and X.a."""
    found: set[str] = set()
    for match in _IMPORT.finditer(text):
        source, imported, plain = match.groups()
        if source:
            found.add(source)
            for item in imported.strip("() \t\n").replace("\n", " ").split(","):
                word = item.split("#")[0].split(" as ")[0].strip()
                if word.isidentifier():
                    found.add(f"{source}.{word}")
        else:
            for item in plain.split("#")[0].split(","):
                word = item.split(" as ")[0].strip()
                if word == PACKAGE or word.startswith(PACKAGE + "."):
                    found.add(word)
    return found


@cache
def _imported(path: Path) -> frozenset[str]:
    """The mad_data names one module's import statements may name (read once per process: the
    stages' closures share most of their modules)."""
    return frozenset(_names(_source(path)))


@cache
def closure(roots: tuple[str, ...]) -> tuple[str, ...]:
    """The mad_data modules ``roots`` import, directly or not, with their packages (sorted)."""
    seen: set[str] = set()
    todo = list(roots)
    while todo:
        name = todo.pop()
        parts = name.split(".")
        for depth in range(1, len(parts) + 1):  # the packages on the way run their __init__
            module = ".".join(parts[:depth])
            if module in seen:
                continue
            path = module_file(module)
            if path is None:  # a name imported from a module (a function, a class), not a module
                continue
            seen.add(module)
            todo.extend(_imported(path))
    return tuple(sorted(seen))


@cache
def package_data(package: Path) -> tuple[tuple[str, Path], ...]:
    """The data files of a package folder, each with the name a module uses for it: its file
    name, or the name of its top sub-folder (not a package) beside the modules."""
    found: list[tuple[str, Path]] = []
    for path in sorted(package.iterdir()):
        if path.name.startswith(".") or path.name == "__pycache__":
            continue
        if path.is_dir():
            if not (path / "__init__.py").is_file():
                found.extend(
                    (path.name, p) for p in sorted(path.rglob("*")) if p.is_file() and "__pycache__" not in p.parts
                )
        elif path.suffix != ".py":
            found.append((path.name, path))
    return tuple(found)


def _named(name: str, text: str) -> bool:
    # the substring test first: most modules name no data file, and the pattern is compiled per name
    return name in text and re.search(rf"(?<![\w.]){re.escape(name)}(?![\w])", text) is not None


def code_files(roots: tuple[str, ...], own: str = "") -> list[Path]:
    """Every file whose bytes are a stage's code: the closure of ``roots``, the package data its
    modules name, and ``own`` (the stage function's module, not followed)."""
    files: set[Path] = set()
    for name in closure(tuple(sorted(roots))):
        path = module_file(name)
        assert path is not None  # noqa: S101 (closure keeps modules only; narrows the type)
        files.add(path)
        text = _source(path)
        files.update(data for used, data in package_data(path.parent) if _named(used, text))
    mine = module_file(own) if own else None
    if mine is not None:
        files.add(mine)
    return sorted(files)


@cache
def code_digest(roots: tuple[str, ...], own: str = "") -> str:
    """sha256 over the relative path and sha256 of every file of :func:`code_files`."""
    digest = hashlib.sha256()
    for path in code_files(roots, own):
        digest.update(f"{path.relative_to(ROOT).as_posix()}\0{file_sha256(path)}\n".encode())
    return digest.hexdigest()


def clear_cache() -> None:
    """Forget the files read (a long-lived process whose toolkit changed under it; tests)."""
    file_sha256.cache_clear()
    _source.cache_clear()
    module_file.cache_clear()
    _imported.cache_clear()
    closure.cache_clear()
    package_data.cache_clear()
    code_digest.cache_clear()
