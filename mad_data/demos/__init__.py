"""Interview units to demonstrations: options, the action and style-cue lexicon, structuring,
curation, selection, the build stage, the framework's prompt files and the loader."""

from mad_data.core.lazy import lazy_exports

_EXPORTS = {
    "DemosSection": "mad_data.core.options.demos",
    **dict.fromkeys(("load_demonstrations", "ShortTermMemory"), "mad_data.demos.loader"),
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
