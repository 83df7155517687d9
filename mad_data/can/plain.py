"""Records as plain attributes, for a process that only prints them: a warm ``mad-data ingest``
(:mod:`mad_data.can.single`) would otherwise import pydantic for its report alone, about 0.1 s of
a 0.5 s command. The values are the decoder's own, as the real record would hold them; the real
record (validated) is made when asked for (:meth:`PlainRecord.record`, ``model_dump``)."""

from __future__ import annotations

from typing import Any, ClassVar, TypeVar

_R = TypeVar("_R", bound="PlainRecord")


class PlainRecord:
    """The fields of the :mod:`mad_data.core.records` record named ``record_name``, unvalidated."""

    record_name: ClassVar[str]

    def __init__(self, **fields: Any) -> None:
        self.__dict__.update(fields)

    def record(self):
        """The pydantic record of these fields (validated; nested plain records too)."""
        from mad_data.core import records

        return getattr(records, self.record_name)(**{k: _real(v) for k, v in vars(self).items()})

    def model_dump(self, **options) -> dict:
        return self.record().model_dump(**options)

    def model_copy(self: _R, *, update: dict) -> _R:
        return type(self)(**{**vars(self), **update})


def _real(value):
    if isinstance(value, PlainRecord):
        return value.record()
    if isinstance(value, dict):
        return {k: _real(v) for k, v in value.items()}
    return value


class PlainValueRange(PlainRecord):
    record_name = "ValueRange"


class PlainIngestReport(PlainRecord):
    record_name = "IngestReport"
    warnings: list[str]
