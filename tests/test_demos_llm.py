"""``[demos.llm]`` (issue 22, point 6): the optional model backend, driven against a local HTTP
server the tests start on 127.0.0.1 (no other network): good, malformed, slow, refusing and
truncated answers, the cache that makes a rebuild offline and byte-identical, the fact check, the
config errors and the build stage's hook."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pandas as pd
import pytest

from conftest import RAW, SHARED_DATA
from mad_data.core.errors import ConfigError, InputError
from mad_data.core.options.demos import DemosSection
from mad_data.demos.llm import PROMPT_SHA256, Client, llm_render
from mad_data.demos.llm_facts import check_facts
from mad_data.demos.stage import demonstration_inputs, stage_demonstrations
from mad_data.interviews.model import InterviewUnit
from mad_data.study_plan.config import load_config

REPO = Path(__file__).resolve().parents[1]
GOOD = {
    "Situation": "The agent car is turning right at a junction; a pedestrian is 4 meters ahead and the light is green.",
    "Reasoning": "The agent car slows down because the pedestrian may step into its path.",
    "Action": "speed_down",
}


class _Handler(BaseHTTPRequestHandler):
    def do_POST(self):  # noqa: N802 - http.server's name
        length = int(self.headers.get("Content-Length", 0))
        body = json.loads(self.rfile.read(length))
        server = self.server
        server.requests.append({"body": body, "auth": self.headers.get("Authorization")})
        status, reply, delay, cut = server.script(body)
        time.sleep(delay)
        data = reply if isinstance(reply, bytes) else json.dumps(reply).encode()
        try:
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data) + (100 if cut else 0)))
            self.end_headers()
            self.wfile.write(data)
        except (BrokenPipeError, ConnectionResetError):  # the client gave up (the slow case)
            pass

    def log_message(self, *args):  # quiet
        pass


@pytest.fixture()
def server():
    """A chat-completions server on 127.0.0.1, port 0; ``server.script(body)`` → (status, reply,
    delay, cut) decides each answer, ``server.requests`` records what was asked."""
    httpd = ThreadingHTTPServer(("127.0.0.1", 0), _Handler)
    httpd.daemon_threads = True
    httpd.requests = []
    httpd.script = lambda body: (200, _completion(GOOD), 0, False)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    httpd.url = f"http://127.0.0.1:{httpd.server_address[1]}/v1"
    yield httpd
    httpd.shutdown()
    httpd.server_close()


def _completion(content, finish="stop") -> dict:
    text = content if isinstance(content, str) else json.dumps(content)
    return {"choices": [{"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": finish}]}


def _unit(text="Turning right, a pedestrian was 4米 ahead and the light was green, so I slowed down.") -> InterviewUnit:
    return InterviewUnit(
        unit_id="x.txt#L3.1",
        driver_id="D01",
        condition="turning",
        language="en",
        text=text,
        text_en=text,
        alignment="english_only",
        source="interviews/x.txt",
        line=3,
        span_start=0,
        span_end=len(text),
        index=1,
        marker="line",
    )


class _Rules:
    situation = "Turning at a junction: a pedestrian ahead."
    reasoning = "I slowed down."
    action = "stop"


def _options(url: str, **llm) -> DemosSection:
    return DemosSection.model_validate({"llm": {"enabled": True, "base_url": url, "model": "test-model", **llm}})


def _render(server, tmp_path, unit=None, client=None, **llm):
    options = _options(server.url, **llm)
    return llm_render(unit or _unit(), "turning", _Rules(), options, tmp_path / "cache", client)


def test_a_good_answer_is_used_cached_and_read_back_offline(server, tmp_path):
    outcome = _render(server, tmp_path)
    assert (outcome.situation, outcome.reasoning, outcome.action) == (
        GOOD["Situation"],
        GOOD["Reasoning"],
        "speed_down",
    )
    assert outcome.fallback is None
    assert outcome.provenance.model == "test-model" and outcome.provenance.prompt_sha256 == PROMPT_SHA256
    assert outcome.provenance.rules_action == "stop"
    files = list((tmp_path / "cache").glob("*.json"))
    assert [f.stem for f in files] == [outcome.provenance.answer]
    request = server.requests[0]["body"]
    assert request["model"] == "test-model" and request["temperature"] == 0 and request["max_tokens"] == 400
    assert "4米" in request["messages"][1]["content"]
    # the endpoint now refuses everything: the cached answer still renders, nothing is asked
    server.script = lambda body: (500, b"{}", 0, False)
    again = _render(server, tmp_path)
    assert again == outcome and len(server.requests) == 1


def test_the_cache_key_is_model_prompt_and_unit(server, tmp_path):
    first = _render(server, tmp_path).provenance.answer
    assert _render(server, tmp_path, max_tokens=500).provenance.answer != first
    assert _render(server, tmp_path, unit=_unit("Turning right, I stopped.")).provenance.answer != first
    assert _render(server, tmp_path).provenance.answer == first
    assert len(server.requests) == 3


@pytest.mark.parametrize(
    "reply, reason",
    [
        (_completion("Sure! The agent car slows down."), "the answer is not JSON"),
        (
            _completion('{"Situation": "The agent car is turning', "length"),
            "the answer was cut off (finish_reason = length",
        ),
        (_completion(["a", "list"]), "the answer is not a JSON object"),
        (
            _completion({"Situation": "The agent car turns.", "Reasoning": "It is safe."}),
            "the answer has no Action text",
        ),
        (_completion({**GOOD, "Action": "brake"}), "Action 'brake' is not one of stop, "),
        (
            _completion({**GOOD, "Reasoning": "because the pedestrian may step"}),
            "the Reasoning is not a whole sentence",
        ),
        (_completion({**GOOD, "Situation": GOOD["Situation"].replace("pedestrian", "truck")}), 'road user "truck"'),
        (
            _completion({**GOOD, "Situation": GOOD["Situation"].replace("4", "6")}),
            "states 6 m: the source states no 6 m",
        ),
        (_completion({**GOOD, "Situation": "The agent car " + "waits " * 30 + "."}), "the Situation is over 30 words"),
    ],
)
def test_an_answer_that_fails_falls_back_to_the_rules_with_the_reason(server, tmp_path, reply, reason):
    server.script = lambda body: (200, reply, 0, False)
    outcome = _render(server, tmp_path)
    assert (outcome.situation, outcome.reasoning, outcome.action) == (_Rules.situation, _Rules.reasoning, "stop")
    assert reason in outcome.fallback
    assert outcome.provenance.model == "test-model"
    # the answer was an answer: cached, so the rebuild falls back the same way without asking
    assert _render(server, tmp_path) == outcome and len(server.requests) == 1


@pytest.mark.parametrize(
    "status, reason", [(401, "HTTP 401 Unauthorized"), (429, "HTTP 429 Too Many Requests"), (500, "HTTP 500")]
)
def test_a_refusal_falls_back_and_is_not_cached(server, tmp_path, status, reason):
    server.script = lambda body: (status, {"error": {"message": "no"}}, 0, False)
    outcome = _render(server, tmp_path)
    assert outcome.fallback.startswith(reason) and outcome.action == "stop"
    assert not list((tmp_path / "cache").glob("*.json"))
    server.script = lambda body: (200, _completion(GOOD), 0, False)
    assert _render(server, tmp_path).fallback is None  # asked again next time


def test_a_reply_that_is_no_completion_or_breaks_off_falls_back(server, tmp_path):
    server.script = lambda body: (200, b"<html>gateway</html>", 0, False)
    assert "not an OpenAI chat completion" in _render(server, tmp_path).fallback
    server.script = lambda body: (200, _completion(GOOD), 0, True)  # Content-Length promises more than comes
    assert "broke off after " in _render(server, tmp_path).fallback
    assert not list((tmp_path / "cache").glob("*.json"))


def test_a_slow_endpoint_times_out_once_and_later_units_are_not_asked(server, tmp_path):
    server.script = lambda body: (200, _completion(GOOD), 3, False)
    options = _options(server.url, timeout_s=0.3)
    client = Client(options.llm, tmp_path / "cache")
    start = time.monotonic()
    first = llm_render(_unit(), "turning", _Rules(), options, client.cache_dir, client)
    second = llm_render(_unit("Turning left I stopped."), "turning", _Rules(), options, client.cache_dir, client)
    assert time.monotonic() - start < 2.5
    assert first.fallback.endswith("within 0.3 s") and second.fallback.startswith("not asked: no answer from")
    assert client.asked == 1


def test_an_endpoint_that_does_not_answer_falls_back(tmp_path):
    with ThreadingHTTPServer(("127.0.0.1", 0), _Handler) as probe:
        port = probe.server_address[1]  # a port nobody listens on once closed
    options = _options(f"http://127.0.0.1:{port}/v1")
    outcome = llm_render(_unit(), "turning", _Rules(), options, tmp_path / "cache")
    assert outcome.fallback.startswith(f"no answer from http://127.0.0.1:{port}/v1/chat/completions: ")
    assert "Connection refused" in outcome.fallback


def test_the_key_comes_from_the_named_environment_variable(server, tmp_path, monkeypatch):
    monkeypatch.setenv("MAD_DATA_TEST_KEY", "sk-test-123")
    assert _render(server, tmp_path, api_key_env="MAD_DATA_TEST_KEY").fallback is None
    assert server.requests[0]["auth"] == "Bearer sk-test-123"
    monkeypatch.delenv("MAD_DATA_TEST_KEY")
    with pytest.raises(ConfigError) as error:
        _render(server, tmp_path / "other", api_key_env="MAD_DATA_TEST_KEY")
    assert error.value.field == "demos.llm.api_key_env"
    assert "environment variable MAD_DATA_TEST_KEY is not set" in str(error.value)


@pytest.mark.parametrize(
    "overrides, message",
    [
        ((("demos.llm.enabled", True),), "demos.llm: base_url and model required when enabled = true"),
        ((("demos.llm.base_url", "ftp://x"),), "demos.llm.base_url: 'ftp://x' is not an http:// or https:// URL"),
        ((("demos.llm.timeout_s", 0),), "demos.llm.timeout_s: Input should be greater than 0"),
        (
            (
                ("demos.llm.enabled", True),
                ("demos.llm.base_url", "http://x"),
                ("demos.llm.model", "m"),
                ("demos.llm.cache", "../c"),
            ),
            "demos.llm.cache: '../c' leaves the raw folder; expected a path inside it (no '..' or link out of it)",
        ),
    ],
)
def test_config_errors_name_the_field(overrides, message):
    with pytest.raises(InputError) as error:
        load_config(RAW, overrides)
    assert str(error.value) == f"{RAW / 'mad-data.toml'}: {message}"


def test_off_by_default_and_out_of_the_stage_digest():
    assert DemosSection().llm.enabled is False
    assert "llm" not in DemosSection().model_dump(mode="json")  # earlier builds rerun nothing
    assert _options("http://x").model_dump(mode="json")["llm"]["model"] == "test-model"


@pytest.mark.parametrize(
    "situation, source, problems",
    [
        (
            "The agent car is preparing to turn right, but there is a pedestrian approaching in the right lane "
            "4 meters away, and the upcoming traffic light is green.",
            "I turned right; a pedestrian was about 4米 away in the right lane, the light was green",
            [],
        ),
        (
            "The agent car turns right with a pedestrian four metres ahead at a green light.",
            "右转，前面四米有行人，绿灯",
            [],
        ),
        (
            "The agent car turns left; a truck is 5 meters ahead at a red light.",
            "右转的时候，前面四米有行人，绿灯",
            [
                "5 m: the source states no 5 m",
                'colour "red": not in the source',
                'road user "truck": not in the source',
                'direction "left": not in the source',
            ],
        ),
        (
            "The agent car drives at 40 km/h behind a bus.",
            "I kept 40 on the road behind the bus",
            ["40 km/h: the source states no 40 km/h"],
        ),
        ("The agent car drives at 40 km/h behind a bus.", "我跟着公交开四十码", []),
        (
            "本车右转，前方有行人。",
            "turning right, there was someone crossing",
            ['road user "行人": not in the source'],
        ),
        ("The agent car is entering the main road.", "I just went.", []),
    ],
)
def test_check_facts(situation, source, problems):
    assert check_facts(situation, source, "entering_main_road" if "main road" in situation else "turning") == problems


# --- the build stage ---------------------------------------------------------------------------


def _study(tmp_path) -> tuple[Path, Path]:
    raw, work = tmp_path / "raw", tmp_path / "work"
    raw.mkdir()
    work.mkdir()
    shutil.copy(RAW / "mad-data.toml", raw)
    shutil.copytree(RAW / "interviews", raw / "interviews")
    ids = [f"D{n:02d}" for n in range(1, 25)]
    labels = {"D03": "risky", "D11": "risky", "D17": "risky", "D08": "cautious", "D20": "cautious"}
    pd.DataFrame({"driver_id": ids, "label": [labels.get(i, "unlabelled") for i in ids]}).to_parquet(
        work / "drivers.parquet"
    )
    return raw, work


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


PLAIN = {
    "Situation": "The agent car is in this situation.",
    "Reasoning": "The agent car does what the driver did.",
    "Action": "normal_behavior",
}


def test_the_stage_renders_with_the_model_and_rebuilds_offline_byte_identical(server, tmp_path):
    raw, work = _study(tmp_path)
    inputs = demonstration_inputs(raw, load_config(raw))
    overrides = (("demos.llm.enabled", True), ("demos.llm.base_url", server.url), ("demos.llm.model", "test-model"))
    server.script = lambda body: (200, _completion(PLAIN), 0, False)
    assert stage_demonstrations(str(raw), str(work), str(tmp_path / "one"), overrides) == []
    demos = [json.loads(line) for line in (tmp_path / "one/demonstrations/risky.jsonl").read_text().splitlines()]
    assert demos and all(d["Situation"] == PLAIN["Situation"] and d["Action"] == "normal_behavior" for d in demos)
    assert all(d["situation_as_said"] and d["provenance"]["llm"]["prompt_sha256"] == PROMPT_SHA256 for d in demos)
    assert {d["provenance"]["llm"]["model"] for d in demos} == {"test-model"}
    prompt = (tmp_path / "one/prompts/demonstration_risky.txt").read_text()
    assert prompt.count(PLAIN["Situation"]) == len(demos)
    cached = sorted((raw / ".mad-data-cache/llm").glob("*.json"))
    assert len(cached) == len(server.requests) > 0
    assert demonstration_inputs(raw, load_config(raw)) == inputs  # the cache is no stage input
    server.script = lambda body: (500, b"{}", 0, False)
    asked = len(server.requests)
    assert stage_demonstrations(str(raw), str(work), str(tmp_path / "two"), overrides) == []
    assert len(server.requests) == asked  # offline: every answer came from the cache
    assert _tree(tmp_path / "one") == _tree(tmp_path / "two")


def test_the_stage_falls_back_with_a_warning_naming_each_unit(server, tmp_path):
    raw, work = _study(tmp_path)
    stage_demonstrations(str(raw), str(work), str(tmp_path / "rules"))
    server.script = lambda body: (200, _completion("not json"), 0, False)
    overrides = (("demos.llm.enabled", True), ("demos.llm.base_url", server.url), ("demos.llm.model", "m"))
    warnings = stage_demonstrations(str(raw), str(work), str(tmp_path / "llm"), overrides)
    rules = (tmp_path / "rules/demonstrations/cautious.jsonl").read_text().splitlines()
    fell_back = (tmp_path / "llm/demonstrations/cautious.jsonl").read_text().splitlines()
    assert (
        len(warnings)
        == len(server.requests)
        == len(rules) + len((tmp_path / "rules/demonstrations/risky.jsonl").read_text().splitlines())
    )
    unit_id = json.loads(rules[0])["provenance"]["unit_id"]
    assert f"demonstrations: {unit_id}: the demos.llm answer is not used (the answer is not JSON" in "\n".join(warnings)
    for before, after in zip(rules, fell_back, strict=True):
        before, after = json.loads(before), json.loads(after)
        assert after["provenance"].pop("llm")["fallback"].startswith("the answer is not JSON")
        before["provenance"].pop("llm")
        assert before == after
    assert (
        _tree(tmp_path / "rules")["prompts/demonstration_cautious.txt"]
        == _tree(tmp_path / "llm")["prompts/demonstration_cautious.txt"]
    )


# --- the benchmark -----------------------------------------------------------------------------

XLSX = SHARED_DATA / "driving-thinking" / "driving-thinking.xlsx"  # skipped below where absent


@pytest.mark.skipif(not XLSX.is_file(), reason="the interview spreadsheet is not in ../shared/data")
def test_the_agreement_benchmark_runs_against_any_endpoint(server, tmp_path):
    server.script = lambda body: (200, _completion({**PLAIN, "Action": "speed_down"}), 0, False)
    command = [sys.executable, str(REPO / "benchmarks/demos_llm_agreement.py"), "--base-url", server.url]
    command += ["--model", "test-model", "--cache", str(tmp_path / "cache"), "--xlsx", str(XLSX), "--limit", "12"]
    run = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=REPO, env={"PYTHONPATH": str(REPO)})
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines[0].startswith("model test-model, prompt sha256 " + PROMPT_SHA256)
    assert any(line.startswith("all ") and line.split()[2] == "/" and line.split()[3] == "12" for line in lines)
    assert "fallbacks      0 / 12" in run.stdout
    bad = subprocess.run(
        [*command[:2], "--base-url", "ftp://x", "--model", "m"],
        capture_output=True,
        text=True,
        cwd=REPO,
        env={"PYTHONPATH": str(REPO)},
    )
    assert bad.returncode == 2 and bad.stderr.strip().splitlines() == [
        "error: --base-url: 'ftp://x' is not an http:// or https:// URL"
    ]


def test_a_config_error_is_one_line_exit_2(tmp_path):
    from conftest import cli_runner
    from mad_data.cli import app

    raw, _ = _study(tmp_path)
    with open(raw / "mad-data.toml", "a", encoding="utf-8") as file:
        file.write('\n[demos.llm]\nenabled = true\nmodel = "m"\n')
    line = len((raw / "mad-data.toml").read_text(encoding="utf-8").splitlines()) - 2
    result = cli_runner().invoke(app, ["validate", str(raw)])
    assert result.exit_code == 2
    assert result.stderr.splitlines() == [
        f"error: {raw / 'mad-data.toml'}:{line}: demos.llm: base_url required when enabled = true"
    ]


def test_an_unset_key_stops_the_stage_before_any_prompt_file(server, tmp_path, monkeypatch):
    raw, work = _study(tmp_path)
    monkeypatch.delenv("MAD_DATA_NO_SUCH_KEY", raising=False)
    overrides = (
        ("demos.llm.enabled", True),
        ("demos.llm.base_url", server.url),
        ("demos.llm.model", "m"),
        ("demos.llm.api_key_env", "MAD_DATA_NO_SUCH_KEY"),
    )
    with pytest.raises(ConfigError) as error:
        stage_demonstrations(str(raw), str(work), str(tmp_path / "out"), overrides)
    assert str(error.value) == (
        f"{raw / 'mad-data.toml'}: demos.llm.api_key_env: environment variable MAD_DATA_NO_SUCH_KEY is not set"
        " (it holds the endpoint's API key)"
    )
    assert not (tmp_path / "out" / "prompts").exists() and server.requests == []
