"""``[demos.llm]``: an OpenAI-compatible chat endpoint renders a chosen demonstration's Situation and
Reasoning in the agent's words and proposes its Action (issue 22, point 6).

Every answer the endpoint gives is cached as ``<cache>/<sha256>.json``, the key the sha256 of model +
prompt (the instructions and the request's parameters) + unit (what the model is shown), so a rebuild
reads the cache and needs no network, and writes the same bytes. An answer is used only when it is the
JSON object asked for, its Action is an atomic action, its Situation (at most 30 words) states no fact
the unit does not (:func:`mad_data.demos.llm_facts.check_facts`) and its Reasoning (at most 40 words) is
whole sentences; otherwise, and when the endpoint does not answer, refuses or times out, the rules'
rendering stays, with the reason in the demonstration's provenance and a warning naming the unit. The
cache sits in the study (a folder no stage lists as an input, so it changes no build fingerprint).
Only the standard library speaks HTTP.
"""

from __future__ import annotations

import hashlib
import http.client
import json
import os
import re
import tempfile
import urllib.error
import urllib.parse
import urllib.request
from dataclasses import dataclass
from pathlib import Path

from mad_data.core.errors import ConfigError
from mad_data.core.options.demos import DemosSection, LlmSection
from mad_data.core.records import Action
from mad_data.demos.lexicon import ACTIONS
from mad_data.demos.llm_facts import check_facts
from mad_data.demos.records import Demonstration, LlmProvenance
from mad_data.demos.structure import condition_label
from mad_data.interviews.model import InterviewUnit

#: the instructions every request carries; their sha256 is in each demonstration's provenance
PROMPT = f"""You rewrite one driver's interview account of a driving decision as a demonstration for an LLM driver agent.
Answer with one JSON object and nothing else: {{"Situation": "...", "Reasoning": "...", "Action": "..."}}.
Situation: at most 30 words, one sentence in the third person starting "The agent car", in the agent's state vocabulary: the manoeuvre of the condition; pedestrians, the vehicle ahead, behind or oncoming, non-motorised traffic, each with its position, distance and speed where stated; the traffic light's colour; whether a lane change is possible. State only what the account or the condition states: no number, distance, speed, colour, road user or direction that is not in them.
Reasoning: at most 40 words, whole sentences: the driver's motive put for the agent ("The agent car slows down because ...").
Action: exactly one of {", ".join(ACTIONS)}: the one decision the driver takes in this situation (the main clause; not a negated or hypothetical action, nor one of another road user).
Write the Situation and Reasoning in the language given as "language" (en: English, zh: Chinese)."""
PROMPT_SHA256 = hashlib.sha256(PROMPT.encode("utf-8")).hexdigest()

MAX_SITUATION_WORDS, MAX_REASONING_WORDS = 30, 40
#: Chinese is counted in characters: about two per English word
CHARS_PER_WORD_ZH = 2
#: the largest reply read from the endpoint (an answer is a few hundred bytes)
MAX_REPLY_BYTES = 1 << 20
_LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")
_SENTENCE_END = re.compile(r"[.!?。！？][\"'”’)）]*$")


@dataclass(frozen=True)
class LlmOutcome:
    """The model's rendering, or the rules' with the reason (``fallback``) it was not used."""

    situation: str
    reasoning: str
    action: str
    provenance: LlmProvenance

    @property
    def fallback(self) -> str | None:
        return self.provenance.fallback


class NoAnswer(Exception):
    """The endpoint gave no usable reply (not cached: the next build asks again)."""


def unit_payload(unit: InterviewUnit, condition: str | None, language: str) -> dict:
    """What the model is shown of a unit (and what its facts are checked against)."""
    payload = {"condition": condition_label(condition, "en") if condition else None, "language": language}
    for name in ("heading", "question"):
        if getattr(unit, name):
            payload[name] = getattr(unit, name)
    if unit.text_en or unit.text_zh:
        payload.update({k: v for k, v in (("text", unit.text_en), ("text_zh", unit.text_zh)) if v})
    else:
        payload["text"] = unit.text
    return payload


def request_body(options: LlmSection, payload: dict) -> dict:
    return {
        "model": options.model,
        "messages": [
            {"role": "system", "content": PROMPT},
            {"role": "user", "content": json.dumps(payload, ensure_ascii=False, sort_keys=True)},
        ],
        "temperature": options.temperature,
        "max_tokens": options.max_tokens,
    }


def cache_key(body: dict) -> str:
    """sha256 of model + prompt (instructions and parameters) + unit: the whole request."""
    return hashlib.sha256(json.dumps(body, ensure_ascii=False, sort_keys=True).encode("utf-8")).hexdigest()


def _atomic_write(path: Path, text: str) -> None:
    """Write whole or not at all: a killed build leaves no half-written answer in the cache."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
    try:
        with os.fdopen(handle, "w", encoding="utf-8", newline="\n") as file:
            file.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class Client:
    """Answers from the cache, else from the endpoint (then cached). After the endpoint failed to
    answer at all, later units fall back at once rather than each waiting for its timeout."""

    def __init__(self, options: LlmSection, cache_dir: str | Path, config_file: str | Path | None = None) -> None:
        self.options = options
        self.cache_dir = Path(cache_dir)
        self.config_file = config_file
        self.down: str | None = None
        self.asked = 0  # requests sent (the rest were cached)

    def cached(self, key: str) -> dict | None:
        path = self.cache_dir / f"{key}.json"
        try:
            entry = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None  # absent, or unreadable: asked again
        return entry if isinstance(entry, dict) and isinstance(entry.get("content"), str) else None

    def _key(self) -> str | None:
        name = self.options.api_key_env
        if name is None:
            return None
        value = os.environ.get(name, "").strip()
        if not value:
            raise ConfigError(
                self.config_file,
                f"environment variable {name} is not set (it holds the endpoint's API key)",
                field="demos.llm.api_key_env",
            )
        return value

    def _post(self, body: dict) -> bytes:
        url = self.options.base_url.rstrip("/") + "/chat/completions"
        headers = {"Content-Type": "application/json", "Accept": "application/json"}
        key = self._key()
        if key:
            headers["Authorization"] = f"Bearer {key}"
        # S310: base_url is validated to be http:// or https:// (core/options/demos.py), never file:
        request = urllib.request.Request(url, json.dumps(body).encode("utf-8"), headers, method="POST")  # noqa: S310
        host = urllib.parse.urlsplit(url).hostname or ""
        handlers = [urllib.request.ProxyHandler({})] if host in _LOCAL_HOSTS else []  # a local server: no proxy
        opener = urllib.request.build_opener(*handlers)
        self.asked += 1
        try:
            with opener.open(request, timeout=self.options.timeout_s) as reply:
                data = reply.read(MAX_REPLY_BYTES + 1)
                promised = reply.headers.get("Content-Length", "")
            if promised.isdigit() and len(data) < int(promised):  # a bounded read returns short, silently
                raise NoAnswer(f"the reply from {url} broke off after {len(data)} of {promised} bytes")
        except urllib.error.HTTPError as exc:
            if exc.code in (401, 403):  # the same key is refused for every unit
                self.down = f"HTTP {exc.code} {exc.reason} from {url}"
            raise NoAnswer(f"HTTP {exc.code} {exc.reason} from {url}") from None
        except TimeoutError:
            self.down = f"no answer from {url} within {self.options.timeout_s:g} s"
            raise NoAnswer(self.down) from None
        except urllib.error.URLError as exc:
            self.down = f"no answer from {url}: {exc.reason}"
            raise NoAnswer(self.down) from None
        except (OSError, http.client.HTTPException) as exc:
            raise NoAnswer(f"the reply from {url} broke off: {exc.__class__.__name__}") from None
        if len(data) > MAX_REPLY_BYTES:
            raise NoAnswer(f"the reply from {url} is over {MAX_REPLY_BYTES} bytes")
        return data

    def answer(self, key: str, body: dict) -> dict:
        """``{"content": …, "finish_reason": …}``, from the cache or the endpoint."""
        entry = self.cached(key)
        if entry is not None:
            return entry
        if self.down:
            raise NoAnswer(f"not asked: {self.down} (earlier in this run)")
        data = self._post(body)
        try:
            choice = json.loads(data.decode("utf-8"))["choices"][0]
            content, finish = choice["message"]["content"], choice.get("finish_reason")
        except (ValueError, KeyError, IndexError, TypeError):
            raise NoAnswer("the reply is not an OpenAI chat completion (no choices[0].message.content)") from None
        if not isinstance(content, str):
            raise NoAnswer("the reply's message content is not text")
        entry = {"model": body["model"], "prompt_sha256": PROMPT_SHA256, "content": content, "finish_reason": finish}
        _atomic_write(self.cache_dir / f"{key}.json", json.dumps(entry, ensure_ascii=False, indent=1) + "\n")
        return entry


def _length(text: str, language: str) -> int:
    return len(re.sub(r"\s", "", text)) // CHARS_PER_WORD_ZH if language == "zh" else len(text.split())


def _parsed(entry: dict) -> dict:
    """The answer's JSON object, or a ValueError saying why there is none."""
    content = entry["content"].strip()
    fenced = re.fullmatch(r"```(?:json)?\s*(.*?)\s*```", content, re.DOTALL)  # models like code fences
    if fenced:
        content = fenced.group(1)
    if entry.get("finish_reason") == "length":
        raise ValueError("the answer was cut off (finish_reason = length; raise demos.llm.max_tokens)")
    try:
        answer = json.loads(content)
    except ValueError as exc:
        raise ValueError(f"the answer is not JSON ({exc.__class__.__name__}: {str(exc)[:80]})") from None
    if not isinstance(answer, dict):
        raise ValueError("the answer is not a JSON object")
    for name in ("Situation", "Reasoning", "Action"):
        if not isinstance(answer.get(name), str) or not answer[name].strip():
            raise ValueError(f"the answer has no {name} text")
    return answer


def answer_problems(answer: dict, source_text: str, condition: str | None, language: str) -> list[str]:
    """Why an answer's rendering may not be used: an unknown Action, a Situation or Reasoning too
    long, a Reasoning that is no whole sentence, a fact the source does not state."""
    problems = []
    situation, reasoning, action = (answer[n].strip() for n in ("Situation", "Reasoning", "Action"))
    if action not in ACTIONS:
        problems.append(f"Action {action[:40]!r} is not one of {', '.join(ACTIONS)}")
    for name, text, limit in (
        ("Situation", situation, MAX_SITUATION_WORDS),
        ("Reasoning", reasoning, MAX_REASONING_WORDS),
    ):
        if _length(text, language) > limit:
            problems.append(f"the {name} is over {limit} words")
    if not _SENTENCE_END.search(reasoning) or (language == "en" and not reasoning[:1].isupper()):
        problems.append("the Reasoning is not a whole sentence")
    problems += [f"the Situation states {p}" for p in check_facts(situation, source_text, condition)]
    return problems


def _source_text(payload: dict) -> str:
    return "\n".join(str(payload[k]) for k in ("heading", "question", "text", "text_zh") if payload.get(k))


def llm_render(
    unit: InterviewUnit,
    condition: str | None,
    rules_result,
    options: DemosSection,
    cache_dir: str | Path,
    client: Client | None = None,
) -> LlmOutcome:
    """The model's Situation, Reasoning and Action for ``unit``, or ``rules_result``'s (anything with
    ``situation``, ``reasoning``, ``action``) with the reason in ``provenance.fallback``."""
    llm = options.llm
    client = client or Client(llm, cache_dir)
    payload = unit_payload(unit, condition, options.language)
    body = request_body(llm, payload)
    key = cache_key(body)
    rules_action = getattr(rules_result.action, "value", rules_result.action)
    provenance = LlmProvenance(model=llm.model, prompt_sha256=PROMPT_SHA256, answer=key)
    try:
        answer = _parsed(client.answer(key, body))
        problems = answer_problems(answer, _source_text(payload), condition, options.language)
    except NoAnswer as exc:
        problems = [str(exc)]
    except ValueError as exc:
        problems = [str(exc)]
    if problems:
        fallback = provenance.model_copy(update={"fallback": "; ".join(problems)})
        return LlmOutcome(rules_result.situation, rules_result.reasoning, rules_action, fallback)
    action = answer["Action"].strip()
    if action != rules_action:
        provenance = provenance.model_copy(update={"rules_action": rules_action})
    return LlmOutcome(answer["Situation"].strip(), answer["Reasoning"].strip(), action, provenance)


def cache_folder(raw: str | Path, options: LlmSection) -> Path:
    """The cache folder of a study (inside the raw folder, as ``demos.llm.cache`` names it)."""
    from mad_data.core.config import CONFIG_NAME, resolve_in

    return resolve_in(raw, options.cache, Path(raw) / CONFIG_NAME, "demos.llm.cache")


def render_demonstration(demo: Demonstration, outcome: LlmOutcome) -> Demonstration:
    """``demo`` as the model rendered it (the driver's words kept as said), or with the fallback's
    reason in its provenance."""
    provenance = demo.provenance.model_copy(update={"llm": outcome.provenance})
    if outcome.fallback:
        return demo.model_copy(update={"provenance": provenance})
    return demo.model_copy(
        update={
            "situation": outcome.situation,
            "reasoning": outcome.reasoning,
            "action": Action(outcome.action),
            "situation_as_said": demo.situation_as_said or demo.situation,
            "reasoning_as_said": demo.reasoning_as_said or demo.reasoning,
            "provenance": provenance,
        }
    )


def llm_selection(selection, options: DemosSection, raw: str | Path):
    """The build stage's hook: every chosen demonstration rendered by the model where its answer
    passes, a warning naming each unit that fell back. Returns ``selection``, updated."""
    from mad_data.core.config import CONFIG_NAME

    client = Client(options.llm, cache_folder(raw, options.llm), Path(raw) / CONFIG_NAME)
    units = {s.unit.unit_id: s.unit for s in selection.scored}
    for style, demos in selection.demonstrations.items():
        rendered = []
        for demo in demos:
            unit = units[demo.provenance.unit_id]
            outcome = llm_render(unit, demo.condition, demo, options, client.cache_dir, client)
            if outcome.fallback:
                selection.warnings.append(
                    f"demonstrations: {unit.unit_id}: the demos.llm answer is not used ({outcome.fallback});"
                    " the rules' rendering is kept"
                )
            rendered.append(render_demonstration(demo, outcome))
        selection.demonstrations[style] = rendered
    return selection
