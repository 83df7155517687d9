"""The build's DAG, derived once from what each stage declares it reads and writes.

A stage states its raw inputs (``inputs``, relative to the raw folder), the outputs of other stages
it reads (``upstream``, catalog paths relative to the output folder) and what it writes
(``outputs``, and ``output_dirs`` whose every file is its own). Stage B depends on stage A when B
reads a path A writes; nobody lists the order. :func:`derive` checks the declarations and refuses,
naming the stages, a path two stages write, a path a stage reads that no stage writes, and a cycle;
then it orders the stages with :class:`graphlib.TopologicalSorter`, level by level (a level's
stages depend only on earlier levels, so they may run side by side), each level in the order the
stages were declared.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from graphlib import CycleError, TopologicalSorter

from mad_data.engine.runner import Stage


class PlanError(RuntimeError):
    """The stages' declarations do not make a DAG (a toolkit or extension bug, not a study's)."""


@dataclass(frozen=True)
class Dag:
    #: (producer, consumer) stage names: the consumer reads a path the producer writes
    edges: frozenset[tuple[str, str]]
    #: the stages level by level, in the derived order
    levels: list[list[Stage]]

    @property
    def order(self) -> list[str]:
        """Stage names in the order the build runs them."""
        return [stage.name for level in self.levels for stage in level]


def _writers(stages: Sequence[Stage]) -> tuple[dict[str, str], dict[str, str]]:
    """Each written path and each output folder → the stage writing it; a path two stages write
    (or a file inside another stage's folder) is refused."""
    files: dict[str, str] = {}
    folders: dict[str, str] = {}
    for stage in stages:
        for rel in stage.outputs:
            if rel in files:
                raise PlanError(f"{rel} is written by two stages: {files[rel]} and {stage.name}")
            files[rel] = stage.name
        for folder in stage.output_dirs:
            key = folder.rstrip("/")
            for other, owner in folders.items():
                if key == other or key.startswith(other + "/") or other.startswith(key + "/"):
                    raise PlanError(f"{key}/ is written by two stages: {owner} and {stage.name}")
            folders[key] = stage.name
    for rel, owner in files.items():
        inside = _folder_of(rel, folders)
        if inside is not None and folders[inside] != owner:
            raise PlanError(f"{rel} is written by two stages: {folders[inside]} (all of {inside}/) and {owner}")
    return files, folders


def _folder_of(rel: str, folders: dict[str, str]) -> str | None:
    return next((folder for folder in folders if rel.startswith(folder + "/")), None)


def derive(stages: Sequence[Stage]) -> Dag:
    """The DAG of ``stages`` from their declared reads and writes (see the module)."""
    index: dict[str, int] = {}
    for i, stage in enumerate(stages):
        if stage.name in index:
            raise PlanError(f"two stages are named {stage.name}")
        index[stage.name] = i
    files, folders = _writers(stages)
    graph: dict[str, set[str]] = {}
    for stage in stages:
        producers = graph.setdefault(stage.name, set())
        for rel in stage.upstream:
            producer = files.get(rel)
            if producer is None:
                folder = _folder_of(rel, folders)
                producer = folders[folder] if folder is not None else None
            if producer is None:
                raise PlanError(
                    f"stage {stage.name} reads {rel}, which no stage writes "
                    "(a raw file is declared among its inputs, not its upstream)"
                )
            producers.add(producer)
    sorter = TopologicalSorter(graph)
    try:
        sorter.prepare()
    except CycleError as exc:
        cycle = exc.args[1]  # [a, b, ..., a]: each stage writes what the one after it reads
        raise PlanError(
            "the stages' declared reads and writes make a cycle (each writes what the next reads): " + " → ".join(cycle)
        ) from None
    levels: list[list[Stage]] = []
    while sorter.is_active():
        ready = sorted(sorter.get_ready(), key=index.__getitem__)
        sorter.done(*ready)
        levels.append([stages[index[name]] for name in ready])
    edges = frozenset((producer, consumer) for consumer, producers in graph.items() for producer in producers)
    return Dag(edges=edges, levels=levels)
