"""MDSI scoring: a key that is data, factor means after reverse keying, a self-reported style.

The Multidimensional Driving Style Inventory is answered on a 6-point scale (1 = not at all,
6 = very much). A factor's score is the mean of its answered items, a reverse-keyed item entering
as ``7 - x``. The official items and their assignment to factors come with the licensed
questionnaire, so the toolkit ships the key *format* and its validation, not a key: a study
brings its own ``item,factor,reverse`` file.

Two factor structures are known: the 8-factor MDSI (dissociative, anxious, risky, angry,
high-velocity, distress-reduction, patient, careful) and the 4-factor version (reckless and
careless, anxious, angry and hostile, patient and careful). A key uses one of them.
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from mad_data.core.errors import InputError, input_file, read_text
from mad_data.core.files import csv_reader

FACTORS_8 = ("dissociative", "anxious", "risky", "angry", "high-velocity", "distress-reduction", "patient", "careful")
FACTORS_4 = ("reckless-careless", "anxious", "angry-hostile", "patient-careful")

#: which factors make the two merged styles, per structure
STYLE_FACTORS = {
    "8-factor": {"risky": ("risky", "high-velocity"), "cautious": ("patient", "careful")},
    "4-factor": {"risky": ("reckless-careless",), "cautious": ("patient-careful",)},
}

_ALIASES = {
    "highvelocity": "high-velocity",
    "distressreduction": "distress-reduction",
    "recklessandcareless": "reckless-careless",
    "recklesscareless": "reckless-careless",
    "angryandhostile": "angry-hostile",
    "angryhostile": "angry-hostile",
    "patientandcareful": "patient-careful",
    "patientcareful": "patient-careful",
}
_TRUE = {"1", "true", "yes", "y", "r", "reverse", "reversed"}
_FALSE = {"0", "false", "no", "n", ""}


def canonical_factor(name: str) -> str:
    """``High velocity``, ``high_velocity`` and ``high-velocity`` are one factor."""
    squashed = re.sub(r"[\s_\-&/]+", "", name.strip().lower())
    if squashed in _ALIASES:
        return _ALIASES[squashed]
    for known in FACTORS_8 + FACTORS_4:
        if squashed == known.replace("-", ""):
            return known
    return name.strip().lower()


@dataclass(frozen=True)
class MdsiKey:
    """item → (factor, reverse_keyed), and which factor structure the key uses."""

    items: dict[str, tuple[str, bool]]
    structure: str  # "8-factor" or "4-factor"
    source: str = ""

    def factors(self) -> tuple[str, ...]:
        order = FACTORS_8 if self.structure == "8-factor" else FACTORS_4
        used = {factor for factor, _ in self.items.values()}
        return tuple(f for f in order if f in used)

    def items_of(self, factor: str) -> list[str]:
        return sorted(item for item, (f, _) in self.items.items() if f == factor)


def read_key(path: str | Path) -> MdsiKey:
    """Read and check a scoring key: every item in exactly one factor, known factor names."""
    path = Path(path)
    input_file(path, "MDSI key not found", "a CSV file")
    items: dict[str, tuple[str, bool]] = {}
    lines: dict[str, int] = {}
    with io.StringIO(read_text(path), newline="") as handle:
        reader = csv_reader(handle, path, dict_rows=True)
        header = [h.strip().lower() for h in (reader.fieldnames or [])]
        if header[:2] != ["item", "factor"] or (len(header) > 2 and header[2] != "reverse"):
            raise InputError(
                path, f"header must be item,factor,reverse; got {','.join(reader.fieldnames or [])}", line=1
            )
        reader.fieldnames = header
        for row in reader:
            line = reader.first_line
            item = (row.get("item") or "").strip()
            if not item:
                raise InputError(path, "empty item id", line=line, field="item")
            factor = canonical_factor(row.get("factor") or "")
            if factor not in FACTORS_8 + FACTORS_4:
                raise InputError(
                    path,
                    f"unknown factor {row.get('factor')!r}; expected one of "
                    f"{', '.join(FACTORS_8)} (8-factor) or {', '.join(FACTORS_4)} (4-factor)",
                    line=line,
                    field="factor",
                )
            flag = (row.get("reverse") or "").strip().lower()
            if flag not in _TRUE | _FALSE:
                raise InputError(path, f"reverse must be 0 or 1, got {flag!r}", line=line, field="reverse")
            if item in items:
                raise InputError(
                    path,
                    f"item {item} is already in factor {items[item][0]} (line {lines[item]}); "
                    "every item belongs to exactly one factor",
                    line=line,
                    field="item",
                )
            items[item], lines[item] = (factor, flag in _TRUE), line
    if not items:
        raise InputError(path, "the key lists no items", line=1)
    used = {factor for factor, _ in items.values()}
    only_8 = used - set(FACTORS_4)
    only_4 = used - set(FACTORS_8)
    if only_8 and only_4:
        raise InputError(
            path, f"mixes 8-factor ({', '.join(sorted(only_8))}) and 4-factor ({', '.join(sorted(only_4))}) factors"
        )
    structure = "4-factor" if only_4 else "8-factor"
    for style, factors in STYLE_FACTORS[structure].items():
        if not any(f in used for f in factors):
            raise InputError(path, f"no item of {' or '.join(factors)}: the {style} style cannot be scored")
    return MdsiKey(items=items, structure=structure, source=str(path))


@dataclass(frozen=True)
class Answers:
    """driver → item → answer (None where unanswered), with the line each driver came from."""

    rows: dict[str, dict[str, int | None]]
    lines: dict[str, int]
    source: str


def read_answers(path: str | Path, key: MdsiKey) -> Answers:
    """Read answers, one row per driver: integers 1–6, empty for unanswered."""
    path = Path(path)
    input_file(path, "MDSI answers not found", "a CSV file")
    rows: dict[str, dict[str, int | None]] = {}
    lines: dict[str, int] = {}
    with io.StringIO(read_text(path), newline="") as handle:
        reader = csv_reader(handle, path)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise InputError(path, "empty file; expected a header driver_id,<item>,...", line=1) from None
        if not header or header[0] != "driver_id":
            raise InputError(path, "first column must be driver_id", line=1, field=header[0] if header else None)
        items = header[1:]
        for item in items:
            if item not in key.items:
                raise InputError(path, f"item {item!r} is not in the MDSI key {key.source}", line=1, field=item)
        if len(set(items)) != len(items):
            twice = sorted({i for i in items if items.count(i) > 1})
            raise InputError(path, f"item column(s) {twice} appear twice", line=1)
        missing = sorted(set(key.items) - set(items))
        if missing:
            raise InputError(path, f"no column for key item(s) {missing}", line=1)
        for line, cells in reader.records(len(header)):
            driver = cells[0].strip()
            if driver in rows:
                raise InputError(
                    path, f"driver {driver} already answered on line {lines[driver]}", line=line, field="driver_id"
                )
            row: dict[str, int | None] = {}
            for item, cell in zip(items, cells[1:], strict=True):
                text = cell.strip()
                if text == "":
                    row[item] = None
                    continue
                if not re.fullmatch(r"[1-6]", text):
                    raise InputError(
                        path, f"driver {driver}: answer {text!r} is not an integer 1–6", line=line, field=item
                    )
                row[item] = int(text)
            rows[driver], lines[driver] = row, line
    return Answers(rows=rows, lines=lines, source=str(path))


@dataclass
class DriverScores:
    factors: dict[str, float | None]
    answered: dict[str, int]
    risky: float | None  # mean of the risky-style factors
    cautious: float | None  # mean of the cautious-style factors
    style: str  # risky, cautious, none
    warnings: list[str] = field(default_factory=list)


def score_driver(
    driver: str,
    row: dict[str, int | None],
    key: MdsiKey,
    min_answered: float,
    rule: str = "threshold",
    threshold: float = 4.0,
) -> DriverScores:
    """Factor scores and the self-reported style of one driver.

    A factor with fewer than ``min_answered`` (a fraction) of its items answered is missing.
    Style rules: ``threshold`` — risky when the mean of the risky-style factors is at least
    ``threshold`` and above the mean of the cautious-style factors, cautious symmetrically;
    ``dominant`` — the style of the driver's highest factor, if it is one of the style factors."""
    factors: dict[str, float | None] = {}
    answered: dict[str, int] = {}
    warnings = []
    for factor in key.factors():
        items = key.items_of(factor)
        values = [7 - row[i] if key.items[i][1] else row[i] for i in items if row.get(i) is not None]
        answered[factor] = len(values)
        if len(values) < math.ceil(min_answered * len(items)) or not values:
            factors[factor] = None
            warnings.append(
                f"driver {driver}: MDSI factor {factor} has {len(values)} of {len(items)} items "
                f"answered (needs {math.ceil(min_answered * len(items))}); factor missing"
            )
        else:
            factors[factor] = sum(values) / len(values)
    groups = STYLE_FACTORS[key.structure]

    def group_mean(style: str) -> float | None:
        values = [factors[f] for f in groups[style] if f in factors]
        if not values or any(v is None for v in values):
            return None
        return sum(values) / len(values)

    risky, cautious = group_mean("risky"), group_mean("cautious")
    style = "none"
    if rule == "threshold":
        if risky is not None and risky >= threshold and (cautious is None or risky > cautious):
            style = "risky"
        elif cautious is not None and cautious >= threshold and (risky is None or cautious > risky):
            style = "cautious"
    elif rule == "dominant":
        present = {f: v for f, v in factors.items() if v is not None}
        if present:
            top = max(present.values())
            leaders = {f for f, v in present.items() if v == top}
            for name, members in groups.items():
                if leaders <= set(members):
                    style = name
    else:
        raise ValueError(f"unknown MDSI style rule {rule!r}")
    return DriverScores(factors, answered, risky, cautious, style, warnings)


def study_mdsi(raw: Path, config, driver_ids: set[str] | None):
    """The study's MDSI key and every answering driver's scores, checked against the roster:
    answers from a driver the roster does not list are an error (naming the line); ``None``: the
    roster itself is unreadable (an error of its own), so nothing is checked against it."""
    key = read_key(raw / config.mdsi.key)
    answers = read_answers(raw / config.mdsi.answers, key)
    for driver, line in sorted(answers.lines.items(), key=lambda x: x[1]):
        if driver_ids is not None and driver not in driver_ids:
            raise InputError(
                raw / config.mdsi.answers,
                f"driver {driver} answered the MDSI but is not in {config.study.drivers}",
                line=line,
                field="driver_id",
            )
    options = config.mdsi
    scores = {
        d: score_driver(d, row, key, options.min_answered, options.style_rule, options.style_threshold)
        for d, row in answers.rows.items()
    }
    return key, scores
