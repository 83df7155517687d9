"""``docs/config.md`` from the option models: per section a table of key, type, default and
description, nested tables (channel maps, per-driver exceptions, segmentation) included.

Pure: the models of :class:`mad_data.study_plan.config.Config` in, Markdown out. The page's prose (its
introduction and the notes under some tables) lives here as text; everything else comes from the
fields and their ``Field(description=...)``. Regenerate the page with::

    python -m mad_data.study_plan.config_docs > docs/config.md

``tests/test_config_docs.py`` fails when the page and the models drift apart.
"""

from __future__ import annotations

import re
import sys
import types
from typing import Annotated, Literal, Union, get_args, get_origin

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from mad_data.core.options import MAX_OPTION_CHARS
from mad_data.study_plan.config import Config

HEADER = """# `mad-data.toml`

<!-- Generated from the option models by `python -m mad_data.study_plan.config_docs > docs/config.md`;
edit the fields' descriptions (or the prose in mad_data/study_plan/config_docs.py), not this page. -->
"""

INTRO = """The file sits in the raw folder. Every path in it is relative to that folder and may not leave it
(an absolute path or a `..` that escapes is refused). Unknown keys are errors, so a typo does not
silently fall back to a default. Problems are reported as `error: <file>:<line>: <field>: <message>`.
Tables and arrays nested more than 100 deep are refused (no study needs more, and a deeper file
would exhaust Python's recursion), and so are dotted keys of more than 100 parts and a file over
16 MiB. Values are taken as written: a number is a TOML integer or float, never a string
(`rate_hz = "10"`) or a boolean; floats are finite (`inf` and `nan` are refused); a boolean is
`true` or `false`; every string, table keys and array elements included, is at most
{max_chars:,} characters.

The JSON Schema of the whole file is `schemas/config.schema.json`; it carries the same
descriptions. In the tables below, "none" is an absent key (TOML has no null) and a type
`"a" | "b"` is one of those strings."""

#: hand-written notes printed under a table, keyed by the table's dotted path (a model's own
#: ``doc_note`` class attribute is printed when it has none here)
NOTES = {
    "resample": """The limits (`can.max_*`, `resample.max_samples`, `resample.max_jump_s`) only ever refuse an input;
at their defaults they are not part of the stage digests, so adding them changed no build.""",
    "driver_stats": "Every row of `drivers.csv` says which choice produced it (`stationary` column).",
    "mdsi": "The style rules are explained in [styles.md](styles.md).",
    "evaluate": "Each choice is explained in [evaluate.md](evaluate.md); every run record repeats the ones that produced it.",
    "demos": "Cues, weights and the selection are explained in [demonstrations.md](demonstrations.md).",
}

#: the placeholder of a table keyed by the user (``[can.channels.<channel>]``)
PLACEHOLDERS = {"channels": "<channel>", "drivers": "<driver_id>"}

_TOML_TYPES = {str: "string", int: "integer", float: "float", bool: "boolean"}


def _is_model(tp) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _without_none(tp):
    """``X`` for ``X | None``; ``tp`` itself otherwise."""
    if get_origin(tp) in (Union, types.UnionType):
        args = [a for a in get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return tp


def type_name(tp) -> str:
    """A field's type in TOML words: ``string``, ``"a" | "b"``, ``array of string``, ``table``."""
    origin = get_origin(tp)
    if origin is Annotated:  # a constraint (``Strict(False)``): the type is the first argument
        return type_name(get_args(tp)[0])
    if origin is Literal:
        return " | ".join(f'"{a}"' if isinstance(a, str) else _toml(a) for a in get_args(tp))
    if origin in (Union, types.UnionType):
        return " or ".join(type_name(a) for a in get_args(tp) if a is not type(None))
    if origin in (list, tuple):
        args = [a for a in get_args(tp) if a is not Ellipsis]
        return f"array of {type_name(args[0])}" if args else "array"
    if origin is dict:
        value = get_args(tp)[1]
        return "tables" if _is_model(value) else f"table of {type_name(value)}"
    if _is_model(tp):
        return "table"
    return _TOML_TYPES.get(tp, getattr(tp, "__name__", str(tp)))


def _toml(value) -> str:
    """A default written as it would be in TOML."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + " }" if value else "{}"
    return repr(value)


def default_text(field, path: str) -> str:
    if field.default is PydanticUndefined and field.default_factory is None:
        return "required"
    value = field.get_default(call_default_factory=True)
    if value is None:
        return "none"
    if isinstance(value, BaseModel):
        return f"see `[{path}]`"
    return f"`{_toml(value)}`"


def _md(text: str) -> str:
    """Markdown of a description: reST ````code```` as Markdown code, ``<`` escaped outside code
    (``tab:<name>`` is not an HTML tag), pipes escaped (the text sits in a table cell)."""
    text = re.sub(r"``([^`]+)``", r"`\1`", text)
    pieces = re.split(r"(`[^`]*`)", text)
    text = "".join(p if p.startswith("`") else p.replace("<", "&lt;") for p in pieces)
    return text.replace("|", "\\|")


def _cell(text: str) -> str:
    return _md(" ".join(text.split()))


def _tables(model: type[BaseModel], path: str, seen: dict[type, str]):
    """(dotted path, model) for ``model`` and every table nested in it, depth first."""
    yield path, model
    seen.setdefault(model, path)
    for name, field in model.model_fields.items():
        tp = _without_none(field.annotation)
        if _is_model(tp):
            yield from _tables(tp, f"{path}.{name}", seen)
        elif get_origin(tp) is dict and _is_model(get_args(tp)[1]):
            inner = get_args(tp)[1]
            sub = f"{path}.{name}.{PLACEHOLDERS.get(name, '<key>')}"
            if inner in seen:
                yield sub, seen[inner]
            else:
                yield from _tables(inner, sub, seen)


def _row(name: str, field, path: str) -> str:
    tp = _without_none(field.annotation)
    nested = path + "." + name
    if get_origin(tp) is dict and _is_model(get_args(tp)[1]):
        nested += "." + PLACEHOLDERS.get(name, "<key>")
    kind = type_name(field.annotation)
    return f"| `{name}` | {_cell(kind)} | {_cell(default_text(field, nested))} | {_cell(field.description or '')} |"


def _doc_lead(model: type[BaseModel]) -> str:
    """The model's docstring as paragraphs, or "" when it has none."""
    paragraphs = [" ".join(p.split()) for p in (model.__doc__ or "").strip().split("\n\n")]
    return "\n\n".join(_md(p) for p in paragraphs if p)


def table_markdown(path: str, model, level: int) -> str:
    """One table's heading, lead text, key table and notes."""
    parts = [f"{'#' * level} `[{path}]`", ""]
    if isinstance(model, str):  # a model documented under another path
        parts.append(f"The same keys as `[{model}]`.")
        return "\n".join(parts)
    lead = _doc_lead(model)
    if lead:
        parts += [lead, ""]
    parts += ["| key | type | default | description |", "| --- | --- | --- | --- |"]
    parts += [_row(name, field, path) for name, field in model.model_fields.items()]
    note = NOTES.get(re.sub(r"\.<[^>]+>", "", path)) or getattr(model, "doc_note", None)
    if note:
        parts += ["", note]
    return "\n".join(parts)


def render(config_model: type[BaseModel] = Config) -> str:
    """The whole page for ``config_model``'s sections, in their order."""
    parts = [HEADER, INTRO.format(max_chars=MAX_OPTION_CHARS)]
    seen: dict[type, str] = {}
    for name, field in config_model.model_fields.items():
        section = _without_none(field.annotation)
        head = f"## `[{name}]`"
        if not _doc_lead(section) or field.default is None:  # no docstring, or an optional section
            text = _cell(field.description or "")
            head += f"\n\n{text[:1].upper()}{text[1:]}."
        parts.append(head)
        for path, model in _tables(section, name, seen):
            if path == name:  # the section's own table goes under its heading
                parts.append(table_markdown(path, model, 2).split("\n", 2)[2])
            else:
                parts.append(table_markdown(path, model, 3))
    return "\n\n".join(p.rstrip() for p in parts) + "\n"


def _main() -> None:  # pragma: no cover - exercised by the test through a subprocess
    sys.stdout.write(render())


if __name__ == "__main__":
    _main()
