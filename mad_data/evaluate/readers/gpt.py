"""``gpt_log*.csv``: the framework's record of every model call, ``time_s,time_r,message,response``
(send and receive datetimes, the prompt, the answer).

A driver answer is JSON with ``Situation``/``Reasoning``/``Action``; a coach answer has
``Evaluation``/``Reason``/``Guideline``/``Integrated Guideline`` (older prompts: ``Suggestion``).
Real answers carry extra lines around the JSON, code fences, curly quotes, trailing commas, or
are not JSON at all. :func:`parse_answer` says which: ``json`` (parsed as is), ``repaired``
(parsed after normalising those), ``failed``.
"""

from __future__ import annotations

import csv
import functools
import json
import json.scanner
import re
from datetime import datetime, timedelta, timezone
from pathlib import Path
from typing import NamedTuple

from mad_data.core.files import MAX_JSON_DEPTH, json_depth
from mad_data.core.records import Action
from mad_data.evaluate.readers import Problems, RunFailure, csv_limit_message, read_text, text_stream

GPT_COLUMNS = ("time_s", "time_r", "message", "response")
ACTIONS = tuple(a.value for a in Action)
_QUOTES = str.maketrans(
    {
        "\u201c": '"',
        "\u201d": '"',
        "\u201e": '"',
        "\u201f": '"',
        "\u2033": '"',
        "\uff02": '"',
        "\u2018": "'",
        "\u2019": "'",
        "\u201a": "'",
        "\u201b": "'",
        "\u2032": "'",
    }
)
_FENCE = re.compile(r"```(?:json)?", re.IGNORECASE)
_TRAILING_COMMA = re.compile(r",\s*([}\]])")


class Answer(NamedTuple):  # a tuple: a frozen dataclass's __init__ cost ~2 µs an answer
    line: int
    latency_s: float | None
    parse: str  # json, repaired, failed
    role: str  # driver, coach, unknown
    action: str | None  # normalised; unknown actions as given
    evaluation: str | None  # good, bad, other
    guideline_chars: int | None  # length of the integrated guideline (coach)
    error: str | None


def parse_answer(text: str, repair: bool = True) -> tuple[str, dict | None, str | None]:
    """(outcome, object, error). The object is the first JSON object of the answer."""
    stripped = text.strip()
    if json_depth(stripped) > MAX_JSON_DEPTH:  # json recurses per level: 1,000 was a RecursionError
        return "failed", None, f"JSON nested more than {MAX_JSON_DEPTH} deep"
    try:
        value, end = _scan(stripped, 0)  # json.loads without its Python wrappers: the same value
        if end == len(stripped) and isinstance(value, dict):
            return "json", value, None
    except (StopIteration, json.JSONDecodeError):
        pass  # json.loads says what is wrong
    try:
        value = json.loads(stripped)
        if isinstance(value, dict):
            return "json", value, None
        error = f"JSON but not an object ({type(value).__name__})"
    except json.JSONDecodeError as exc:
        error = f"not JSON ({exc.msg} at character {exc.pos})"
    if not repair:
        return "failed", None, error
    candidate = _FENCE.sub("", stripped.translate(_QUOTES))
    start, end = candidate.find("{"), candidate.rfind("}")
    if start < 0 or end <= start:
        return (
            "failed",
            None,
            (f"{error}; no complete object to repair" if "{" in candidate else "no JSON object in the answer"),
        )
    candidate = _TRAILING_COMMA.sub(r"\1", candidate[start : end + 1])
    try:
        value = json.loads(candidate, strict=False)
    except json.JSONDecodeError as exc:
        return "failed", None, f"not JSON even after repair ({exc.msg} at character {exc.pos})"
    if not isinstance(value, dict):
        return "failed", None, "JSON but not an object"
    return "repaired", value, None


#: json.loads's own scanner (a stripped text is decoded from 0 to its end, as json.loads does)
_scan = json.scanner.make_scanner(json.JSONDecoder())  # type: ignore[arg-type]  # typeshed types the context as the scanner

_SEPARATORS = re.compile(r"[\s_-]+")


@functools.lru_cache(maxsize=4096)
def _folded(name: str) -> str:
    """A key as compared: without spaces, underscores and hyphens, lower case (cached: answers
    repeat the same few keys)."""
    return _SEPARATORS.sub("", name).lower()


def normalise_action(value) -> str:
    return re.sub(r"[\s-]+", "_", str(value).strip().strip("\"'").lower())


#: the keys ``classify`` reads, as compared (``_folded``)
_ROLE_KEYS = ("action", "evaluation", "integratedguideline", "suggestion")


@functools.lru_cache(maxsize=1024)
def _role_keys(keys: tuple) -> tuple[tuple[str, object], ...]:
    """(folded name, key) of the first key of each role key among ``keys`` (cached by the
    object's keys: the answers of a log repeat the same few sets)."""
    found: dict[str, object] = {}
    for key in keys:
        folded = _folded(key if isinstance(key, str) else str(key))
        if folded in _ROLE_KEYS and folded not in found:
            found[folded] = key
    return tuple(found.items())


def classify(obj: dict) -> tuple[str, str | None, str | None, int | None]:
    """(role, action, evaluation, guideline length) of a parsed answer; each key is the first of
    the object that matches (compared as :func:`_folded` folds it), found in one pass over the object."""
    keys = tuple(obj)
    roles = _role_keys(keys) if len(keys) <= 16 else _role_keys.__wrapped__(keys)
    found = {folded: obj[key] for folded, key in roles}
    action = found.get("action")
    evaluation = found.get("evaluation")
    if action is not None:
        return "driver", normalise_action(action), None, None
    if evaluation is not None:
        word = str(evaluation).strip().lower()
        verdict = "good" if word.startswith("good") else "bad" if word.startswith("bad") else "other"
        guideline = found.get("integratedguideline")
        if guideline is None:
            guideline = found.get("suggestion")
        length = None if guideline is None else len(str(guideline).strip())
        return "coach", None, verdict, length
    return "unknown", None, None, None


_EPOCH = datetime(1970, 1, 1)
_MICROSECOND = timedelta(microseconds=1)


def _time(text: str) -> float | int | None:
    """A time stamp in microseconds: a number of seconds as written (float), or a datetime as an
    exact whole number of microseconds (naive ones from 1970-01-01: only differences are used),
    so that a latency between two datetimes carries no rounding of the epoch's magnitude."""
    value = text.strip()
    if ":" not in value:  # a datetime has one, a number never: no ValueError raised per datetime
        try:
            return float(value) * 1e6
        except ValueError:
            pass
    try:
        moment = datetime.fromisoformat(value)
    except ValueError:
        return None
    if moment.tzinfo is not None:
        moment = moment.astimezone(timezone.utc).replace(tzinfo=None)
    return (moment - _EPOCH) // _MICROSECOND


def read_gpt_log(path: Path, rel: str, repair: bool, problems: Problems, limit: int | None = None) -> list[Answer]:
    text = read_text(path, rel, limit)
    if not text.strip():
        raise RunFailure(rel, "empty gpt log")
    # a gpt log is small (bounded by max_inflated_bytes): a StringIO's C line splitting (the same
    # line ends as iter_lines) takes 0.2 ms where the regex generator takes 0.54 (a 106-line log)
    reader = csv.reader(text_stream(text))
    try:
        header = [h.strip().lower() for h in next(reader)]
    except csv.Error as exc:
        raise RunFailure(rel, csv_limit_message(exc), 1) from None
    missing = [c for c in GPT_COLUMNS if c not in header]
    if missing:
        raise RunFailure(rel, f"header must name {','.join(GPT_COLUMNS)}; missing {','.join(missing)}", 1)
    index = {c: header.index(c) for c in GPT_COLUMNS}
    at_sent, at_received, at_response, width = index["time_s"], index["time_r"], index["response"], len(header)
    answers, previous = [], 1
    try:
        for fields in reader:
            line, previous = previous + 1, reader.line_num
            if not fields or all(not f.strip() for f in fields):
                continue
            if len(fields) != width:
                problems.add(
                    rel, line, "gpt-fields", f"expected {len(header)} fields ({','.join(header)}), got {len(fields)}"
                )
                continue
            sent, received = _time(fields[at_sent]), _time(fields[at_received])
            latency = None
            if sent is None or received is None:
                problems.add(
                    rel,
                    line,
                    "gpt-time",
                    f"time_s/time_r are not datetimes: {fields[index['time_s']]!r}, {fields[index['time_r']]!r}",
                )
            elif received < sent:
                problems.add(
                    rel, line, "gpt-latency", f"answer received {(sent - received) / 1e6:.3f} s before it was sent"
                )
            else:
                latency = (received - sent) / 1e6
            outcome, obj, error = parse_answer(fields[at_response], repair)
            role, action, evaluation, guideline = classify(obj) if obj is not None else ("unknown", None, None, None)
            answers.append(Answer(line, latency, outcome, role, action, evaluation, guideline, error))
    except csv.Error as exc:
        problems.add(rel, reader.line_num, "gpt-csv", f"CSV breaks off here ({exc}); the rest is not read")
    return answers
