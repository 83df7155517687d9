"""The human-evaluation questionnaires: readers, validity filters and analyses.

Two questionnaires show participants 30 s clips of the agent's driving. Both start with Part I:
basic information and a partial MDSI (risky and cautious indicators). Questionnaire 1 then ranks
the clips of each group by riskiness (1 = most risky); questionnaire 2 scores each of the eight
clips 0–10 on intelligence, riskiness and human-likeness. Careless answers are removed by a
minimum answering time and trap questions.

Inputs (one folder; file names are options, see :class:`HumanEvalSection` and
``docs/humaneval.md``):

``key.csv``           ``item,kind,negative,expected[,text]`` — the indicator key: which Part I
                      items are risky or cautious indicators, which are negatively worded, and
                      the answer each trap question requires
``participants.csv``  ``participant_id,questionnaire,age,gender,licence,answer_time_s`` and one
                      column per key item
``rankings.csv``      ``participant_id,group,clip,rank`` (questionnaire 1)
``scores.csv``        ``participant_id,clip,intelligence,riskiness,human_likeness`` (questionnaire 2)

Everything here is pure except the readers; :func:`analyse` returns plain, JSON-ready data.
Statistics come from ``scipy.stats`` (Friedman, Wilcoxon signed-rank, Pearson); Kendall's W, the
Holm correction, the matched-pairs rank-biserial correlation and the repeated-measures
correlation (Bakdash & Marusich 2017) are a few lines each, written out here and checked against
hand-computed and published values in ``tests/test_humaneval_stats.py``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import stats

from mad_data.core.errors import InputError
from mad_data.core.files import csv_reader
from mad_data.stats import holm, kendalls_w, rank_biserial, rmcorr
from mad_data.survey.options import CLIPS, GROUPS, HumanEvalSection  # noqa: F401 (re-exported)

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
    if not path.is_file():
        raise InputError(path, "not found")
    with open(path, newline="", encoding="utf-8-sig") as handle:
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
                raise InputError(path, f"unknown column {unknown[0]!r}; expected {','.join(required + optional)}",
                                 line=1, field=unknown[0])
        rows = []
        for cells in reader:
            line = reader.line_num
            if not any(c.strip() for c in cells):
                continue
            if len(cells) != len(header):
                raise InputError(path, f"{len(cells)} cells, expected {len(header)}", line=line)
            rows.append((line, {h: c.strip() for h, c in zip(header, cells)}))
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
        raise InputError(path, f"{text} is outside {low:g}–{high:g}" if high is not None else f"{text} is below {low:g}",
                         line=line, field=name)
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
            raise InputError(path, f"kind must be one of {', '.join(KINDS)}, got {row['kind']!r}", line=line, field="kind")
        flag = row["negative"].lower()
        if flag not in _TRUE | _FALSE:
            raise InputError(path, f"negative must be 0 or 1, got {row['negative']!r}", line=line, field="negative")
        negative = flag in _TRUE
        expected = None
        if kind == "trap":
            if negative:
                raise InputError(path, "a trap question is not an indicator: negative must be 0", line=line,
                                 field="negative")
            if not row["expected"]:
                raise InputError(path, "a trap question needs the option it requires", line=line, field="expected")
            expected = _int(path, line, "expected", row["expected"])
        elif row["expected"]:
            raise InputError(path, f"only trap questions have an expected answer ({kind} indicator)", line=line,
                             field="expected")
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
            raise InputError(path, f"participant {pid} already on line {participants[pid].line}", line=line,
                             field="participant_id")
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
        participants[pid] = Participant(pid, questionnaire, age, row["gender"].lower(), licence in _TRUE,
                                        answer_time, answers, line)
    return participants


def _participant(path: Path, line: int, pid: str, participants: dict[str, Participant], questionnaire: int,
                 what: str) -> Participant:
    found = participants.get(pid)
    if found is None:
        raise InputError(path, f"participant {pid!r} is not in the participants file", line=line,
                         field="participant_id")
    if found.questionnaire != questionnaire:
        raise InputError(path, f"participant {pid} answered questionnaire {found.questionnaire}, which has no {what}",
                         line=line, field="participant_id")
    return found


def read_rankings(path: str | Path, participants: dict[str, Participant],
                  options: HumanEvalSection) -> dict[tuple[str, str], dict[str, int]]:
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
            raise InputError(path, f"unknown group {row['group']!r}; expected one of {', '.join(options.groups)}",
                             line=line, field="group")
        clips = options.groups[group]
        clip = row["clip"].upper()
        if clip not in clips:
            raise InputError(path, f"clip {row['clip']!r} is not in group {group} ({', '.join(clips)})", line=line,
                             field="clip")
        if (pid, group, clip) in seen:
            raise InputError(path, f"participant {pid} ranked {clip} in {group} already on line "
                             f"{seen[(pid, group, clip)]}", line=line, field="clip")
        seen[(pid, group, clip)] = line
        rank = _int(path, line, "rank", row["rank"], 1, len(clips))
        rankings.setdefault((pid, group), {})[clip] = rank
        first_line.setdefault((pid, group), line)
    for (pid, group), ranks in rankings.items():
        clips = options.groups[group]
        line = first_line[(pid, group)]
        missing = [c for c in clips if c not in ranks]
        if missing:
            raise InputError(path, f"participant {pid}, group {group}: no rank for {', '.join(missing)} "
                             f"(a ranking orders all {len(clips)} clips)", line=line, field="clip")
        if sorted(ranks.values()) != list(range(1, len(clips) + 1)):
            raise InputError(path, f"participant {pid}, group {group}: ranks {sorted(ranks.values())} are not "
                             f"1–{len(clips)} each once", line=line, field="rank")
    return rankings


def read_scores(path: str | Path, participants: dict[str, Participant],
                options: HumanEvalSection) -> dict[tuple[str, str], dict[str, float]]:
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
            raise InputError(path, f"unknown clip {row['clip']!r}; expected one of {', '.join(CLIPS)}", line=line,
                             field="clip")
        if (pid, clip) in scores:
            raise InputError(path, f"participant {pid} scored {clip} already on line {lines[(pid, clip)]}",
                             line=line, field="clip")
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
            raise InputError(target, "leaves the human-evaluation folder (a link or a path out of it); "
                                     "its files must be inside it")
    key = read_key(files["key"])
    participants = read_participants(files["participants"], key, options)
    rankings, scores = {}, {}
    if (folder / options.rankings).is_file():
        files["rankings"] = folder / options.rankings
        rankings = read_rankings(files["rankings"], participants, options)
    if (folder / options.scores).is_file():
        files["scores"] = folder / options.scores
        scores = read_scores(files["scores"], participants, options)
    if not rankings and not scores:
        raise InputError(folder, f"neither {options.rankings} nor {options.scores} is here: nothing to analyse")
    return HumanEvalData(key, participants, rankings, scores, files)


# -- analysis ----------------------------------------------------------------------------------

def style_score(answers: dict[str, int | None], key: dict[str, KeyItem], options: HumanEvalSection) -> float | None:
    """S = Σ o_risky − Σ o_cautious; a negatively worded indicator's option enters its sum as a
    negative value (``negate``) or reverse-keyed (``reverse``). None if an indicator is unanswered."""
    total = 0.0
    for item, spec in key.items():
        if spec.kind == "trap":
            continue
        value = answers.get(item)
        if value is None:
            return None
        if spec.negative:
            value = -value if options.negative_items == "negate" else options.scale_min + options.scale_max - value
        total += value if spec.kind == "risky" else -value
    return total


def style_category(score: float | None, options: HumanEvalSection) -> str | None:
    if score is None:
        return None
    if score < options.cautious_below:
        return "cautious"
    if score > options.risky_above:
        return "risky"
    return "intermediate"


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
    counts = {}
    for q in (1, 2):
        members = [pid for pid, p in data.participants.items() if p.questionnaire == q]
        counts[f"questionnaire_{q}"] = {
            "before": len(members), "after": sum(pid in valid for pid in members),
            **{reason: sum(reason in reasons.get(pid, []) for pid in members)
               for reason in ("too_fast", "trap_failed", "no_licence", "no_part_ii")},
        }
    counts["total"] = {k: sum(counts[f"questionnaire_{q}"][k] for q in (1, 2)) for k in counts["questionnaire_1"]}
    counts["removed"] = {pid: why for pid, why in sorted(reasons.items())}
    return valid, counts


def _describe(values: list[float]) -> dict:
    array = np.asarray(values, dtype=float)
    if array.size == 0:
        return {"n": 0, "mean": None, "sd": None, "median": None, "min": None, "max": None}
    return {"n": int(array.size), "mean": float(array.mean()),
            "sd": float(array.std(ddof=1)) if array.size > 1 else None,
            "median": float(np.median(array)), "min": float(array.min()), "max": float(array.max())}


def _demographics(participants: list[Participant]) -> dict:
    genders: dict[str, int] = {}
    for p in participants:
        genders[p.gender or "unknown"] = genders.get(p.gender or "unknown", 0) + 1
    n = len(participants)
    ages = [p.age for p in participants if p.age is not None]
    return {"n": n, "gender": {g: {"n": c, "pct": 100.0 * c / n} for g, c in sorted(genders.items())},
            "age": _describe(ages), "licence": sum(p.licence for p in participants)}


def _style_scores(data: HumanEvalData, valid: set[str], options: HumanEvalSection) -> dict:
    rows = []
    for pid in sorted(valid):
        p = data.participants[pid]
        s = style_score(p.answers, data.key, options)
        rows.append({"participant_id": pid, "questionnaire": p.questionnaire, "score": s,
                     "category": style_category(s, options)})
    scored = [r for r in rows if r["score"] is not None]

    def summary(members):
        return {**_describe([r["score"] for r in members]),
                **{c: sum(r["category"] == c for r in members) for c in ("cautious", "intermediate", "risky")}}

    values = [r["score"] for r in scored]
    edges = list(range(math.floor(min(values)) if values else 0, math.ceil(max(values)) + 2 if values else 1))
    return {"participants": rows, "incomplete": len(rows) - len(scored), "all": summary(scored),
            **{f"questionnaire_{q}": summary([r for r in scored if r["questionnaire"] == q]) for q in (1, 2)},
            "histogram": {"edges": edges, "counts": np.histogram(values, bins=edges)[0].tolist() if values else []}}


def _wilcoxon(x: np.ndarray, y: np.ndarray, options: HumanEvalSection) -> tuple[float | None, float | None]:
    d = x - y
    if options.wilcoxon_zero_method == "wilcox" and not np.any(d != 0):
        return None, None
    result = stats.wilcoxon(x, y, zero_method=options.wilcoxon_zero_method, correction=options.wilcoxon_correction,
                            method=options.wilcoxon_method)
    statistic, p = float(result.statistic), float(result.pvalue)
    return statistic, (p if math.isfinite(p) else None)


def analyse_group(name: str, clips: list[str], rankings: dict[tuple[str, str], dict[str, int]], valid: set[str],
                  options: HumanEvalSection) -> dict:
    """Rank frequencies, Friedman with Kendall's W, pairwise Wilcoxon signed-rank (paired by
    participant; Holm is applied by :func:`analyse`)."""
    k = len(clips)
    by_participant = {pid: ranks for (pid, group), ranks in sorted(rankings.items()) if group == name and pid in valid}
    participants = sorted(by_participant)
    n = len(participants)
    matrix = np.array([[by_participant[pid][c] for c in clips] for pid in participants], dtype=float).reshape(n, k)
    frequencies = []
    for j, clip in enumerate(clips):
        counts = [int((matrix[:, j] == r).sum()) for r in range(1, k + 1)]
        frequencies.append({"clip": clip, "counts": counts,
                            "pct": [100.0 * c / n if n else None for c in counts],
                            "mean_rank": float(matrix[:, j].mean()) if n else None,
                            "median_rank": float(np.median(matrix[:, j])) if n else None})
    friedman = {"n": n, "k": k, "statistic": None, "df": k - 1, "p_value": None, "kendalls_w": None, "note": None}
    if k < 3:
        friedman["note"] = "Friedman needs three or more clips"
    elif n < 2:
        friedman["note"] = "fewer than two participants"
    else:
        result = stats.friedmanchisquare(*[matrix[:, j] for j in range(k)])
        chi2 = float(result.statistic)
        if math.isfinite(chi2):
            friedman.update(statistic=chi2, p_value=float(result.pvalue), kendalls_w=kendalls_w(chi2, n, k))
        else:
            friedman["note"] = "every participant gave the same ranking"
    pairs = []
    for i in range(k):
        for j in range(i + 1, k):
            a, b = clips[i], clips[j]
            # paired explicitly by participant id, never by row position
            x = np.array([by_participant[pid][a] for pid in participants], dtype=float)
            y = np.array([by_participant[pid][b] for pid in participants], dtype=float)
            statistic, p = _wilcoxon(x, y, options) if n else (None, None)
            mean_a, mean_b = (float(x.mean()), float(y.mean())) if n else (None, None)
            more = None if not n or mean_a == mean_b else (a if mean_a < mean_b else b)
            pairs.append({"group": name, "a": a, "b": b, "n": n, "mean_rank_a": mean_a, "mean_rank_b": mean_b,
                          "statistic": statistic, "p_value": p, "p_holm": None,
                          "rank_biserial": rank_biserial(x - y) if n else None, "more_risky": more,
                          "significant": None})
    return {"group": name, "clips": clips, "n": n, "frequencies": frequencies, "friedman": friedman, "pairwise": pairs}


def _correlations(scores: dict[tuple[str, str], dict[str, float]], valid: set[str], options: HumanEvalSection) -> dict:
    rows = [(pid, clip, values) for (pid, clip), values in sorted(scores.items()) if pid in valid]
    subjects = [pid for pid, _, _ in rows]
    columns = {s: np.array([v[s] for _, _, v in rows], dtype=float) for s in SCORES}
    order = ("riskiness", "human_likeness", "intelligence")
    pairs = []
    for i in range(3):
        for j in range(i + 1, 3):
            a, b = order[i], order[j]
            x, y = columns[a], columns[b]
            entry = {"a": a, "b": b, "n": len(rows), "pearson_r": None, "pearson_p": None, "pearson_ci_low": None,
                     "pearson_ci_high": None}
            if len(rows) >= 3 and np.ptp(x) > 0 and np.ptp(y) > 0:
                result = stats.pearsonr(x, y)
                ci = result.confidence_interval(confidence_level=options.confidence)
                entry.update(pearson_r=float(result.statistic), pearson_p=float(result.pvalue),
                             pearson_ci_low=float(ci.low), pearson_ci_high=float(ci.high))
            rm = rmcorr(subjects, x, y, options.confidence)
            entry.update(rmcorr_r=rm.r, rmcorr_df=rm.df, rmcorr_p=rm.p_value, rmcorr_ci_low=rm.ci_low,
                         rmcorr_ci_high=rm.ci_high, rmcorr_participants=rm.n_participants)
            pairs.append(entry)
    per_clip = []
    for clip in CLIPS:
        members = [v for _, c, v in rows if c == clip]
        if members:
            per_clip.append({"clip": clip, "n": len(members),
                             **{f"{s}_mean": float(np.mean([m[s] for m in members])) for s in SCORES},
                             **{f"{s}_sd": float(np.std([m[s] for m in members], ddof=1)) if len(members) > 1 else None
                                for s in SCORES}})
    return {"ratings": len(rows), "participants": len(set(subjects)), "pairs": pairs, "per_clip": per_clip}


def analyse(data: HumanEvalData, options: HumanEvalSection | None = None) -> dict:
    """Everything the report shows about the human evaluation, as JSON-ready data."""
    options = options or HumanEvalSection()
    valid, counts = validity(data, options)
    valid_participants = [data.participants[pid] for pid in sorted(valid)]
    result: dict = {
        "options": options.model_dump(mode="json"),
        "key": {"risky": sorted(k.item for k in data.key.values() if k.kind == "risky"),
                "cautious": sorted(k.item for k in data.key.values() if k.kind == "cautious"),
                "negative": sorted(k.item for k in data.key.values() if k.negative),
                "traps": sorted(k.item for k in data.key.values() if k.kind == "trap")},
        "validity": counts,
        "demographics": {f"questionnaire_{q}": _demographics([p for p in valid_participants if p.questionnaire == q])
                         for q in (1, 2)} | {"all": _demographics(valid_participants)},
        "style_score": _style_scores(data, valid, options),
        "groups": [], "scores": None,
    }
    if data.rankings:
        groups = [analyse_group(name, clips, data.rankings, valid, options) for name, clips in options.groups.items()]
        scopes = [[p for g in groups for p in g["pairwise"]]] if options.holm_scope == "all" else \
            [g["pairwise"] for g in groups]
        for pairs in scopes:
            for pair, adjusted in zip(pairs, holm([p["p_value"] for p in pairs])):
                pair["p_holm"] = adjusted
                pair["significant"] = None if adjusted is None else adjusted < options.alpha
        result["groups"] = groups
    if data.scores:
        result["scores"] = _correlations(data.scores, valid, options)
    return result
