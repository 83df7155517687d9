"""The framework's prompt files: render them from templates, inject demonstrations into them,
extract the demonstrations they hold.

A prompt file is text in ``[PART n] TITLE`` sections. Two kinds:

* **driver** prompts hold their demonstrations in the ``EXAMPLE`` section, one
  ``{"Situation": …, "Reasoning": …, "Action": …}`` per line; a not-aligned driver prompt has no
  such section (its ``FORMAT`` section comes one number earlier);
* **coach** prompts hold them as ``Good example (NN): {…}`` lines in their ``CRITERIA`` section; a
  not-aligned coach prompt has no such section.

:func:`inject` replaces only the demonstration lines and leaves every other byte as it was,
keeping the file's own habits (line ends, a comma after each line or after all but the last).
Into a prompt without a demonstration section it inserts one — a driver's before the FORMAT
section, a coach's before the COACH TASK section — and renumbers the sections after it; for the
``not-aligned`` style it removes the section and renumbers. Re-injecting a well-formed file's own
demonstrations gives back its exact bytes.

:func:`extract` reads the demonstrations of a prompt file, tolerating what real files do (curly
quotes, a missing closing quote, a space before a comma, trailing commas) and saying what it
repaired.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from mad_data.core.catalog import Processed
from mad_data.core.errors import InputError
from mad_data.core.files import MAX_JSON_DEPTH, json_depth
from mad_data.core.records import Action, MemoryUnit
from mad_data.demos.answers import example_answers

STYLES = ("cautious", "risky", "not-aligned")
KINDS = ("driver", "coach")
HEADER = re.compile(r"^\[PART (\d+)\][ \t]*(.*?)[ \t]*$")
GOOD = re.compile(r"^Good example \((\d+)\):[ \t]?")
PLACEHOLDERS = {"driver": "{{demonstrations}}", "coach": "{{good_examples}}"}
#: the heading and first sentence of an inserted coach section (the project's own words)
COACH_SECTION_TITLE = "CRITERIA"
COACH_SECTION_INTRO = (
    "The good examples below show how the drivers to learn from behave. Judge the driving "
    "behaviours against them, and learn from them when you judge a behaviour bad."
)
DRIVER_SECTION_TITLE = "EXAMPLE"
_RULES = {
    "evaluation_rule": {
        "aligned": "Judge whether the PREVIOUS DRIVING BEHAVIORS agree with the good examples in CRITERIA: 'Good' or 'Bad'.",
        "not-aligned": "Judge the PREVIOUS DRIVING BEHAVIORS as 'Good' or 'Bad'.",
    },
    "guideline_rule": {
        "aligned": "If the evaluation is 'Bad', give a guideline drawn from the good examples and from your reason; "
        "if the behaviours are good, leave it empty.",
        "not-aligned": "If the evaluation is 'Bad', give a guideline drawn from your reason; if the behaviours are "
        "good, leave it empty.",
    },
}
_KEYS = ("Situation", "Reasoning", "Action")
_QUOTES = '"“”„‟″'
_KEY = re.compile(r"[\"“”„‟″]\s*(Situation|Reasoning|Action)\s*[\"“”„‟″]\s*:\s*")


# ---------------------------------------------------------------------------------------------
# Reading the structure
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Section:
    number: int
    title: str
    line: int  # 0-based index of the header line


@dataclass
class PromptFile:
    path: str
    lines: list[str]  # with their line ends
    newline: str
    sections: list[Section]
    kind: str

    @property
    def text(self) -> str:
        return "".join(self.lines)

    def body(self, index: int) -> str:
        return self.lines[index].rstrip("\r\n")

    def section_end(self, section: Section) -> int:
        later = [s.line for s in self.sections if s.line > section.line]
        return min(later) if later else len(self.lines)

    def find(self, word: str) -> Section | None:
        return next((s for s in self.sections if s.title.upper().startswith(word)), None)


def parse_prompt(text: str, path: str = "<prompt>") -> PromptFile:
    lines = text.splitlines(keepends=True)
    newline = "\r\n" if "\r\n" in text else "\n"
    sections = []
    for index, line in enumerate(lines):
        match = HEADER.match(line.rstrip("\r\n"))
        if match:
            sections.append(Section(int(match.group(1)), match.group(2), index))
    if not sections:
        raise InputError(path, "not a framework prompt file: no [PART n] sections", line=1)
    good = any(GOOD.match(line) for line in lines)
    coach = good or any("COACH" in s.title.upper() or s.title.upper().startswith("CRITERIA") for s in sections)
    return PromptFile(path, lines, newline, sections, "coach" if coach else "driver")


def _block(prompt: PromptFile) -> tuple[int, int] | None:
    """[start, end) line indexes of the demonstration lines, or None when there is no section."""
    if prompt.kind == "coach":
        indexes = [i for i, line in enumerate(prompt.lines) if GOOD.match(line)]
        if indexes:
            start = indexes[0]
            end = start
            while end < len(prompt.lines) and GOOD.match(prompt.lines[end]):
                end += 1
            later = [i for i in indexes if i >= end]
            if later:
                raise InputError(
                    prompt.path,
                    f"a second block of Good example lines (the first is lines {start + 1}–"
                    f"{end}): only one can be replaced; join them or remove one",
                    line=later[0] + 1,
                )
            return start, end
        section = prompt.find("CRITERIA")
        if section is None:
            return None
        end = prompt.section_end(section)
        while end > section.line + 1 and not prompt.body(end - 1).strip():
            end -= 1
        return end, end
    section = prompt.find("EXAMPLE")
    if section is None:
        return None
    again = [s for s in prompt.sections if s.line > section.line and s.title.upper().startswith("EXAMPLE")]
    if again:
        raise InputError(
            prompt.path,
            f"a second EXAMPLE section (the first is on line {section.line + 1}): only "
            "one can hold the demonstrations; join them or remove one",
            line=again[0].line + 1,
        )
    start = end = section.line + 1
    while end < len(prompt.lines) and prompt.body(end).lstrip().startswith("{"):
        end += 1
    return start, end


# ---------------------------------------------------------------------------------------------
# Extraction
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Extracted:
    unit: MemoryUnit
    line: int  # 1-based
    raw: str  # the line as written (without its line end)
    suffix: str  # "," or ""
    repairs: tuple[str, ...]


def _unescape(value: str) -> str:
    try:
        return json.loads('"' + value + '"')
    except json.JSONDecodeError:
        return value.replace('\\"', '"').replace("\\\\", "\\")


def _unquote(value: str, name: str, repairs: list[str]) -> str:
    """The value of key ``name`` without its quotes; a curly or missing quote is noted in ``repairs``."""
    if value and value[0] in _QUOTES:  # (``"" in _QUOTES`` is true: an empty value has no quote)
        if value[0] != '"':
            repairs.append(f"curly opening quote of {name}")
        value = value[1:]
    else:
        repairs.append(f"missing opening quote of {name}")
    if value and value[-1] in _QUOTES and not value.endswith('\\"'):
        if value[-1] != '"':
            repairs.append(f"curly closing quote of {name}")
        value = value[:-1]
    else:
        repairs.append(f"missing closing quote of {name}")
    return value


def parse_unit(text: str, path: str = "<prompt>", line: int | None = None) -> tuple[MemoryUnit, tuple[str, ...]]:
    """One ``{"Situation": …, "Reasoning": …, "Action": …}``, strict JSON if it is, else read key by
    key; the repairs it needed, in words."""
    body = text.strip()
    repairs: list[str] = []
    if body.endswith(","):
        body = body[:-1].rstrip()
    if json_depth(body) > MAX_JSON_DEPTH:  # json recurses per level: 1,000 was a RecursionError
        raise InputError(path, f"a demonstration nested more than {MAX_JSON_DEPTH} deep", line=line)
    try:
        data = json.loads(body)
        if isinstance(data, dict) and set(data) == set(_KEYS):
            return _unit(data, path, line, repairs), ()
    except json.JSONDecodeError:
        pass
    if not body.startswith("{"):
        raise InputError(path, 'expected a demonstration {"Situation": …, "Reasoning": …, "Action": …}', line=line)
    if not body.endswith("}"):
        repairs.append("missing closing brace")
        body += "}"
    keys = list(_KEY.finditer(body))
    names = [k.group(1) for k in keys]
    if sorted(names) != sorted(_KEYS):
        raise InputError(path, f"expected the keys Situation, Reasoning, Action once each, found {names}", line=line)
    if any(ch in k.group(0) for k in keys for ch in _QUOTES[1:]):
        repairs.append("curly quotes around a key")
    data = {}
    for n, key in enumerate(keys):
        stop = keys[n + 1].start() if n + 1 < len(keys) else len(body) - 1
        value = body[key.end() : stop].strip()
        if n + 1 < len(keys):
            if value.endswith(","):
                value = value[:-1].rstrip()
            else:
                repairs.append(f"missing comma after {key.group(1)}")
        data[key.group(1)] = _unescape(_unquote(value, key.group(1), repairs))
    if not repairs:
        repairs.append("not strict JSON (spacing)")
    return _unit(data, path, line, repairs), tuple(repairs)


def _unit(data: dict, path: str, line: int | None, repairs: list[str]) -> MemoryUnit:
    action = str(data.get("Action", "")).strip()
    if action not in {a.value for a in Action}:
        normalised = re.sub(r"[\s-]+", "_", action.lower())
        if normalised not in {a.value for a in Action}:
            raise InputError(
                path,
                f"unknown action {action!r}; expected one of {[a.value for a in Action]}",
                line=line,
                field="Action",
            )
        repairs.append(f"action {action!r} read as {normalised!r}")
        action = normalised
    try:
        return MemoryUnit(Situation=str(data["Situation"]), Reasoning=str(data["Reasoning"]), Action=action)
    except Exception as exc:  # an empty Situation or Reasoning
        raise InputError(path, f"not a memory unit: {exc}", line=line) from None


def extract(text: str, path: str = "<prompt>") -> list[Extracted]:
    """The demonstrations a prompt file holds, in order (none for a not-aligned file)."""
    prompt = parse_prompt(text, path)
    block = _block(prompt)
    if block is None:
        return []
    found = []
    for index in range(*block):
        raw = prompt.body(index)
        content = GOOD.sub("", raw, count=1) if prompt.kind == "coach" else raw
        unit, repairs = parse_unit(content, path, index + 1)
        found.append(Extracted(unit, index + 1, raw, "," if raw.rstrip().endswith(",") else "", repairs))
    return found


extract_demonstrations = extract  # prompts_cli's ``extract`` flag shadows the name


# ---------------------------------------------------------------------------------------------
# Rendering and injection
# ---------------------------------------------------------------------------------------------


def unit_json(unit: MemoryUnit) -> str:
    return json.dumps(
        {"Situation": unit.situation, "Reasoning": unit.reasoning, "Action": unit.action.value}, ensure_ascii=False
    )


def demonstration_lines(units: list[MemoryUnit], kind: str, separator: str = ",", last: str = ",") -> list[str]:
    """The lines of a demonstration block (without line ends)."""
    lines = []
    for n, unit in enumerate(units, 1):
        suffix = last if n == len(units) else separator
        prefix = f"Good example ({n:02d}): " if kind == "coach" else ""
        lines.append(prefix + unit_json(unit) + suffix)
    return lines


def _suffixes(prompt: PromptFile, block: tuple[int, int]) -> tuple[str, str]:
    existing = [prompt.body(i) for i in range(*block)]
    if not existing:
        return ",", ","
    ends = ["," if line.rstrip().endswith(",") else "" for line in existing]
    return (ends[0] if len(ends) > 1 else ends[-1]), ends[-1]


def _renumber(lines: list[str], after: int, delta: int) -> None:
    for index in range(after, len(lines)):
        body = lines[index].rstrip("\r\n")
        match = HEADER.match(body)
        if match:
            ending = lines[index][len(body) :]
            lines[index] = re.sub(r"^\[PART (\d+)\]", f"[PART {int(match.group(1)) + delta}]", body, count=1) + ending


def inject(text: str, units: list[MemoryUnit], style: str = "cautious", path: str = "<prompt>") -> str:
    """``text`` with its demonstrations replaced by ``units`` (or, for ``not-aligned``, removed)."""
    if style not in STYLES:
        raise InputError(path, f"unknown style {style!r}; expected one of {list(STYLES)}", field="style")
    prompt = parse_prompt(text, path)
    lines = list(prompt.lines)
    nl = prompt.newline
    block = _block(prompt)
    if style == "not-aligned" or not units:
        section = prompt.find("CRITERIA" if prompt.kind == "coach" else "EXAMPLE")
        if block is None or section is None:
            if block is not None and style == "not-aligned":  # Good example lines outside a CRITERIA section
                del lines[block[0] : block[1]]
                return "".join(lines)
            return text
        if style != "not-aligned":  # an aligned file emptied of demonstrations keeps its section
            del lines[block[0] : block[1]]
            return "".join(lines)
        start, end = section.line, prompt.section_end(section)
        del lines[start:end]
        _renumber(lines, start, -1)
        return "".join(lines)
    if block is not None:
        separator, last = _suffixes(prompt, block)
        new = [line + nl for line in demonstration_lines(units, prompt.kind, separator, last)]
        at_end = block[1] == len(lines) and lines and not lines[-1].endswith(("\n", "\r"))
        if at_end and block[0] < block[1]:
            new[-1] = new[-1][: -len(nl)]  # the file ended without a line end after the block
        elif at_end:
            lines[-1] += nl
            new[-1] = new[-1][: -len(nl)]
        lines[block[0] : block[1]] = new
        return "".join(lines)
    anchor = prompt.find("FORMAT") if prompt.kind == "driver" else (prompt.find("COACH") or prompt.find("TASK"))
    if anchor is None:
        anchor = prompt.sections[1] if len(prompt.sections) > 1 else None
    if anchor is None:
        raise InputError(path, "no section to insert the demonstrations before (FORMAT / COACH TASK)")
    blank_before = anchor.line > 0 and not prompt.body(anchor.line - 1).strip()
    if prompt.kind == "driver":
        new = [f"[PART {anchor.number}] {DRIVER_SECTION_TITLE}"] + demonstration_lines(units, "driver")
    else:
        new = [f"[PART {anchor.number}] {COACH_SECTION_TITLE}", COACH_SECTION_INTRO] + demonstration_lines(
            units, "coach"
        )
    if blank_before:
        new.append("")
    lines[anchor.line : anchor.line] = [line + nl for line in new]
    _renumber(lines, anchor.line + len(new), +1)
    return "".join(lines)


def builtin_template(kind: str) -> str:
    if kind not in KINDS:
        raise ValueError(f"unknown prompt kind {kind!r}")
    return resources.files("mad_data.demos").joinpath("templates", f"{kind}.txt").read_text(encoding="utf-8")


def render(
    kind: str, style: str, units: list[MemoryUnit], template: str | None = None, path: str = "<template>"
) -> str:
    """A driver or coach prompt for ``style`` from a template (the built-in one by default): the
    template's ``{{demonstrations}}`` / ``{{good_examples}}`` line becomes the demonstration
    lines; a ``{{example_answers}}`` line the coach's two example answers, drawn from the
    style's demonstrations (:mod:`mad_data.demos.answers`); ``{{evaluation_rule}}`` and ``{{guideline_rule}}`` take the aligned or not-aligned
    wording; for ``not-aligned`` the demonstration section is left out and the sections renumbered."""
    text = builtin_template(kind) if template is None else template
    aligned = "not-aligned" if style == "not-aligned" else "aligned"
    for name, wording in _RULES.items():
        text = text.replace("{{" + name + "}}", wording[aligned])
    placeholder = PLACEHOLDERS[kind]
    kept = []
    for line in text.splitlines(keepends=True):
        if line.strip() == "{{example_answers}}":  # the coach's example answers, of its own style
            ending = line[len(line.rstrip("\r\n")) :]
            kept += [answer + (ending or "\n") for answer in example_answers(style, units)]
            if not ending:
                kept[-1] = kept[-1].rstrip("\n")
        elif line.strip() != placeholder:
            kept.append(line)
    text = "".join(kept)
    left = re.search(r"\{\{[a-z_]+\}\}", text)
    if left:
        line = text.count("\n", 0, left.start()) + 1
        raise InputError(path, f"unknown placeholder {left.group(0)}", line=line)
    prompt = parse_prompt(text, path)
    if prompt.kind != kind:
        raise InputError(path, f"expected a {kind} prompt template, this one reads as a {prompt.kind} prompt")
    return inject(text, units, style, path)


# ---------------------------------------------------------------------------------------------
# mad-data prompts
# ---------------------------------------------------------------------------------------------


def _write_atomic(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as out:
            out.write(data)
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.unlink(temporary)
        raise


def _read_text(path: Path) -> str:
    if not path.is_file():
        raise InputError(path, "file not found")
    try:
        return path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(path, f"not UTF-8 text (byte {exc.start})") from None


def prompt_file_bytes(
    template: Path,
    style: str | None,
    demos: Path | None = None,
    extract: bool = False,
    processed: Path = Path("processed"),
    allow_fewer: bool = False,
) -> tuple[bytes, list[str]]:
    """What ``mad-data prompts`` writes, and its warnings.

    Inject the demonstrations of ``demos`` (default ``processed/demonstrations/<style>.jsonl``) into
    the prompt file ``template``; with ``extract``, the demonstrations ``template`` holds, as JSONL
    (``style`` is not needed then), with a warning per repair (``<file>:<line>: repaired: …``).
    A demonstrations file with fewer units than the template holds is refused unless
    ``allow_fewer``, and an empty one always (it would delete the template's own). Bad input
    raises InputError."""
    from mad_data.demos.loader import load_demonstrations

    template = Path(template)
    text = _read_text(template)
    if extract:
        found = extract_demonstrations(text, str(template))
        warnings = [f"{template}:{item.line}: repaired: {repair}" for item in found for repair in item.repairs]
        return "".join(unit_json(item.unit) + "\n" for item in found).encode("utf-8"), warnings
    if style is None:
        raise InputError(None, f"--style is required to inject; one of {list(STYLES)}", field="--style")
    if style not in STYLES:
        raise InputError(None, f"unknown style {style!r}; expected one of {list(STYLES)}", field="--style")
    if style == "not-aligned":
        return inject(text, [], style, str(template)).encode("utf-8"), []
    source = demos if demos is not None else Processed(Path(processed)).demonstrations(style)
    units = list(load_demonstrations(style, source))
    held = len(extract_demonstrations(text, str(template)))
    if not units and held:
        raise InputError(source, f"no demonstrations; injecting none would delete the {held} of {template}")
    if len(units) < held and not allow_fewer:
        raise InputError(
            source,
            f"{len(units)} demonstration(s), fewer than the {held} of {template}; give --allow-fewer to inject them",
        )
    return inject(text, units, style, str(template)).encode("utf-8"), []


write_atomic = _write_atomic
