"""The deterministic synthetic sample study that ``mad-data sample`` writes into ``raw/``.

Everything is derived from one seed; regenerating gives identical bytes.
"""

from mad_data.core.lazy import lazy_exports

# the writer and its generators load numpy and the CAN stack: imported on first use
_EXPORTS = {
    **dict.fromkeys(("SEED", "write_sample"), "mad_data.sample.study"),
    **dict.fromkeys(("SampleDriver", "roster"), "mad_data.sample.roster"),
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
