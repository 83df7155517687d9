"""mad-data: turn a naturalistic driving study into demonstrations for LLM driver agents,
and score what those agents do on the study's own metrics."""

__version__ = "0.1.0"

from mad_data.core.lazy import lazy_exports  # noqa: E402

_EXPORTS = {
    **dict.fromkeys(("InputError", "ConfigError"), "mad_data.core.errors"),
    "load_demonstrations": "mad_data.demos.loader",
    **dict.fromkeys(("Config", "load_config"), "mad_data.study_plan.config"),
    "run_build": "mad_data.engine.runner",
    "run_evaluation": "mad_data.evaluate.api",
    "build_report": "mad_data.report.build",
}
__all__ = ["__version__", *sorted(_EXPORTS)]

from mad_data.core import moved as _moved  # noqa: E402

_moved.install()  # the old import paths of moved modules still work
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
