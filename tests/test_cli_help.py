"""The help of every command: no text lost to markup, flags shown as flags, a help line for
every option, shell completion offered."""

import click
import pytest
import typer

from conftest import cli_runner
from mad_data.cli import app

COMMAND = typer.main.get_command(app)
NAMES = sorted(COMMAND.commands)


def test_every_command_is_listed_and_completion_is_available():
    assert {
        "build",
        "validate",
        "sample",
        "evaluate",
        "prompts",
        "report",
        "schemas",
        "ingest",
        "inspect",
        "init",
    } <= set(NAMES)
    result = cli_runner().invoke(app, ["--help"])
    assert result.exit_code == 0
    assert "--install-completion" in result.stdout and "--show-completion" in result.stdout


@pytest.mark.parametrize("name", NAMES)
def test_help_shows_every_option_with_text_and_no_bool_placeholder(name):
    result = cli_runner().invoke(app, [name, "--help"], terminal_width=200)
    assert result.exit_code == 0
    assert "<bool>" not in result.stdout
    for param in COMMAND.commands[name].params:
        assert param.help, f"{name}: {param.name} has no help text"
        if isinstance(param, click.Option):
            assert param.opts[-1] in result.stdout
            first_words = " ".join(param.help.split()[:3])
            assert first_words in " ".join(result.stdout.split()), f"{name}: help of {param.opts[-1]} not shown"


@pytest.mark.parametrize("name", ["build", "evaluate"])
def test_the_dask_install_hint_keeps_its_brackets(name):
    result = cli_runner().invoke(app, [name, "--help"], terminal_width=200)
    assert "pip install '.[dask]'" in result.stdout


def test_flags_are_shown_as_flags():
    result = cli_runner().invoke(app, ["build", "--help"], terminal_width=200)
    line = next(line for line in result.stdout.splitlines() if "--quiet" in line)
    assert line.split()[:2] == ["-q,", "--quiet"] and "no progress bar" in line
