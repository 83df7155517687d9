"""The build: the DAG runner (:mod:`~mad_data.build.runner`), the study's stage plan
(:mod:`~mad_data.build.plan`), the executor, the output commit, the output lock (:mod:`~mad_data.build.lock`), the output diff, and
``validate``. The runner, the executor and the commit import no stage.

``from mad_data.build.plan import plan`` is the study's plan (``plan`` and ``validate`` are also
the names of submodules here, so they are not offered from the package itself)."""

from mad_data.core.lazy import lazy_exports

_EXPORTS = {
    **dict.fromkeys(("run_build", "Stage", "BuildResult", "MANIFEST"), "mad_data.build.runner"),
    "diff_outputs": "mad_data.build.diff",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
