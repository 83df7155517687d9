"""The human-evaluation questionnaires: the data, its readers and the validity filters.

Two questionnaires show participants 30 s clips of the agent's driving. Both start with Part I:
basic information and a partial MDSI (risky and cautious indicators). Questionnaire 1 then ranks
the clips of each group by riskiness (1 = most risky); questionnaire 2 scores each of the eight
clips 0–10 on intelligence, riskiness and human-likeness. Careless answers are removed by a
minimum answering time and trap questions (:func:`validity`).

Inputs (one folder; file names are options, see :class:`HumanEvalSection` and
``docs/humaneval.md``):

``key.csv``           ``item,kind,negative,expected[,text]`` — the indicator key: which Part I
                      items are risky or cautious indicators, which are negatively worded, and
                      the answer each trap question requires
``participants.csv``  ``participant_id,questionnaire,age,gender,licence,answer_time_s`` and one
                      column per key item
``rankings.csv``      ``participant_id,group,clip,rank`` (questionnaire 1)
``scores.csv``        ``participant_id,clip,intelligence,riskiness,human_likeness`` (questionnaire 2)

The analyses are in :mod:`mad_data.survey.humaneval`.
"""

from __future__ import annotations

import io
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mad_data.core.errors import InputError, input_file, read_text
from mad_data.core.files import csv_reader
from mad_data.core.options.survey import CLIPS, HumanEvalSection

SCORES = ("intelligence", "riskiness", "human_likeness")
SCORE_LETTERS = {"riskiness": "R", "human_likeness": "H", "intelligence": "I"}
KINDS = ("risky", "cautious", "trap")
PARTICIPANT_COLUMNS = ("participant_id", "questionnaire", "age", "gender", "licence", "answer_time_s")
RANKING_COLUMNS = ("participant_id", "group", "clip", "rank")
SCORE_COLUMNS = ("participant_id", "clip", *SCORES)

_TRUE = {"1", "yes", "y", "true", "t"}
_FALSE = {"0", "no", "n", "false", "f", ""}
_INT = re.compile(r"[+-]?\d+")


# -- the data ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class KeyItem:
    item: str
    kind: str  # risky, cautious, trap
    negative: bool
    expected: int | None  # traps: the required option
    text: str
    line: int


@dataclass(frozen=True)
class Participant:
    participant_id: str
    questionnaire: int
    age: int | None
    gender: str
    licence: bool
    answer_time_s: float
    answers: dict[str, int | None]
    line: int


@dataclass
class HumanEvalData:
    key: dict[str, KeyItem]
    participants: dict[str, Participant]
    #: (participant, group) → clip → rank
    rankings: dict[tuple[str, str], dict[str, int]]
    #: (participant, clip) → score → value
    scores: dict[tuple[str, str], dict[str, float]]
    files: dict[str, Path] = field(default_factory=dict)  # role → path actually read


def _rows(path: Path, required: tuple[str, ...], optional: tuple[str, ...] = (), extra_ok: bool = False):
    """(header, [(line, row dict)]) of a CSV, checking the header names."""
    input_file(path, "not found", "a CSV file")
    # decoded whole first: an undecodable byte is one error naming its offset and line
    with io.StringIO(read_text(path), newline="") as handle:
        reader = csv_reader(handle, path)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise InputError(path, f"empty file; expected a header {','.join(required)}", line=1) from None
        missing = [c for c in required if c not in header]
        if missing:
            raise InputError(path, f"missing column(s) {', '.join(missing)}; expected {','.join(required)}", line=1)
        twice = sorted({h for h in header if header.count(h) > 1})
        if twice:
            raise InputError(path, f"column(s) {', '.join(twice)} appear twice", line=1)
        if not extra_ok:
            unknown = [h for h in header if h not in required + optional]
            if unknown:
                raise InputError(
                    path,
                    f"unknown column {unknown[0]!r}; expected {','.join(required + optional)}",
                    line=1,
                    field=unknown[0],
                )
        rows = []
        for line, cells in reader.records(len(header)):
            rows.append((line, {h: c.strip() for h, c in zip(header, cells, strict=True)}))
    return header, rows


def _int(path: Path, line: int, name: str, text: str, low: int | None = None, high: int | None = None) -> int:
    if not _INT.fullmatch(text):
        raise InputError(path, f"expected an integer, got {text!r}", line=line, field=name)
    value = int(text)
    if (low is not None and value < low) or (high is not None and value > high):
        raise InputError(path, f"{value} is outside {low}–{high}", line=line, field=name)
    return value


def _float(path: Path, line: int, name: str, text: str, low: float | None = None, high: float | None = None) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(path, f"expected a number, got {text!r}", line=line, field=name) from None
    if not math.isfinite(value):
        raise InputError(path, f"expected a finite number, got {text!r}", line=line, field=name)
    if (low is not None and value < low) or (high is not None and value > high):
        raise InputError(
            path,
            f"{text} is outside {low:g}–{high:g}" if high is not None else f"{text} is below {low:g}",
            line=line,
            field=name,
        )
    return value


def read_key(path: str | Path) -> dict[str, KeyItem]:
    """The indicator key: ``item,kind,negative,expected[,text]``."""
    path = Path(path)
    _, rows = _rows(path, ("item", "kind", "negative", "expected"), ("text",))
    items: dict[str, KeyItem] = {}
    for line, row in rows:
        item = row["item"]
        if not item:
            raise InputError(path, "empty item id", line=line, field="item")
        if item in items:
            raise InputError(path, f"item {item} already on line {items[item].line}", line=line, field="item")
        if item in PARTICIPANT_COLUMNS:
            raise InputError(path, f"item id {item!r} is a participants.csv column name", line=line, field="item")
        kind = row["kind"].lower()
        if kind not in KINDS:
            raise InputError(
                path, f"kind must be one of {', '.join(KINDS)}, got {row['kind']!r}", line=line, field="kind"
            )
        flag = row["negative"].lower()
        if flag not in _TRUE | _FALSE:
            raise InputError(path, f"negative must be 0 or 1, got {row['negative']!r}", line=line, field="negative")
        negative = flag in _TRUE
        expected = None
        if kind == "trap":
            if negative:
                raise InputError(
                    path, "a trap question is not an indicator: negative must be 0", line=line, field="negative"
                )
            if not row["expected"]:
                raise InputError(path, "a trap question needs the option it requires", line=line, field="expected")
            expected = _int(path, line, "expected", row["expected"])
        elif row["expected"]:
            raise InputError(
                path, f"only trap questions have an expected answer ({kind} indicator)", line=line, field="expected"
            )
        items[item] = KeyItem(item, kind, negative, expected, row.get("text", ""), line)
    for kind in ("risky", "cautious"):
        if not any(k.kind == kind for k in items.values()):
            raise InputError(path, f"no {kind} indicator: the style score needs both kinds")
    return items


def read_participants(path: str | Path, key: dict[str, KeyItem], options: HumanEvalSection) -> dict[str, Participant]:
    path = Path(path)
    _, rows = _rows(path, PARTICIPANT_COLUMNS + tuple(key), extra_ok=False)
    participants: dict[str, Participant] = {}
    for line, row in rows:
        pid = row["participant_id"]
        if not pid:
            raise InputError(path, "empty participant id", line=line, field="participant_id")
        if pid in participants:
            raise InputError(
                path, f"participant {pid} already on line {participants[pid].line}", line=line, field="participant_id"
            )
        questionnaire = _int(path, line, "questionnaire", row["questionnaire"], 1, 2)
        age = _int(path, line, "age", row["age"], 0, 130) if row["age"] else None
        licence = row["licence"].lower()
        if licence not in _TRUE | _FALSE:
            raise InputError(path, f"licence must be yes/no or 1/0, got {row['licence']!r}", line=line, field="licence")
        answer_time = _float(path, line, "answer_time_s", row["answer_time_s"], 0.0)
        answers: dict[str, int | None] = {}
        for item, spec in key.items():
            text = row[item]
            if text == "":
                answers[item] = None
            elif spec.kind == "trap":
                answers[item] = _int(path, line, item, text)
            else:
                answers[item] = _int(path, line, item, text, options.scale_min, options.scale_max)
        participants[pid] = Participant(
            pid, questionnaire, age, row["gender"].lower(), licence in _TRUE, answer_time, answers, line
        )
    return participants


def _participant(
    path: Path, line: int, pid: str, participants: dict[str, Participant], questionnaire: int, what: str
) -> Participant:
    found = participants.get(pid)
    if found is None:
        raise InputError(
            path, f"participant {pid!r} is not in the participants file", line=line, field="participant_id"
        )
    if found.questionnaire != questionnaire:
        raise InputError(
            path,
            f"participant {pid} answered questionnaire {found.questionnaire}, which has no {what}",
            line=line,
            field="participant_id",
        )
    return found


def read_rankings(
    path: str | Path, participants: dict[str, Participant], options: HumanEvalSection
) -> dict[tuple[str, str], dict[str, int]]:
    """Questionnaire 1: every (participant, group) a complete ranking 1..k of the group's clips."""
    path = Path(path)
    _, rows = _rows(path, RANKING_COLUMNS)
    rankings: dict[tuple[str, str], dict[str, int]] = {}
    first_line: dict[tuple[str, str], int] = {}
    seen: dict[tuple[str, str, str], int] = {}
    for line, row in rows:
        pid = row["participant_id"]
        _participant(path, line, pid, participants, 1, "rankings")
        group = row["group"].lower()
        if group not in options.groups:
            raise InputError(
                path,
                f"unknown group {row['group']!r}; expected one of {', '.join(options.groups)}",
                line=line,
                field="group",
            )
        clips = options.groups[group]
        clip = row["clip"].upper()
        if clip not in clips:
            raise InputError(
                path, f"clip {row['clip']!r} is not in group {group} ({', '.join(clips)})", line=line, field="clip"
            )
        if (pid, group, clip) in seen:
            raise InputError(
                path,
                f"participant {pid} ranked {clip} in {group} already on line {seen[(pid, group, clip)]}",
                line=line,
                field="clip",
            )
        seen[(pid, group, clip)] = line
        rank = _int(path, line, "rank", row["rank"], 1, len(clips))
        rankings.setdefault((pid, group), {})[clip] = rank
        first_line.setdefault((pid, group), line)
    for (pid, group), ranks in rankings.items():
        clips = options.groups[group]
        line = first_line[(pid, group)]
        missing = [c for c in clips if c not in ranks]
        if missing:
            raise InputError(
                path,
                f"participant {pid}, group {group}: no rank for {', '.join(missing)} "
                f"(a ranking orders all {len(clips)} clips)",
                line=line,
                field="clip",
            )
        if sorted(ranks.values()) != list(range(1, len(clips) + 1)):
            raise InputError(
                path,
                f"participant {pid}, group {group}: ranks {sorted(ranks.values())} are not 1–{len(clips)} each once",
                line=line,
                field="rank",
            )
    return rankings


def read_scores(
    path: str | Path, participants: dict[str, Participant], options: HumanEvalSection
) -> dict[tuple[str, str], dict[str, float]]:
    """Questionnaire 2: a participant scores a clip at most once; scores within the scale."""
    path = Path(path)
    _, rows = _rows(path, SCORE_COLUMNS)
    scores: dict[tuple[str, str], dict[str, float]] = {}
    lines: dict[tuple[str, str], int] = {}
    for line, row in rows:
        pid = row["participant_id"]
        _participant(path, line, pid, participants, 2, "scores")
        clip = row["clip"].upper()
        if clip not in CLIPS:
            raise InputError(
                path, f"unknown clip {row['clip']!r}; expected one of {', '.join(CLIPS)}", line=line, field="clip"
            )
        if (pid, clip) in scores:
            raise InputError(
                path, f"participant {pid} scored {clip} already on line {lines[(pid, clip)]}", line=line, field="clip"
            )
        scores[(pid, clip)] = {s: _float(path, line, s, row[s], options.score_min, options.score_max) for s in SCORES}
        lines[(pid, clip)] = line
    return scores


def read_humaneval(folder: str | Path, options: HumanEvalSection | None = None) -> HumanEvalData:
    """Read and check a human-evaluation folder. The rankings and scores files are optional."""
    options = options or HumanEvalSection()
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(folder, "human-evaluation folder not found")
    files = {"key": folder / options.key, "participants": folder / options.participants}
    inside = folder.resolve()
    for name in (options.key, options.participants, options.rankings, options.scores):
        target = folder / name
        if (target.exists() or target.is_symlink()) and inside not in target.resolve().parents:
            raise InputError(
                target, "leaves the human-evaluation folder (a link or a path out of it); its files must be inside it"
            )
    key = read_key(files["key"])
    participants = read_participants(files["participants"], key, options)
    rankings, scores = {}, {}
    if os.path.lexists(folder / options.rankings):  # present but not a regular file: refused by _rows
        files["rankings"] = folder / options.rankings
        rankings = read_rankings(files["rankings"], participants, options)
    if os.path.lexists(folder / options.scores):
        files["scores"] = folder / options.scores
        scores = read_scores(files["scores"], participants, options)
    if not rankings and not scores:
        raise InputError(folder, f"neither {options.rankings} nor {options.scores} is here: nothing to analyse")
    return HumanEvalData(key, participants, rankings, scores, files)


# -- validity ---------------------------------------------------------------------------------


def validity(data: HumanEvalData, options: HumanEvalSection) -> tuple[set[str], dict]:
    """The valid participants and the counts before and after, per questionnaire and reason."""
    traps = [k for k in data.key.values() if k.kind == "trap"]
    answered_q1 = {pid for pid, _ in data.rankings}
    answered_q2 = {pid for pid, _ in data.scores}
    valid: set[str] = set()
    reasons: dict[str, list[str]] = {}
    for pid, p in sorted(data.participants.items()):
        why = []
        minimum = options.min_answer_time_q1_s if p.questionnaire == 1 else options.min_answer_time_q2_s
        if p.answer_time_s < minimum:
            why.append("too_fast")
        failed = sum(p.answers.get(t.item) != t.expected for t in traps)
        if failed > options.max_trap_failures:
            why.append("trap_failed")
        if options.require_licence and not p.licence:
            why.append("no_licence")
        if pid not in (answered_q1 if p.questionnaire == 1 else answered_q2):
            why.append("no_part_ii")
        if why:
            reasons[pid] = why
        else:
            valid.add(pid)
    counts: dict[str, dict[str, Any]] = {}
    for q in (1, 2):
        members = [pid for pid, p in data.participants.items() if p.questionnaire == q]
        counts[f"questionnaire_{q}"] = {
            "before": len(members),
            "after": sum(pid in valid for pid in members),
            **{
                reason: sum(reason in reasons.get(pid, []) for pid in members)
                for reason in ("too_fast", "trap_failed", "no_licence", "no_part_ii")
            },
        }
    counts["total"] = {k: sum(counts[f"questionnaire_{q}"][k] for q in (1, 2)) for k in counts["questionnaire_1"]}
    counts["removed"] = {pid: why for pid, why in sorted(reasons.items())}
    return valid, counts
