"""The action mapping's accuracy on hand-labelled real units (``tests/data/labelled_units.jsonl``).

The labels name each unit of the interview spreadsheet by id, cell, span and the sha256 of its
text (the dataset stays where it was published), with the action and a note on the decision.
Splits: ``dev`` (drivers D01–D10, read while the lexicon was written), ``test`` (D17–D22, held
out then) and ``fresh`` (D11–D16, D23, D24, labelled before the lexicon was changed for them and
never used to tune it). ``tests/data/labelled_transcript_units.jsonl`` holds the split
``transcripts``: every unit of the three real interview transcripts (drivers P04, P10, P12, a
related study) that describes a driving decision of the driver's own, located by file, line and
span; it was labelled after the lexicon was last tuned for issue 16, and issue 22 tuned the
clause analysis (negation, subject, one decisive act) on it and on ``dev``; its English sentence
rules and the confidence calibration were then tuned on ``test``, ``fresh`` and ``transcripts``
too, so no split of the English units is held out any more.
``tests/data/labelled_units_zh.jsonl`` holds the split ``zh``: 150 Chinese-only units of the
"Original Interview ver." and "Supplementary ver." sheets (all 24 drivers), labelled before the
mapper was run on them, none of them a blind held-out unit or a near copy of one's text.
Baseline before the Chinese reading was tuned on it (issue 22): zh 126 / 150 (84.0 %), of the
zh units mapped at or above ``demos.min_confidence`` 37 / 45 (82.2 %); after: 139 / 150 (92.7 %), confident
42 / 43 (97.7 %). Then tuned by linguistic class on it and on the second reader's blind set (157 units, kept
outside the repository), both now tuning sets: zh 147 / 150 (98.0 %), confident 44 / 44; blind 122 → 141 / 157
(89.8 %), confident 90 / 103 → 97 / 98; the held-out figure is a third set's.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from mad_data.core.errors import InputError
from mad_data.core.options.demos import DemosSection
from mad_data.demos.cues import map_action
from mad_data.demos.lexicon import UNMAPPED

SPLITS = ("dev", "test", "fresh", "zh", "transcripts")


@dataclass
class Accuracy:
    right: dict[str, int] = field(default_factory=dict)
    total: dict[str, int] = field(default_factory=dict)
    misses: list[tuple[str, str, str, str]] = field(default_factory=list)  # split, unit id, gold, got
    #: the units mapped at or above ``demos.min_confidence`` (those chosen automatically): right, total
    confident: list[int] = field(default_factory=lambda: [0, 0])
    #: the same per split
    confident_by_split: dict[str, list[int]] = field(default_factory=dict)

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


def labelled(units: dict, labels: str | Path, where: str) -> list[tuple[dict, object]]:
    """Each label row with the unit it names; ``where`` names the label's location field (``cell``
    for the spreadsheet, ``line`` for transcripts). A unit gone, moved or changed raises InputError."""
    pairs = []
    for number, row in enumerate(read_labels(labels), start=1):
        unit = units.get(row["unit_id"])
        digest = hashlib.sha256(unit.text.encode("utf-8")).hexdigest() if unit else None
        if unit is None or (getattr(unit, where), [unit.span_start, unit.span_end], digest) != (
            row[where],
            row["span"],
            row["text_sha256"],
        ):
            raise InputError(
                labels, f"unit {row['unit_id']} moved or changed: segmentation changed under it", line=number
            )
        pairs.append((row, unit))
    return pairs


def spreadsheet_labelled(xlsx: str | Path, labels: str | Path, *more: str | Path) -> list[tuple[dict, object]]:
    """The spreadsheet's labelled units, each with its label row (of ``labels`` and then of each
    further label file: the spreadsheet is read once)."""
    from mad_data.interviews import read_xlsx

    units = {u.unit_id: u for u in read_xlsx(xlsx)[0]}
    return [pair for path in (labels, *more) for pair in labelled(units, path, "cell")]


def _score(pairs: list[tuple[dict, object]], options: DemosSection | None, result: Accuracy) -> Accuracy:
    """Map every labelled unit's text and count the agreement with its hand label."""
    for row, unit in pairs:
        mapping = map_action(unit.text_en, unit.text_zh, options, unit.condition)
        got = mapping.action
        if got != UNMAPPED and mapping.confidence >= (options or DemosSection()).min_confidence:
            result.confident[0] += got == row["action"]
            result.confident[1] += 1
            by_split = result.confident_by_split.setdefault(row["split"], [0, 0])
            by_split[0] += got == row["action"]
            by_split[1] += 1
        for split in (row["split"], "all"):
            result.total[split] = result.total.get(split, 0) + 1
            result.right[split] = result.right.get(split, 0) + (got == row["action"])
        if got != row["action"]:
            result.misses.append((row["split"], row["unit_id"], row["action"], got))
    return result


def measure(
    xlsx: str | Path,
    labels: str | Path,
    options: DemosSection | None = None,
    transcripts: str | Path | None = None,
    transcript_labels: str | Path | None = None,
    zh_labels: str | Path | None = None,
    heldout_labels: str | Path | None = None,
) -> Accuracy:
    """The hand labels' agreement per split and overall (``all``): the spreadsheet's units
    (``labels``, and ``zh_labels``: the Chinese-only units of split ``zh``; ``heldout_labels``: the
    Chinese-only units of split ``zh-heldout``, never tuned on) and, given a folder of transcripts
    and their labels, the ``transcripts`` split."""
    more = tuple(path for path in (zh_labels, heldout_labels) if path is not None)
    result = _score(spreadsheet_labelled(xlsx, labels, *more), options, Accuracy())
    if transcripts is not None and transcript_labels is not None:
        _score(labelled(transcript_units(transcripts), transcript_labels, "line"), options, result)
    return result


def transcript_units(folder: str | Path) -> dict:
    """Every unit of the ``.txt`` transcripts in ``folder``, by unit id."""
    from mad_data.interviews.transcript import read_transcript

    return {u.unit_id: u for path in sorted(Path(folder).glob("*.txt")) for u in read_transcript(path)[0]}
