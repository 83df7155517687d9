"""CAN-Bus ingestion: read a log, decode the mapped signals, resample to a tidy time base."""

from mad_data.can.ingest import ingest_log, telemetry_columns

__all__ = ["ingest_log", "telemetry_columns"]
