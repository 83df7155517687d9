"""CAN-Bus logs: one reader per format, the signal database, decoding and resampling."""

from mad_data.core.lazy import lazy_exports

_EXPORTS = {"ingest_log": "mad_data.can.ingest", "telemetry_columns": "mad_data.can.telemetry"}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
