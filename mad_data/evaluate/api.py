"""``run_evaluation``: score every run of a runs folder and write the results, atomically.

The output folder is assembled in a sibling ``.<out>.evaluating-<pid>`` and renamed into place
only when everything is written; a failed or interrupted evaluation leaves the previous output
as it was. An existing folder that is not an evaluation output (no ``metrics.json``) is never
replaced.
"""

from __future__ import annotations

import collections
import contextlib
import hashlib
import json
import math
import shutil
import tempfile
import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote

import pandas as pd

from mad_data import __version__
from mad_data.core.catalog import Results
from mad_data.core.errors import ConfigError
from mad_data.core.options.evaluate import EvaluateSection
from mad_data.core.writers import write_csv, write_parquet
from mad_data.engine.commit import StagedOutput
from mad_data.engine.executor import Executor, stream_all
from mad_data.engine.guard import check_out_folder, write_marker
from mad_data.engine.runner import tool_versions
from mad_data.evaluate.aggregate import aggregate, missing_conditions
from mad_data.evaluate.batches import (
    _STEP_FLOATS,
    STEP_PART_COLUMNS,
    SpilledTable,
    _Batch,
    _batch_size,
    _clean,
    _concat,
    _score_batch,
    _write_steps,
    release_freed_memory,
    step_partition,
    system_arrow_pool,
)
from mad_data.evaluate.compare import compare
from mad_data.evaluate.gptstats import ANSWER_COLUMNS, GPT_STAT_COLUMNS
from mad_data.evaluate.layout import RUNS_TOML, discover, unpack
from mad_data.evaluate.models import EvaluationMetrics, records
from mad_data.evaluate.readers import load_toml
from mad_data.evaluate.runstore import CompactRuns, InputDigests, RunStore, write_metrics_json, write_runs_csv
from mad_data.evaluate.score import COLLISION_COLUMNS, MINUTE_COLUMNS, STEP_COLUMNS
from mad_data.evaluate.spill import FleetTable, StepIndex
from mad_data.evaluate.tables import (  # noqa: F401  (re-exported: the tables were in this module before)
    _slices,
    _typed,
    condition_minute_table,
    condition_table,
    contrast_rows,
    run_row,
    run_table,
)

CONFIG_NAME = "mad-data.toml"
METRICS_FILE = Results.METRICS_JSON


@dataclass
class EvaluationResult:
    """What ``run_evaluation`` wrote. ``summary``: the evaluation without its run records (nor
    its provenance's input digests: ``provenance.inputs`` is empty there);
    ``runs``: each run's compact record (status, reasons, scalars); ``metrics``: everything, read
    back from ``metrics.json`` when asked for (a fleet's records are not held meanwhile)."""

    out_dir: Path
    summary: EvaluationMetrics
    files: list[str] = field(default_factory=list)
    runs: Sequence[Mapping] = field(default_factory=list)
    _metrics: EvaluationMetrics | None = None

    @property
    def metrics(self) -> EvaluationMetrics:
        if self._metrics is None:
            text = (self.out_dir / METRICS_FILE).read_text(encoding="utf-8")
            self._metrics = records().evaluation.model_validate_json(text)
        return self._metrics

    @property
    def status_counts(self) -> dict[str, int]:
        return dict(self.summary.status_counts)

    @property
    def scored(self) -> int:
        return self.status_counts.get("ok", 0) + self.status_counts.get("partial", 0)


# -- options ---------------------------------------------------------------------------------------


def options_file(config_path: str | Path | None, runs_dir: str | Path | None = None) -> Path | None:
    """The evaluator's config file: ``config_path``, or ``RUNS/mad-data.toml`` when no path is
    given and that file exists; None without one."""
    path = Path(config_path) if config_path is not None else None
    if path is None and runs_dir is not None and (Path(runs_dir) / CONFIG_NAME).is_file():
        path = Path(runs_dir) / CONFIG_NAME
    if path is not None and not path.is_file():
        raise ConfigError(path, "no such config file")
    return path


def load_options(
    config_path: str | Path | None, runs_dir: str | Path | None = None
) -> tuple[EvaluateSection, Path | None]:
    """The ``[evaluate]`` table of :func:`options_file`'s file; defaults without one. The table is
    validated by core's loader of one table (:func:`mad_data.core.config.load_section`), which
    also refuses a file that is no TOML and a table no ``mad-data.toml`` has; the other tables are
    the study's (``mad-data evaluate --config`` reads the file whole, through the study floor)."""
    path = options_file(config_path, runs_dir)
    if path is None:
        return EvaluateSection(), None
    from mad_data.core.config import load_section

    return load_section(path, "evaluate", EvaluateSection, read=lambda p: load_toml(p, ConfigError)), path


def options_digest(options: EvaluateSection) -> str:
    return hashlib.sha256(json.dumps(options.model_dump(mode="json"), sort_keys=True).encode()).hexdigest()


# -- scoring ---------------------------------------------------------------------------------------


def _tool_versions() -> dict[str, str]:
    return tool_versions(("numpy", "scipy", "pandas", "pyarrow", "matplotlib", "pydantic"))


@dataclass
class Evaluation:
    """Everything computed. The per-step table is not held in memory: each run's part file is
    written as its run is scored (into ``step_dir``: the output's staging folder, or a temporary
    folder removed with this object), so memory stays proportional to one run; ``steps`` reads
    the parts back as one table. The run records are on disk too (``run_store``, written as each
    batch comes back), and so are the provenance's input digests (``input_digests``, one sha256
    per input file); ``summary`` is the evaluation without either (its ``provenance.inputs``
    empty), ``runs`` the compact records the stats used, and ``metrics`` the whole evaluation,
    built from the stores when asked for."""

    summary: EvaluationMetrics
    step_dir: Path
    step_files: StepIndex
    minute_parts: FleetTable
    collision_parts: FleetTable
    answer_parts: SpilledTable
    run_store: RunStore
    input_digests: InputDigests
    runs: Sequence[Mapping] = field(default_factory=list)
    _metrics: EvaluationMetrics | None = None

    @property
    def metrics(self) -> EvaluationMetrics:
        if self._metrics is None:
            head = self.summary.model_dump(mode="json")
            head["provenance"]["inputs"] = dict(self.input_digests.items())
            self._metrics = records().evaluation.model_validate({**head, "runs": list(self.run_store)})
        return self._metrics

    @property
    def minutes(self) -> pd.DataFrame:
        """Every per-minute row, in output order (read back from the spilled parts)."""
        return self.minute_parts.frame()

    @property
    def collisions(self) -> pd.DataFrame:
        """Every collision row, in output order (read back from the spilled parts)."""
        return self.collision_parts.frame()

    @property
    def answers(self) -> pd.DataFrame:
        """Every gpt answer row, in output order (read back from the spilled parts)."""
        return self.answer_parts.frame()

    @property
    def steps(self) -> pd.DataFrame:
        frames = []
        for rel in self.step_files:
            part = pd.read_parquet(self.step_dir / rel)
            part.insert(1, "condition", _partition_condition(rel))
            frames.append(part)
        return _concat(frames, STEP_COLUMNS)


#: runs whose small tables (per-minute, collision, answer rows, input digests) are merged and
#: spilled together; each batch's records go to the run store as it comes back
CHUNK_RUNS = 256


def _answers_of(answers: SpilledTable):
    """A condition's answer rows, only the columns its gpt summary reads, a spilled part at a time
    (read whole, a condition's answers were ~56 KB a run of it: the calling process's peak)."""

    def parts(code: str):
        yield from answers.frames(code, columns=GPT_STAT_COLUMNS)
        release_freed_memory()  # what the condition's parts took, before the next condition's

    return parts


def _store(result: _Batch, step_dir: Path, step_files: StepIndex, store: RunStore, runs: CompactRuns) -> int:
    """Store a batch's per-step parts (those it carried back), record texts and compact records
    as it comes back, and drop them from it (not held till its chunk is flushed); its run count."""
    for steps in result.steps:
        step_files.append(_write_steps(steps, step_dir))
    step_files.extend(result.step_files)
    for record, texts in zip(result.metrics, result.texts, strict=True):
        store.add_texts(*texts)
        runs.append(record)
    count = len(result.metrics)
    result.metrics, result.texts, result.steps = [], [], []
    return count


#: the per-minute columns that are floats (or missing) in every part
MINUTE_FLOATS = ("t_start_s", "span_s", "mean_speed_mps", "mean_throttle_pct", "mean_brake_pct", "distance_m")
#: what a condition's per-minute summary reads of its rows
_MINUTE_SUMMARY = ["run_id", "minute", "moving_samples", "mean_speed_mps", "mean_throttle_pct", "mean_brake_pct"]


def _minutes_of(minutes: FleetTable):
    """A condition's per-minute rows, only the columns its summary reads."""
    return lambda code: minutes.of(code, _MINUTE_SUMMARY)


def _partition_condition(rel: str) -> str:
    return unquote(rel.split("/")[1].removeprefix("condition="))


@system_arrow_pool()  # the spilled tables' buffers on the C heap, which is trimmed (batches.py)
def evaluate(
    runs_dir: str | Path,
    options: EvaluateSection | None = None,
    jobs: int = 1,
    progress: Callable[[str, int], Callable[[], None]] | None = None,
    config_file: Path | None = None,
    executor: Executor | None = None,
    step_dir: Path | None = None,
) -> Evaluation:
    """Score every run and compare the conditions; nothing is written but the per-step part
    files, into ``step_dir`` (default: a temporary folder that goes with the result). Runs are
    scored through ``executor`` (default: ``jobs`` local processes), :data:`CHUNK_RUNS` at a
    time; the rest runs here, on the gathered compact results."""
    options = options or EvaluateSection()
    root = Path(runs_dir)
    specs = discover(root)
    temporary = step_dir is None
    if temporary:
        step_dir = Path(tempfile.mkdtemp(prefix="mad-data-steps-"))
    workers = getattr(executor, "jobs", None) or jobs
    size = _batch_size(len(specs), workers)
    count = math.ceil(len(specs) / size)
    # the specs, packed (~0.2 KB a run), are unpacked a batch at a time as it is given out and
    # leave this process with it instead of staying to the end
    pending = collections.deque(specs.packed)
    del specs

    def batch() -> list:
        return [unpack(pending.popleft()) for _ in range(min(size, len(pending)))]

    tick = progress("scoring runs (in batches)", count) if progress else None
    runs = CompactRuns()  # by column: a few hundred bytes a run (runstore.compact's fields)
    step_files = StepIndex()  # the part files' paths: lines of a file, not a string a run here
    inputs = InputDigests()  # the provenance's digests: on disk, merged in path order when written
    # the per-minute and collision rows go to disk chunk by chunk too (Arrow IPC parts), in output
    # order; the aggregate and the comparisons read them a condition (or a few columns) at a time
    tables = {
        "minutes": FleetTable(MINUTE_COLUMNS, ("run_id", "minute"), MINUTE_FLOATS, "mad-data-minutes-"),
        "collisions": FleetTable(COLLISION_COLUMNS, ("run_id", "line"), prefix="mad-data-collisions-"),
    }
    columns = {"minutes": MINUTE_COLUMNS, "collisions": COLLISION_COLUMNS}
    # the answers (tens of rows per run) go to disk chunk by chunk: runs are scored in output
    # order (discover sorts by condition and run id, as the answers table is sorted), so the
    # sorted parts, in order, are the sorted table
    answers = SpilledTable(ANSWER_COLUMNS, prefix="mad-data-answers-")
    # each run's record is validated and made text on the worker that scored it, and goes to disk as
    # its batch comes back; the pooling and the stats read the compact records (runstore.CompactRuns)
    store = RunStore()
    shared = None if temporary else str(step_dir)  # a temporary folder is this process's own
    chunk: list[_Batch] = []  # batches back since the last flush: their small tables, merged per chunk

    def flush() -> None:
        inputs.add({k: v for r in chunk for k, v in r.inputs.items()})
        for name, table in tables.items():
            table.add(_concat([getattr(r, name) for r in chunk], columns[name]))
        # each batch's answers come sorted (and as CSV rows): in order, they are the chunk's
        answers.add(_concat([r.answers for r in chunk], ANSWER_COLUMNS))
        for result in chunk:
            answers.add_text(result.answers_csv)
        chunk.clear()
        release_freed_memory()

    try:
        # one stream of batches on one pool, in output order, a window of batches ahead: the
        # workers score the next batches while this process stores the last one
        arguments = ((str(root), batch(), options, shared) for _ in range(count))
        window = max(4 * max(1, workers), CHUNK_RUNS // size)
        held = executor if executor is not None else contextlib.nullcontext()
        with held, contextlib.closing(stream_all(_score_batch, arguments, jobs, tick, executor, window)) as scored:
            in_chunk = 0
            for result in scored:
                in_chunk += _store(result, step_dir, step_files, store, runs)
                chunk.append(result)
                if in_chunk >= CHUNK_RUNS:
                    flush()
                    in_chunk = 0
        if chunk:
            flush()
        minutes = tables["minutes"]
        conditions = [_clean(c) for c in aggregate(runs, _minutes_of(minutes), _answers_of(answers), options)]
        comparisons = _clean(compare(runs, minutes, conditions, options))
        release_freed_memory()
    except BaseException:
        for closing in (answers, store, inputs, step_files, *tables.values()):
            closing.close()
        if temporary:
            shutil.rmtree(step_dir, ignore_errors=True)
        raise
    if (root / RUNS_TOML).is_file():
        inputs.add({RUNS_TOML: hashlib.sha256((root / RUNS_TOML).read_bytes()).hexdigest()})
    counts = {s: sum(r["status"] == s for r in runs) for s in ("ok", "partial", "failed")}
    provenance = {
        "version": __version__,
        "tool_versions": _tool_versions(),
        "config": options.model_dump(mode="json"),
        "config_sha256": options_digest(options),
        "config_file": config_file.name if config_file else None,
        "config_file_sha256": hashlib.sha256(config_file.read_bytes()).hexdigest() if config_file else None,
        "inputs": {},  # streamed from ``inputs`` into metrics.json (Evaluation.input_digests)
    }
    summary = records().evaluation.model_validate(  # the records of the metrics registered now
        {
            "runs": [],
            "conditions": conditions,
            "missing_conditions": missing_conditions(runs),
            "status_counts": counts,
            "comparisons": comparisons,
            "provenance": provenance,
        }
    )
    evaluation = Evaluation(
        summary, step_dir, step_files, tables["minutes"], tables["collisions"], answers, store, inputs, runs
    )
    for closing in (answers, store, inputs, step_files, *tables.values()):
        weakref.finalize(evaluation, closing.close)
    if temporary:
        weakref.finalize(evaluation, shutil.rmtree, step_dir, True)
    return evaluation


@system_arrow_pool()
def write_outputs(evaluation: Evaluation, folder: Path, options: EvaluateSection) -> list[str]:
    metrics = evaluation.summary  # without the run records: those are streamed from the store
    folder.mkdir(parents=True, exist_ok=True)
    dumped = metrics.model_dump(mode="json")
    out = Results(folder)
    write_metrics_json(dumped, evaluation.run_store.bodies(), out.metrics_json, evaluation.input_digests.items())
    write_runs_csv(evaluation.run_store, run_row, out.runs_csv)
    write_csv(condition_table(metrics), out.conditions_csv)
    # the fleet-sized tables are written in slices: never the whole CSV text at once
    evaluation.minute_parts.write_csv(out.per_minute_csv)  # part by part: the rows come in output order
    write_csv(condition_minute_table(metrics), out.condition_minutes_csv)
    evaluation.collision_parts.write_csv(out.collisions_csv)
    evaluation.answer_parts.write_csv(out.gpt_answers_csv)  # rows formatted by the workers
    comparisons = dumped["comparisons"]
    kw = [
        {**{k: v for k, v in r.items() if k != "n"}, **{f"n_{c}": n for c, n in r["n"].items()}}
        for r in comparisons["kruskal_wallis"]
    ]
    write_csv(_typed(kw), out.comparison("kruskal_wallis"))
    for name in ("pairwise", "separation", "style_check"):
        write_csv(_typed(comparisons[name]), out.comparison(name))
    write_csv(_typed(contrast_rows(comparisons["contrasts"])), out.comparison("contrasts"))
    write_csv(_typed(comparisons["contrasts"]["claims"]), out.comparison("contrast_claims"))
    if comparisons["mixed_model"]:
        rows = [
            {**{k: v for k, v in model.items() if k != "effects"}, **effect}
            for model in comparisons["mixed_model"]
            for effect in (model["effects"] or [{}])
        ]
        write_csv(_typed(rows), out.comparison("mixed_model"))
    if evaluation.step_dir.resolve() != folder.resolve():
        for rel in evaluation.step_files:
            (folder / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(evaluation.step_dir / rel, folder / rel)
    if options.figures:
        from mad_data.evaluate.figures import write_figures

        write_figures(out.figures_dir, evaluation.runs, dumped["conditions"], options, evaluation.run_store)
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


def write_steps(steps: pd.DataFrame, folder: Path) -> list[str]:
    """One Parquet file per run that has samples, rows in line order, the same columns and types
    in every file (so a reader can take the first file's schema for all)."""
    written = []
    if steps.empty:
        return written
    steps = steps.astype({c: "float64" for c in _STEP_FLOATS})
    for (condition, run_id), part in steps.groupby(["condition", "run_id"], sort=False):
        rel = step_partition(str(condition), str(run_id))
        write_parquet(part[STEP_PART_COLUMNS].reset_index(drop=True), folder / rel)
        written.append(rel)
    return written


# -- the commit ------------------------------------------------------------------------------------


def run_evaluation(
    runs_dir: str | Path,
    out_dir: str | Path,
    options: EvaluateSection | None = None,
    jobs: int = 1,
    progress: Callable[[str, int], Callable[[], None]] | None = None,
    config_file: Path | None = None,
    executor: Executor | None = None,
    force: bool = False,
) -> EvaluationResult:
    """Score ``runs_dir`` and write ``out_dir`` (replacing it whole, atomically); runs are
    scored through ``executor`` (default: ``jobs`` local processes), outputs written here.
    ``out_dir`` is refused (:func:`mad_data.engine.guard.check_out_folder`) when it is or holds
    an input, lies inside another command's output, or holds files no earlier evaluation wrote
    (those unless ``force``)."""
    options = options or EvaluateSection()
    out = Path(out_dir)
    check_out_folder(out, "evaluate", {"runs folder": Path(runs_dir), "config file": config_file}, force)
    with StagedOutput(out, "evaluation", "evaluating") as commit:
        # each run's per-step part goes into the staging folder as it is scored
        evaluation = evaluate(
            runs_dir,
            options,
            jobs=jobs,
            progress=progress,
            config_file=config_file,
            executor=executor,
            step_dir=commit.staging,
        )
        files = write_outputs(evaluation, commit.staging, options)
        write_marker(commit.staging, "evaluate")  # last: it lists every file of the results
    return EvaluationResult(out, evaluation.summary, files, evaluation.runs)
