"""The study plan, on top of the stages: :mod:`~mad_data.study_plan.plan` (the study's stages,
what each reads and writes, and their DAG, run by :mod:`mad_data.engine.runner`) and
:mod:`~mad_data.study_plan.validate` (every input checked before a build). Only the CLI imports
it: the stages, the evaluator, the report and the sample use the engine below them.

``from mad_data.study_plan.plan import plan`` is the study's plan (``plan`` and ``validate`` are
also the names of the submodules, so they are not offered from the package itself)."""
