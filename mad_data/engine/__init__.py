"""The engine: the machinery that runs a study's stages and knows none of them. The DAG runner
(:mod:`~mad_data.engine.runner`: fingerprints, the manifest, skipping), the code digest
(:mod:`~mad_data.engine.code`), the executor (local processes or Dask), the output commit
(:mod:`~mad_data.engine.commit`), the output lock (:mod:`~mad_data.engine.lock`), the ``--out``
guard and the output diff. It imports only :mod:`mad_data.core`; the study's stages and their
DAG are one floor up, in :mod:`mad_data.study_plan` (this was ``mad_data/build/`` before issue 24,
a name tools skip as build output; the old import paths still work)."""

from mad_data.core.lazy import lazy_exports

_EXPORTS = {
    **dict.fromkeys(("run_build", "Stage", "BuildResult", "MANIFEST"), "mad_data.engine.runner"),
    "diff_outputs": "mad_data.engine.diff",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
