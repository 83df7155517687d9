"""The demonstrations section, from ``processed/demonstrations/*.jsonl`` and ``units.parquet``
when they exist. Tolerant of the records' shape: ``Situation``, ``Reasoning``, ``Action`` and
whatever provenance fields are present (``style``, ``rank``, ``driver_id``, ``condition``,
``chosen_by``, ``provenance.source`` / ``line`` / ``sheet`` / ``cell``)."""

from __future__ import annotations

from pathlib import Path

from mad_data.core.catalog import Processed
from mad_data.core.errors import InputError
from mad_data.core.files import jsonl_objects
from mad_data.core.records import Action
from mad_data.report import figures as fig
from mad_data.report.document import Column, Figure, Formats, Paragraph, Section, Table
from mad_data.report.inputs import Inputs

ACTIONS = [a.value for a in Action]


def has_demonstrations(processed: Path) -> bool:
    folder = Processed(processed).demonstrations_dir
    return folder.is_dir() and (
        any(processed.glob(Processed.DEMONSTRATIONS_GLOB)) or Processed(processed).units_parquet.is_file()
    )


def read_demonstrations(processed: Path, inputs: Inputs) -> list[dict]:
    records = []
    for path in sorted(processed.glob(Processed.DEMONSTRATIONS_GLOB)):
        for number, record in jsonl_objects(path, path.read_text(encoding="utf-8").splitlines()):
            provenance = record.get("provenance") if isinstance(record.get("provenance"), dict) else {}
            action = record.get("Action", record.get("action"))
            where = provenance.get("source") or record.get("source") or ""
            if provenance.get("sheet"):
                where += f"!{provenance['sheet']}" + (f"!{provenance['cell']}" if provenance.get("cell") else "")
            elif provenance.get("line") is not None:
                where += f":{provenance['line']}"
            records.append(
                {
                    "file": path.name,
                    "line": number,
                    "style": str(record.get("style") or path.stem),
                    "rank": record.get("rank") if isinstance(record.get("rank"), int) else None,
                    "driver_id": record.get("driver_id") or provenance.get("driver_id"),
                    "condition": record.get("condition") or provenance.get("condition") or "unknown",
                    "action": str(action) if action is not None else "unknown",
                    "chosen_by": record.get("chosen_by"),
                    "source": where or None,
                    "unit_id": provenance.get("unit_id"),
                }
            )
        inputs.note("processed", processed, path)
    return records


def _units(processed: Path, inputs: Inputs) -> dict | None:
    path = Processed(processed).units_parquet
    if not path.is_file():
        return None
    import pandas as pd

    try:
        table = pd.read_parquet(path)
    except Exception as exc:  # noqa: BLE001 - any unreadable Parquet is bad input
        raise InputError(path, f"not a readable Parquet file: {exc}") from None
    inputs.note("processed", processed, path)
    label = "driver_label" if "driver_label" in table.columns else None
    action = "action" if "action" in table.columns else None
    out: dict = {"units": len(table), "by_label_action": {}}
    if action:
        labels = table[label].fillna("unknown").astype(str) if label else pd.Series(["all"] * len(table))
        actions = table[action].fillna("unmapped").astype(str)
        for lab, act in zip(labels, actions, strict=True):
            out["by_label_action"].setdefault(lab, {}).setdefault(act, 0)
            out["by_label_action"][lab][act] += 1
    return out


REVIEW_SHOWN = 12  # rows per style in the report; the CSV holds them all


def _review(processed: Path, inputs: Inputs) -> dict[str, list[dict]]:
    """The review files (``demonstrations/review_<style>.csv``) that exist, row by row."""
    import csv

    found = {}
    for path in sorted(processed.glob(Processed.REVIEW_GLOB)):
        with open(path, encoding="utf-8", newline="") as handle:
            found[path.stem.removeprefix("review_")] = list(csv.DictReader(handle))
        inputs.note("processed", processed, path)
    return found


def _review_tables(section: Section, review: dict[str, list[dict]]) -> None:
    for style, rows in review.items():
        shown = [r for r in rows if r.get("status") != "out"][:REVIEW_SHOWN]
        section.add(
            Paragraph(
                f"Review ({style}): {sum(r.get('status') != 'out' for r in rows)} acceptable candidates, "
                f"{sum(r.get('status') == 'out' for r in rows)} out; the best {len(shown)} below. "
                f"`{Processed.rel_review(style)}` holds every one with the curation line that would pin, "
                "rewrite or exclude it: copy the line into the curation file (demos.curation) and rebuild."
            )
        )
        section.add(
            Table(
                f"demonstrations_review_{style}",
                f"Ranked {style} candidates: status, quality, flags, and the curation line that would exclude each.",
                [
                    Column("rank", "rank", "text"),
                    Column("status", "status", "text"),
                    Column("unit_id", "unit", "text"),
                    Column("action", "action", "text"),
                    Column("quality", "quality", "text"),
                    Column("flags", "flags", "text"),
                    Column("exclude", "curation line (exclude)", "text"),
                ],
                [
                    [r.get(k, "") for k in ("rank", "status", "unit_id", "action", "quality", "flags", "exclude")]
                    for r in shown
                ],
            )
        )


def demonstrations_section(
    processed: Path, inputs: Inputs, formats: Formats, figures_dir: Path | None, dpi: int
) -> Section:
    records = read_demonstrations(processed, inputs)
    units = _units(processed, inputs)
    review = _review(processed, inputs)
    section = Section("demonstrations", "Demonstrations")
    styles = sorted({r["style"] for r in records})
    per_style = {s: sum(r["style"] == s for r in records) for s in styles}
    text = (
        f"{len(records)} demonstrations chosen: "
        + (", ".join(f"{n} {s}" for s, n in per_style.items()) if records else "none")
        + "."
    )
    if units is not None:
        text += f" {units['units']} decision units read from the interviews (units.parquet)."
    section.add(Paragraph(text))
    counts = {s: {} for s in styles}
    conditions = {s: {} for s in styles}
    for r in records:
        counts[r["style"]][r["action"]] = counts[r["style"]].get(r["action"], 0) + 1
        conditions[r["style"]][r["condition"]] = conditions[r["style"]].get(r["condition"], 0) + 1
    section.numbers = {
        "demonstrations": len(records),
        "per_style": per_style,
        "per_action": counts,
        "per_condition": conditions,
        "units": units,
        "review": {
            s: {"acceptable": sum(r.get("status") != "out" for r in rows), "rows": len(rows)}
            for s, rows in review.items()
        },
    }
    if records:
        actions = ACTIONS + sorted({r["action"] for r in records} - set(ACTIONS))
        style_columns = [Column(s, s, "int") for s in styles]
        section.add(
            Table(
                "demonstrations_actions",
                "Chosen demonstrations per action and style.",
                [Column("action", "action", "text"), *style_columns, Column("total", "total", "int")],
                [
                    [a, *[counts[s].get(a, 0) for s in styles], sum(counts[s].get(a, 0) for s in styles)]
                    for a in actions
                    if any(counts[s].get(a, 0) for s in styles)
                ],
            )
        )
        names = sorted({r["condition"] for r in records})
        section.add(
            Table(
                "demonstrations_conditions",
                "Chosen demonstrations per driving condition and style.",
                [Column("condition", "condition", "text"), *style_columns, Column("total", "total", "int")],
                [
                    [c, *[conditions[s].get(c, 0) for s in styles], sum(conditions[s].get(c, 0) for s in styles)]
                    for c in names
                ],
            )
        )
        ordered = sorted(
            records, key=lambda r: (r["style"], r["rank"] if r["rank"] is not None else 10**9, r["file"], r["line"])
        )
        section.add(
            Table(
                "demonstrations_chosen",
                "The chosen units in prompt order, with where they come from.",
                [
                    Column("style", "style", "text"),
                    Column("rank", "rank", "int"),
                    Column("driver_id", "driver", "text"),
                    Column("condition", "condition", "text"),
                    Column("action", "action", "text"),
                    Column("chosen_by", "chosen by", "text"),
                    Column("source", "source", "text"),
                ],
                [
                    [r["style"], r["rank"], r["driver_id"], r["condition"], r["action"], r["chosen_by"], r["source"]]
                    for r in ordered
                ],
            )
        )
        if figures_dir is not None:
            fig.demonstration_actions(
                figures_dir, counts, [a for a in actions if any(counts[s].get(a) for s in styles)], dpi
            )
            section.add(Figure("demonstrations_actions", "Chosen demonstrations per action (count), per style."))
    if units and units["by_label_action"]:
        labels = sorted(units["by_label_action"])
        found = sorted(
            {a for row in units["by_label_action"].values() for a in row},
            key=lambda a: (ACTIONS.index(a) if a in ACTIONS else len(ACTIONS), a),
        )
        section.add(
            Table(
                "demonstrations_units",
                "All decision units read, per action and the driver's label.",
                [Column("action", "action", "text"), *[Column(lab, lab, "int") for lab in labels]],
                [[a, *[units["by_label_action"][lab].get(a, 0) for lab in labels]] for a in found],
            )
        )
    _review_tables(section, review)
    return section
