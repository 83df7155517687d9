"""Post-driving interviews → decision processes with provenance.

One reader per format, registered by suffix (the shape of python-can's ``can/io``):

=========  ==========================================================================
``.xlsx``  the interview dataset's spreadsheet layout (:mod:`.xlsx`)
``.txt``   speaker-turn transcripts, the sample study's and real ones (:mod:`.transcript`)
``.jsonl`` units a study already holds in a table (:mod:`.jsonl`)
=========  ==========================================================================

Every reader returns ``(units, warnings)``: :class:`InterviewUnit` records, each with its
source file, sheet and cell or line, and character span, and warnings in words.
"""

from mad_data.core.lazy import lazy_exports

_EXPORTS = {
    **dict.fromkeys(("CONDITIONS", "KEYS", "Condition"), "mad_data.core.driving_conditions"),
    "InterviewUnit": "mad_data.interviews.model",
    **dict.fromkeys(
        ("InterviewOptions", "SegmentationOptions", "interview_options"), "mad_data.core.options.interviews"
    ),
    "read_jsonl": "mad_data.interviews.jsonl",
    "read_transcript": "mad_data.interviews.transcript",
    "read_xlsx": "mad_data.interviews.xlsx",
    **dict.fromkeys(
        ("READERS", "interview_files", "read_interview_file", "read_interviews"), "mad_data.interviews.folder"
    ),
}
# ``segment`` is a function and a submodule: imported here (both are light) so the name is the function
from mad_data.interviews.segment import Segment, segment  # noqa: E402, F401

__all__ = sorted([*_EXPORTS, "Segment", "segment"])
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
