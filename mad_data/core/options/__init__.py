"""The one model configuration every options table of ``mad-data.toml`` shares.

A TOML value is taken as written, never coerced: ``rate_hz = "10"`` or ``rate_hz = true`` is a
string or a boolean where a number is expected, and refused (pydantic's lax mode would read both
as numbers). Floats must be finite (``inf`` and ``nan`` are valid TOML but no option means them),
and every string, a table key or an array element included, is at most
:data:`MAX_OPTION_CHARS` characters: an option is a name, a path or a sentence, and a 100 MB study
name would otherwise be copied into every output that names the study.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

#: the longest string any option may be, in characters (a dataset description or a BibTeX
#: citation is a few thousand; paths are at most 4,096 bytes on Linux)
MAX_OPTION_CHARS = 10_000

#: the shared model configuration: unknown keys refused, frozen, strict types (an integer is still
#: accepted where a float is expected), finite floats, bounded strings
OPTIONS_CONFIG = ConfigDict(
    extra="forbid", frozen=True, strict=True, allow_inf_nan=False, str_max_length=MAX_OPTION_CHARS
)


class OptionsModel(BaseModel):
    """Base of every options table; an array option (a TOML array arrives as a list) declares its
    field ``Field(strict=False)`` so that a list may fill a tuple, its elements still strict."""

    model_config = OPTIONS_CONFIG
