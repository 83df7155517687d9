"""The action mapping's accuracy on hand-labelled real units (``tests/data/labelled_units.jsonl``).

The labels name each unit of the interview spreadsheet by id, cell, span and the sha256 of its
text (the dataset stays where it was published), with the action and a note on the decision.
Splits: ``dev`` (drivers D01–D10, read while the lexicon was written), ``test`` (D17–D22, held
out then) and ``fresh`` (D11–D16, D23, D24, labelled before the lexicon was changed for them and
never used to tune it).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from mad_data.core.errors import InputError
from mad_data.demos.cues import map_action
from mad_data.demos.options import DemosSection

SPLITS = ("dev", "test", "fresh")


@dataclass
class Accuracy:
    right: dict[str, int] = field(default_factory=dict)
    total: dict[str, int] = field(default_factory=dict)
    misses: list[tuple[str, str, str, str]] = field(default_factory=list)  # split, unit id, gold, got

    def figures(self) -> dict[str, tuple[int, int]]:
        order = [s for s in (*SPLITS, "all") if s in self.total] + [s for s in self.total if s not in (*SPLITS, "all")]
        return {split: (self.right.get(split, 0), self.total[split]) for split in order}


def read_labels(path: str | Path) -> list[dict]:
    path = Path(path)
    rows = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError as exc:
            raise InputError(path, f"not a JSON object: {exc.msg}", line=number) from None
    return rows


def measure(xlsx: str | Path, labels: str | Path, options: DemosSection | None = None) -> Accuracy:
    """Map every labelled unit's text and count the hand label's agreement, per split and overall."""
    from mad_data.interviews import read_xlsx

    units = {u.unit_id: u for u in read_xlsx(xlsx)[0]}
    result = Accuracy()
    for number, row in enumerate(read_labels(labels), start=1):
        unit = units.get(row["unit_id"])
        digest = hashlib.sha256(unit.text.encode("utf-8")).hexdigest() if unit else None
        if unit is None or (unit.cell, [unit.span_start, unit.span_end], digest) != (
            row["cell"],
            row["span"],
            row["text_sha256"],
        ):
            raise InputError(
                labels, f"unit {row['unit_id']} moved or changed: segmentation changed under it", line=number
            )
        got = map_action(unit.text_en, unit.text_zh, options, unit.condition).action
        for split in (row["split"], "all"):
            result.total[split] = result.total.get(split, 0) + 1
            result.right[split] = result.right.get(split, 0) + (got == row["action"])
        if got != row["action"]:
            result.misses.append((row["split"], row["unit_id"], row["action"], got))
    return result
