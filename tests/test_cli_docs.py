"""docs/cli.md and the README's command table are generated from the typer app; every command's
--help ends with examples that parse; every `mad-data ...` the docs mention is a real command with
real flags; every Python snippet of the docs imports what exists (and, slow, runs)."""

from __future__ import annotations

import ast
import importlib
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Optional

import pytest
import typer

from conftest import cli_runner
from mad_data.cli import app
from mad_data.cli_docs import (
    REGENERATE,
    _kind,
    commands,
    context,
    readme_block,
    render,
    with_readme_block,
)
from mad_data.cli_help import EXAMPLES
from mad_data.core.moved import MOVED

ROOT = Path(__file__).resolve().parents[1]
# the checkout's files, not the installed package's neighbours (CI installs the package, not editable)
PAGE, README = ROOT / "docs" / "cli.md", ROOT / "README.md"
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
#: the exceptions of the click typer runs on (newer typers vendor their own)
_errors = sys.modules[typer.BadParameter.__module__]
_BLOCK = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)


def test_cli_md_is_what_the_generator_writes():
    assert PAGE.read_text(encoding="utf-8") == render(), f"docs/cli.md is stale: run `{REGENERATE}`"


def test_readme_command_table_is_generated():
    readme = README.read_text(encoding="utf-8")
    assert readme_block() in readme, f"README.md's command table is stale: run `{REGENERATE}`"
    assert with_readme_block(readme) == readme
    for name in ("build", "validate", "sample", "evaluate", "prompts", "report", "ingest", "inspect", "init"):
        assert f"| [`mad-data {name}`](docs/cli.md#mad-data-{name}) |" in readme


def test_the_module_prints_the_page():
    done = subprocess.run([sys.executable, "-m", "mad_data.cli_docs"], capture_output=True, text=True, check=True)
    assert done.stdout == render()


def test_every_option_of_every_command_is_on_the_page():
    page = render()
    assert list(commands()) == list(EXAMPLES)
    for name, command in commands().items():
        assert f"\n## `mad-data {name}`\n" in page
        assert (command.help or "").strip(), name
        for param in command.params:
            assert (param.help or "").strip(), f"{name} {param.name} has no help"
            for opt in param.opts if param.param_type_name == "option" else []:
                assert re.search(rf"\| `[^`]*{re.escape(opt)}\b[^`]*` \|", page), f"{name} {opt}"
    assert "| `--rate <float>` | `10.0` | resampling rate of the tidy telemetry, in Hz |" in page
    assert "| `LOG <path>` | required | one CAN log (BLF, ASC, candump, CSV, TRC, MF4, SQLite) |" in page
    assert "| `-q, --quiet` | off |" in page
    # the placeholders and usage lines are the page's own, whatever click renders (PATH before 8.2)
    assert "| `RAW <path>` | `raw` | raw study folder |" in page
    assert "| `--channel CHANNEL=MESSAGE.SIGNAL` | required |" in page
    assert "| `-j, --jobs <int>` | none |" in page
    assert "\nUsage: mad-data evaluate [OPTIONS] RUNS\n" in page
    assert "\nUsage: mad-data validate [OPTIONS] [RAW]\n" in page


def test_placeholders_come_from_the_python_types():
    # typing.Optional on purpose: _kind reads both spellings (cli.py writes X | None)
    kinds = (Path, Optional[int], int | None, list[str], float, Optional[list[Path]])  # noqa: UP045
    assert [_kind(t) for t in kinds] == [
        "<path>",
        "<int>",
        "<int>",
        "<str>",
        "<float>",
        "<path>",
    ]


def test_every_help_ends_with_its_examples():
    runner = cli_runner()
    for name in commands():
        done = runner.invoke(app, [name, "--help"])
        assert done.exit_code == 0, done.output
        tail = done.output.rstrip().split("\n  Example:\n\n", 1)
        assert len(tail) == 2, f"mad-data {name} --help has no Example:"
        assert [line.strip() for line in tail[1].splitlines()] == EXAMPLES[name]


def _parse(line: str, *, partial: bool) -> str | None:
    """What is wrong with the command line ``mad-data ...`` (None when it parses). ``partial``:
    a mention in prose, which may leave out a required argument or show ``[--opt X]``."""
    words = shlex.split(line.replace("[", " ").replace("]", " ").replace("…", " "))
    assert words[0] == "mad-data"
    if words[1:] in ([], ["--version"]) or words[1] == "COMMAND":
        return None
    found = commands().get(words[1])
    if found is None:
        return f"no command {words[1]!r}"
    try:
        found.make_context(words[1], words[2:], parent=context(words[1], found).parent)
    except _errors.MissingParameter:
        return None if partial else f"{line}: a required argument is missing"
    except _errors.BadParameter as exc:  # a placeholder (`--jobs N`) where a value goes
        return None if partial else f"{line}: {exc}"
    except _errors.UsageError as exc:
        if partial and "requires an argument" in str(exc):
            return None
        return f"{line}: {exc}"
    return None


def _shell_commands(text: str):
    """``mad-data ...`` command lines of the shell blocks (continuations joined, comments cut)."""
    text = text.replace("\\\n", " ")
    for line in text.splitlines():
        line = re.sub(r"\s#.*", "", line)
        for segment in re.split(r"&&|\|\||;|\|", line):
            if segment.strip().startswith("mad-data "):
                yield segment.strip()


def _mentions():
    """(file, command line, partial) of every mad-data command the docs show."""
    for path in DOCS:
        text = path.read_text(encoding="utf-8")
        for lang, body in _BLOCK.findall(text):
            if lang in ("", "sh", "bash", "console", "shell"):
                yield from ((path.name, cmd, False) for cmd in _shell_commands(body))
        prose = _BLOCK.sub("", text)
        for span in re.findall(r"`(mad-data [^`]*)`", prose):
            yield path.name, " ".join(span.split()), True


def test_every_command_line_in_the_docs_exists_with_its_flags():
    mentions = list(_mentions())
    assert len(mentions) > 60
    problems = [f"{name}: {problem}" for name, line, partial in mentions if (problem := _parse(line, partial=partial))]
    assert problems == []


def test_the_parser_catches_wrong_commands_and_flags():
    # click's own wording: "argument" before 8.2, "argument(s)" after
    assert re.search(
        r"unexpected extra argument(s|\(s\))? \(study\)$", _parse("mad-data build study --out processed", partial=True)
    )
    assert "No such option: --frobnicate" in _parse("mad-data report --frobnicate", partial=True)
    assert _parse("mad-data evaluate --jobs 2", partial=True) is None
    assert _parse("mad-data evaluate --jobs 2", partial=False).endswith("a required argument is missing")
    assert _parse("mad-data evaluate RUNS [--jobs N]", partial=True) is None
    assert "valid integer" in _parse("mad-data evaluate RUNS --jobs N", partial=False)
    assert _parse("mad-data pipeline", partial=True) == "no command 'pipeline'"


def _python_blocks():
    for path in DOCS:
        for lang, body in _BLOCK.findall(path.read_text(encoding="utf-8")):
            if lang in ("python", "py"):
                yield path.name, body


def test_every_mad_data_name_in_the_python_snippets_imports_from_its_current_home():
    blocks = list(_python_blocks())
    assert {name for name, _ in blocks} >= {"README.md", "evaluate.md", "report.md", "demonstrations.md"}
    imported = []
    for name, body in blocks:
        for node in ast.walk(ast.parse(body, filename=name)):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("mad_data"):
                assert node.module not in MOVED, f"{name}: {node.module} is deprecated: use {MOVED[node.module]}"
                module = importlib.import_module(node.module)
                for alias in node.names:
                    assert hasattr(module, alias.name), f"{name}: {node.module} has no {alias.name}"
                    imported.append(f"{node.module}.{alias.name}")
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.startswith("mad_data"):
                        assert alias.name not in MOVED, f"{name}: {alias.name} is deprecated"
                        importlib.import_module(alias.name)
    assert "mad_data.study_plan.plan.plan" in imported


#: the order the snippets run in: each page's snippets may read what the earlier ones wrote
_RUN_ORDER = ["README.md", "evaluate.md", "demonstrations.md", "humaneval.md", "report.md", "fleet.md"]


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """A folder holding a link to the bundled raw/ (read only), where the snippets write."""
    where = tmp_path_factory.mktemp("snippets")
    (where / "raw").symlink_to(ROOT / "raw", target_is_directory=True)
    return where


def _run_snippets(page: str, where: Path, capsys) -> str:
    bodies = [body for name, body in _python_blocks() if name == page]
    assert bodies, page
    previous = Path.cwd()
    os.chdir(where)
    try:
        for body in bodies:
            exec(compile(body, page, "exec"), {"__name__": "__snippet__"})
    finally:
        os.chdir(previous)
    return capsys.readouterr().out


@pytest.mark.slow
def test_the_python_snippets_run(workspace, capsys):
    outputs = {page: _run_snippets(page, workspace, capsys) for page in _RUN_ORDER if page != "fleet.md"}
    # the values the snippets' comments promise
    assert '"Situation": ' in outputs["README.md"]
    assert "{'ok': 20, 'partial': 3, 'failed': 1}" in outputs["evaluate.md"]
    assert "Good example (01)" in outputs["demonstrations.md"]
    assert (workspace / "report" / "index.html").is_file()


@pytest.mark.slow
@pytest.mark.dask
def test_the_fleet_snippets_run(workspace, capsys):
    pytest.importorskip("dask.distributed")
    if not (workspace / "processed").exists():
        _run_snippets("README.md", workspace, capsys)
    _run_snippets("fleet.md", workspace, capsys)
    assert (workspace / "results" / "metrics.json").is_file()


def test_every_package_path_the_docs_name_exists():
    named = {
        (path.name, found)
        for path in DOCS
        for found in re.findall(r"(mad_data/[\w/.-]*\w)", path.read_text(encoding="utf-8"))
    }
    assert ("demonstrations.md", "mad_data/demos/templates/driver.txt") in named
    assert [f"{page}: {found}" for page, found in sorted(named) if not (ROOT / found).exists()] == []
