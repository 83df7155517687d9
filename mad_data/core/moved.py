"""Modules that moved when the package took one folder per phase: the old import paths keep
working (with a DeprecationWarning naming the new one), so notebooks written against an earlier
release still run."""

from __future__ import annotations

import importlib
import importlib.util
import sys
import warnings
from importlib.machinery import ModuleSpec
from types import ModuleType
from typing import TYPE_CHECKING, cast

if TYPE_CHECKING:
    from importlib.abc import Loader

#: the engine's modules (mad_data/build/ until issue 24)
ENGINE = ("runner", "executor", "commit", "lock", "code", "guard", "diff")

#: the stages whose options modules moved into core/options/ (issue 24)
OPTIONS = ("can", "demos", "dataset", "evaluate", "interviews", "report", "survey")

#: old module → its new home
MOVED = {
    "mad_data.errors": "mad_data.core.errors",
    "mad_data.config": "mad_data.study_plan.config",
    "mad_data.models": "mad_data.core.records",
    "mad_data.outputs": "mad_data.core.writers",
    "mad_data.progress": "mad_data.core.progress",
    "mad_data.study": "mad_data.core.roster",
    "mad_data.pipeline": "mad_data.study_plan.plan",
    "mad_data.executor": "mad_data.engine.executor",
    "mad_data.compare": "mad_data.engine.diff",
    "mad_data.validate": "mad_data.study_plan.validate",
    "mad_data.style": "mad_data.labels",
    "mad_data.memory": "mad_data.demos.loader",
    "mad_data.prompts": "mad_data.demos.prompts",
    "mad_data.demos_stage": "mad_data.demos.stage",
    "mad_data.evaluate.cli": "mad_data.cli",
    # issue 24: build/ was both the top (the plan knows every stage) and a floor under the stages
    # (the runner, executor and commit they use); the machinery is the engine, the plan on top
    "mad_data.build": "mad_data.engine",
    "mad_data.build.plan": "mad_data.study_plan.plan",
    "mad_data.build.validate": "mad_data.study_plan.validate",
    **{f"mad_data.build.{name}": f"mad_data.engine.{name}" for name in ENGINE},
    # issue 24: the ground floor composes the config file, so the schema of its sections (and
    # the vocabularies they validate against) lives there, not in the stages above it
    **{f"mad_data.{stage}.options": f"mad_data.core.options.{stage}" for stage in OPTIONS},
    "mad_data.can.units": "mad_data.core.units",
    "mad_data.evaluate.conditions": "mad_data.core.conditions",
    "mad_data.interviews.conditions": "mad_data.core.driving_conditions",
    # issue 24: the composed config is the study's (on the study floor, above the stages that
    # read one table each); its docs page with it
    "mad_data.core.config_docs": "mad_data.study_plan.config_docs",
}


# the import protocols by their methods, not importlib.abc's classes: importing importlib.abc
# loads importlib.resources (~0.01-0.02 s of every command's start, the package imports this)
class _Alias:
    def __init__(self, new: str):
        self.new = new

    def create_module(self, spec: ModuleSpec) -> ModuleType:
        warnings.warn(f"{spec.name} moved to {self.new}; import it from there", DeprecationWarning, stacklevel=3)
        return importlib.import_module(self.new)

    def exec_module(self, module: ModuleType) -> None:
        return None


class MovedFinder:
    """Finds the old names of moved modules and hands out the new modules under them."""

    def find_spec(self, fullname: str, path: object = None, target: object = None) -> ModuleSpec | None:
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.util.spec_from_loader(fullname, cast("Loader", _Alias(new)))


def install() -> None:
    if not any(isinstance(finder, MovedFinder) for finder in sys.meta_path):
        # first: ``mad_data.build`` is the engine package under its old name, and a path finder
        # would load ``mad_data.build.runner`` from the engine's folder a second time
        sys.meta_path.insert(0, MovedFinder())
