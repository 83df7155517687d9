"""The dataset card (README.md with its YAML header), Croissant metadata and checksums."""

from mad_data.core.lazy import lazy_exports

_EXPORTS = {"DatasetSection": "mad_data.core.options.dataset", "write_dataset_card": "mad_data.dataset.card"}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
