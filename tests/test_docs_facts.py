"""The hand-written parts of the docs that state facts of the code: option tables outside
config.md (keys and defaults), the CAN reader signature, the drivers.csv columns and the files of
processed/ in outputs.md, the dask extra's install line."""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import pytest

from mad_data.study_plan.config import Config
from mad_data.study_plan.config_docs import _toml, _without_none

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PROCESSED = ROOT / "processed"


def _option_tables():
    """(page, section, rows) of every ``| key | default | meaning |`` table outside config.md;
    the section is the first `[name]` of the nearest line above that is a heading or ends in ":"."""
    for page in sorted(DOCS.glob("*.md")):
        if page.name in ("config.md", "cli.md"):
            continue
        lines = page.read_text(encoding="utf-8").splitlines()
        for i, line in enumerate(lines):
            if line.startswith("| key | default |"):
                lead = next(x for x in reversed(lines[:i]) if x.startswith("#") or x.rstrip().endswith(":"))
                named = re.findall(r"`\[(\w+)\]`", lead)
                rows = []
                for row in lines[i + 2 :]:
                    if not row.startswith("|"):
                        break
                    rows.append([c.strip() for c in re.split(r"(?<!\\)\|", row)[1:-1]])
                yield page.name, named[0], rows


def _field(model, dotted: str):
    *parents, name = dotted.split(".")
    for parent in parents:
        model = _without_none(model.model_fields[parent].annotation)
    return model.model_fields[name]


def _keys(cell: str) -> list[str]:
    """``segmentation.slashes`, `.numbered_items``` → both dotted keys."""
    keys, prefix = [], ""
    for key in re.findall(r"`([\w.]+)`", cell):
        if key.startswith("."):
            key = prefix + key[1:]
        prefix = key.rsplit(".", 1)[0] + "." if "." in key else ""
        keys.append(key)
    return keys


def _check_table(section: str, rows) -> list[str]:
    model = _without_none(Config.model_fields[section].annotation)
    problems = []
    for cells in rows:
        keys = _keys(cells[0])
        shown = re.findall(r"`([^`]+)`", cells[1])
        for n, key in enumerate(keys):
            try:
                field = _field(model, key)
            except KeyError:
                problems.append(f"[{section}] {key}: no such key")
                continue
            value = field.get_default(call_default_factory=True)
            if not shown:  # "none", or prose ("see above") that names no value
                if cells[1].startswith("none") and value is not None:
                    problems.append(f"[{section}] {key}: the page says none, the default is {_toml(value)}")
                continue
            said = shown[n] if len(shown) == len(keys) else shown[0]
            literal = f"'{value}'" if isinstance(value, str) else None  # a TOML literal string
            if value is None or said not in (_toml(value), literal):
                problems.append(f"[{section}] {key}: the page says {said}, the default is {value!r}")
    return problems


def test_every_option_table_outside_config_md_states_the_real_keys_and_defaults():
    tables = list(_option_tables())
    assert {(page, section) for page, section, _ in tables} >= {
        ("report.md", "dataset"),
        ("report.md", "report"),
        ("evaluate.md", "evaluate"),
        ("humaneval.md", "humaneval"),
        ("demonstrations.md", "demos"),
        ("demonstrations.md", "interviews"),
    }
    problems = [f"{page}: {p}" for page, section, rows in tables for p in _check_table(section, rows)]
    assert problems == []


def test_the_table_check_sees_a_wrong_default():
    rows = [["`license`", '`"cc-by-4.0"`', "licence"], ["`name`", "none", "title"], ["`nope`", "none", "x"]]
    assert _check_table("dataset", rows) == [
        '[dataset] license: the page says "cc-by-4.0", the default is None',
        "[dataset] nope: no such key",
    ]


def test_can_md_states_the_readers_signature():
    from mad_data.can.readers import READERS

    text = (DOCS / "can.md").read_text(encoding="utf-8")
    stated = re.search(r"one signature every format and the\s+dispatcher share, `(\w+)\(([^)]*)\)`", text)
    assert stated is not None
    name, params = stated.group(1), stated.group(2).replace("/, ", "").replace("*, ", "")
    for reader in READERS.values():
        signature = inspect.signature(reader.read)
        assert reader.read.__name__ == name
        shown = ", ".join(
            p.name if p.default is inspect.Parameter.empty else f"{p.name}={_default_name(p.default)}"
            for p in signature.parameters.values()
        )
        assert shown == params, reader.format


def _default_name(value) -> str:
    from mad_data.can.readers.base import DEFAULT_LIMITS

    return "DEFAULT_LIMITS" if value is DEFAULT_LIMITS else repr(value)


def _names_in(text: str) -> set[str]:
    """Every backticked name of a page, ``{a,b}_x`` and ``<factor>`` patterns expanded."""
    names = set()
    for token in re.findall(r"`([^`\s]+)`", text):
        options = [""]
        for literal, group in re.findall(r"([^{]*)(?:\{([^}]*)\})?", token):
            options = [o + literal + g for o in options for g in (group.split(",") if group else [""])]
        names.update(options)
    return names


def test_outputs_md_names_every_drivers_column_and_every_file_of_processed():
    from mad_data.core.records import DriverRow

    text = (DOCS / "outputs.md").read_text(encoding="utf-8")
    names = _names_in(text)
    columns = list(DriverRow.model_fields)
    csv = PROCESSED / "drivers.csv"
    if csv.is_file():  # the bundled build's header: the test columns and MDSI factors too
        columns += csv.read_text(encoding="utf-8").splitlines()[0].split(",")
    missing = [c for c in columns if c not in names and not (c.startswith("mdsi_") and "mdsi_<factor>" in names)]
    assert missing == []
    assert {"label_source", "computed_label", "speed_esd_step_p", "throttle_iqr_outlier"} <= names
    if not PROCESSED.is_dir():
        pytest.skip("no bundled processed/ folder to list")
    files = [p.name for p in PROCESSED.iterdir() if not p.name.startswith(".")]
    assert [
        f for f in files if f not in names and f"{f}/" not in names and not any(n.startswith(f"{f}/") for n in names)
    ] == []


def test_the_dask_extra_is_installed_the_same_way_everywhere():
    from mad_data.cli import EXECUTOR_HELP

    pages = [ROOT / "README.md", *DOCS.glob("*.md")]
    lines = [
        (page.name, line)
        for page in pages
        for line in page.read_text(encoding="utf-8").splitlines()
        if "pip install" in line and "dask" in line and "needs Dask:" not in line  # the error quoted
    ]
    assert lines, "no page says how to install the dask extra"
    assert [(n, line) for n, line in lines if "pip install '.[dask]'" not in line] == []
    assert "pip install '.[dask]'" in EXECUTOR_HELP
