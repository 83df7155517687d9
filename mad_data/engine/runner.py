"""The build: a small DAG of stages with a manifest, committed atomically.

Each stage declares its raw inputs, the outputs of earlier stages it reads, the config sections
it depends on, the files it writes and the modules it runs. Its fingerprint is a sha256 over all
of those: the toolkit version, and the bytes of the stage's code and the packaged data it reads
(:mod:`mad_data.engine.code`), so an edit to the toolkit reruns the stages it changes; a stage whose fingerprint matches the last build's manifest, and whose outputs
are still there unchanged, is skipped and its outputs carried over.

Commit: the new output tree is assembled in a sibling folder (``.processed.building-<pid>``):
carried-over outputs are hard-linked from the old tree, each stage that runs writes into a
temporary folder of its own and is moved in only when it succeeded. At the end the old tree is
renamed aside and the new one into place. A failed or killed build therefore leaves the previous
output folder as it was; a rename interrupted half-way is put back by the next build. A lock
file beside the output folder keeps two builds from interleaving.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from mad_data import __version__
from mad_data.core.catalog import Processed
from mad_data.core.errors import InputError
from mad_data.core.files import sha256_file
from mad_data.core.records import Manifest, StageRecord
from mad_data.engine.code import code_digest
from mad_data.engine.commit import StagedOutput
from mad_data.engine.executor import Executor, LocalExecutor, run_all
from mad_data.engine.guard import check_build_out

MANIFEST = Processed.MANIFEST


class StudyConfig(Protocol):
    """What the runner needs of a study's config: the digest of all of it, for the manifest. The
    config is composed and loaded on the study floor, above the stages the runner runs
    (:class:`mad_data.study_plan.config.Config`); the runner hands it on to the plan unread."""

    def digest(self) -> str: ...


@dataclass(frozen=True)
class Stage:
    name: str
    function: Callable[
        ..., list[str] | None
    ]  # module-level: function(raw_dir, work_dir, tmp_dir, *params) -> warnings or None
    params: tuple[Any, ...] = ()
    inputs: tuple[str, ...] = ()  # raw files, relative to the raw folder
    upstream: tuple[str, ...] = ()  # outputs of earlier stages, relative to the output folder
    outputs: tuple[str, ...] = ()
    #: folders whose every file is an output, for stages whose file list follows from their
    #: input (a report's tables and figures)
    output_dirs: tuple[str, ...] = ()
    config_sha256: str = ""
    #: the mad_data modules the stage runs (their import closure and the packaged data they name
    #: count, with the stage function's own module: mad_data.engine.code)
    code: tuple[str, ...] = ()
    #: bump to rerun a stage for a change its code digest does not see (a dependency's behaviour)
    revision: str = "1"


@dataclass
class BuildResult:
    out_dir: Path
    ran: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    changed: bool = False
    warnings: list[str] = field(default_factory=list)  # from the stages that ran


def tool_versions(
    packages: tuple[str, ...] = ("numpy", "pandas", "pyarrow", "python-can", "cantools", "pydantic"),
) -> dict[str, str]:
    """Versions of Python, mad-data and ``packages``, for manifests and provenance."""
    from importlib import metadata

    versions = {"mad-data": __version__, "python": sys.version.split()[0]}
    for package in packages:
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = "absent"
    return versions


def _fingerprint(stage: Stage, inputs: dict[str, str], upstream: dict[str, str]) -> str:
    payload = {
        "stage": stage.name,
        "revision": stage.revision,
        "toolkit": __version__,
        "code": code_digest(tuple(sorted(stage.code)), getattr(stage.function, "__module__", "") or ""),
        "config": stage.config_sha256,
        "params": repr(stage.params),
        "inputs": inputs,
        "upstream": upstream,
        "outputs": list(stage.outputs),
        "output_dirs": list(stage.output_dirs),
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def _finalize_fingerprint(finalize: Callable[..., object] | None) -> str | None:
    """sha256 of the last step's code: its own module and the modules it names as
    ``finalize.code`` (what it reads, the tree and the config, the rest of the manifest holds)."""
    if finalize is None:
        return None
    roots = tuple(sorted(getattr(finalize, "code", ())))
    payload = {
        "code": code_digest(roots, getattr(finalize, "__module__", "") or ""),
        "outputs": list(getattr(finalize, "outputs", ())),
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def _kept_finalize(out: Path, finalize: Callable[..., object] | None) -> list[str] | None:
    """The last step's outputs in ``out`` that can be kept, when ``finalize.intact(out)`` says
    they are as it wrote them; None: it runs. Asked only when no stage ran and the manifest, the
    last step's fingerprint included, is unchanged, so what it describes is unchanged too."""
    intact = getattr(finalize, "intact", None)
    return intact(out) if intact is not None else None


def _read_manifest(out: Path) -> Manifest | None:
    path = out / MANIFEST
    if not path.is_file():
        return None
    try:
        return Manifest.model_validate_json(path.read_text(encoding="utf-8"))
    except Exception:  # an unreadable manifest only means nothing can be skipped
        return None


def _link_or_copy(source: Path, target: Path) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(source, target)
    except OSError:
        shutil.copy2(source, target)


def _run_stage(stage: Stage, raw_dir: str, work_dir: str, tmp_dir: str) -> list[str]:
    Path(tmp_dir).mkdir(parents=True, exist_ok=True)
    return list(stage.function(raw_dir, work_dir, tmp_dir, *stage.params) or [])


def _known_files(finalize: object) -> Callable[[Path], set[str] | None]:
    """The files an earlier build wrote into a folder, by its manifest (None: no manifest)."""
    extra = set(getattr(finalize, "outputs", ()))

    def known(folder: Path) -> set[str] | None:
        manifest = _read_manifest(folder)
        if manifest is None:
            return None
        return {MANIFEST, *extra, *(rel for record in manifest.stages.values() for rel in record.outputs)}

    return known


def run_build(
    raw_dir: str | Path,
    out_dir: str | Path,
    plan: Callable[..., list[list[Stage]]],  # plan(raw, config), and plan(raw, config, overrides) when given
    jobs: int = 1,
    progress: Callable[[str, int], Callable[[], None]] | None = None,
    overrides: dict[str, Any] | None = None,
    executor: Executor | None = None,
    finalize: Callable[[Path, Any], list[str]] | None = None,
) -> BuildResult:
    """Build ``out_dir`` from ``raw_dir``. ``plan(raw, config[, overrides])`` returns the stages;
    ``plan.load_config(raw, overrides)`` (the study plan's loader) the :class:`StudyConfig` it is
    given. ``finalize(staging, config)``, when given, writes
    files about the whole new tree after the manifest (the dataset card and checksums) and returns
    their names; its attributes ``outputs`` (every file it may write), ``code`` (the modules it
    runs: its fingerprint) and ``intact(out)`` (its outputs in ``out`` if they are as it wrote
    them, else None) let a build that changed nothing keep them instead. ``plan`` returns the stages level by level; stages
    within a level are independent and run through ``executor`` (default: ``jobs`` local
    processes; see :mod:`mad_data.engine.executor`). ``overrides``: dotted config keys set from the
    command line (``{"can.on_bad_frame": "skip"}``). The executor only runs stage functions:
    outputs are moved into place and committed here, in this process."""
    raw = Path(raw_dir)
    finalize = finalize or getattr(plan, "finalize", None)  # a plan may bring its own last step
    out = check_build_out(raw, Path(out_dir), MANIFEST, _known_files(finalize))
    pairs = tuple(sorted((overrides or {}).items()))
    load: Callable[[Path, tuple[tuple[str, Any], ...]], StudyConfig] | None = getattr(plan, "load_config", None)
    if load is None:  # the engine knows no study config: the plan brings its loader, as its finalize
        raise TypeError("a plan brings its config's loader as plan.load_config (mad_data.study_plan.plan.plan does)")
    config = load(raw, pairs)
    levels = plan(raw, config, pairs) if pairs else plan(raw, config)
    result = BuildResult(Path(out_dir))
    executor = executor or LocalExecutor(jobs)
    with StagedOutput(out, "build", "building") as commit, executor:  # a Dask cluster lives for the whole build
        old = _read_manifest(out)
        staging = commit.staging
        carried: list[str] = []  # outputs of skipped stages, linked into staging only when needed
        records = _run_levels(raw, out, staging, levels, old, executor, progress, result, carried)
        manifest = Manifest(
            tool_versions=tool_versions(),
            config_sha256=config.digest(),
            stages=records,
            finalize=_finalize_fingerprint(finalize),
        )
        text = manifest.model_dump_json(indent=2) + "\n"
        old_text = (out / MANIFEST).read_text(encoding="utf-8") if (out / MANIFEST).is_file() else None
        unchanged = not result.ran and old_text == text  # every stage skipped, same config and code
        kept = _kept_finalize(out, finalize) if unchanged else None
        if kept is not None and _files(out) == {MANIFEST, *carried, *kept}:
            commit.discard()  # nothing to write: the staging tree stays empty
        else:
            _carry(out, staging, carried)
            (staging / MANIFEST).write_text(text, encoding="utf-8")
            for rel in kept or ():
                _link_or_copy(out / rel, staging / rel)
            extra = kept if kept is not None else (finalize(staging, config) if finalize else [])
            same_extra = all(
                (out / rel).is_file() and (out / rel).read_bytes() == (staging / rel).read_bytes() for rel in extra
            )
            if unchanged and same_extra and out.is_dir() and _files(out) == _files(staging):
                commit.discard()
    result.changed = commit.committed
    result.warnings[:0] = commit.warnings  # old trees that would not go: before the stages' warnings
    return result


def _files(root: Path) -> set[str]:
    return {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()}


def _carry(out: Path, staging: Path, carried: list[str]) -> None:
    """Hard-link the outputs of skipped stages into the staging tree (a stage about to run may
    read them; a commit needs them), once."""
    for rel in carried:
        _link_or_copy(out / rel, staging / rel)
    carried.clear()


def missing_input(path: Path, stage: Stage) -> InputError:
    """What the build says of a raw input of ``stage`` that is not a file (validate says the same)."""
    return InputError(path, f"input of stage {stage.name} is missing")


def _run_levels(
    raw: Path,
    out: Path,
    staging: Path,
    levels: list[list[Stage]],
    old: Manifest | None,
    executor: Executor,
    progress: Callable[[str, int], Callable[[], None]] | None,
    result: BuildResult,
    carried: list[str],
) -> dict[str, StageRecord]:
    records: dict[str, StageRecord] = {}
    input_cache: dict[str, str] = {}
    output_hashes: dict[str, str] = {}
    for level in levels:
        to_run: list[tuple[Stage, str, dict[str, str], dict[str, str]]] = []
        for stage in level:
            inputs = {}
            for rel in stage.inputs:
                if rel not in input_cache:
                    path = raw / rel
                    if not path.is_file():
                        raise missing_input(path, stage)
                    input_cache[rel] = sha256_file(path)
                inputs[rel] = input_cache[rel]
            upstream = {rel: output_hashes[rel] for rel in stage.upstream}
            fingerprint = _fingerprint(stage, inputs, upstream)
            previous = old.stages.get(stage.name) if old else None
            if previous and previous.fingerprint == fingerprint and _outputs_intact(out, previous):
                carried.extend(previous.outputs)
                records[stage.name] = previous
                output_hashes.update(previous.outputs)
                result.skipped.append(stage.name)
            else:
                to_run.append((stage, fingerprint, inputs, upstream))
        if to_run:
            _carry(out, staging, carried)  # the stages read earlier outputs from the staging tree
            tick = progress(level[0].name.split("/")[0], len(to_run)) if progress else None
            tmp_root = staging / ".tmp"
            warnings = run_all(
                _run_stage,
                [(stage, str(raw), str(staging), str(tmp_root / _safe(stage.name))) for stage, *_ in to_run],
                progress=tick,
                executor=executor,
            )
            result.warnings.extend(w for found in warnings for w in found)
            for stage, fingerprint, inputs, upstream in to_run:
                tmp = tmp_root / _safe(stage.name)
                hashes = {}
                declared = list(stage.outputs) + sorted(
                    p.relative_to(tmp).as_posix()
                    for folder in stage.output_dirs
                    for p in (tmp / folder).rglob("*")
                    if p.is_file()
                )
                for rel in declared:
                    produced = tmp / rel
                    if not produced.is_file():
                        raise RuntimeError(f"stage {stage.name} did not write its output {rel}")
                    (staging / rel).parent.mkdir(parents=True, exist_ok=True)
                    produced.replace(staging / rel)
                    hashes[rel] = sha256_file(staging / rel)
                records[stage.name] = StageRecord(
                    fingerprint=fingerprint,
                    config_sha256=stage.config_sha256,
                    inputs=inputs,
                    upstream=upstream,
                    outputs=hashes,
                )
                output_hashes.update(hashes)
                result.ran.append(stage.name)
            shutil.rmtree(tmp_root)
    return dict(sorted(records.items()))


def _outputs_intact(out: Path, record: StageRecord) -> bool:
    for rel, digest in record.outputs.items():
        path = out / rel
        if not path.is_file() or sha256_file(path) != digest:
            return False
    return True


def _safe(name: str) -> str:
    return name.replace("/", "__")
