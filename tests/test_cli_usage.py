"""Command-line mistakes as a newcomer makes them: one ``error:`` line (what click says, and where
the help is), exit 2, never a traceback, with whichever typer/click the bounds allow (typer >= 0.22
vendors its own click and raises its own exception classes, and needs no click installed)."""

import subprocess
import sys

import pytest

#: (arguments, what the one error line must say)
MISTAKES = [
    (["build", "--input", "study"], "No such option"),
    (["biuld"], "No such command 'biuld'"),
    (["build", "--jobs", "two"], "'--jobs'"),
    (["build", "study"], "unexpected extra argument"),
    (["build", "-j"], "requires an argument"),
    (["build", "--quiet=yes"], "--quiet"),
    (["validate", "a", "b"], "unexpected extra argument"),
    (["evaluate"], "Missing argument"),
    (["evaluate", "runs", "--jobs", "1.5"], "'--jobs'"),
    (["evaluate", "runs", "--executor"], "requires an argument"),
    (["ingest", "LOG"], "Missing option '--dbc'"),
    (["ingest", "LOG", "--dbc", "x.dbc", "--out", "t.csv"], "Missing option '--channel'"),
    (["ingest", "LOG", "--dbc", "x.dbc", "--channel", "a=B.C", "--out", "t.csv", "--rate", "fast"], "'--rate'"),
    (["ingest", "LOG", "--dbc", "x.dbc", "--channel", "a=B.C", "--out", "t.csv", "--bus", "one"], "'--bus'"),
    (["inspect"], "Missing argument"),
    (["init"], "Missing argument"),
    (["prompts"], "Missing option '--template'"),
    (["report", "--bogus"], "No such option"),
    (["schemas", "extra"], "unexpected extra argument"),
    (["sample", "--jobs", "-x"], "'--jobs'"),
]


def run(*args):
    return subprocess.run([sys.executable, "-m", "mad_data", *args], capture_output=True, text=True)


@pytest.mark.parametrize("args,says", MISTAKES, ids=[" ".join(a) for a, _ in MISTAKES])
def test_a_usage_error_is_one_error_line(args, says, tmp_path):
    done = run(*args)
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr and "Traceback" not in done.stdout
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), done.stderr
    assert says.lower() in lines[0].lower(), lines[0]


def test_a_misspelt_option_names_the_options_and_the_help():
    done = run("build", "--ouut", "x")
    assert done.returncode == 2
    assert done.stderr == (
        "error: No such option: --ouut (Possible options: --out, --quiet) (see 'python -m mad_data build --help')\n"
    )


def test_without_click_installed_a_usage_error_is_still_one_line():
    """typer >= 0.22 vendors click and does not install it; a fresh install may have none (asammdf's
    canmatrix brings it along only in some releases): the CLI must not need it."""
    pytest.importorskip("typer._click")
    code = (
        "import sys; sys.modules['click'] = None\n"  # import click raises ImportError
        "sys.argv = ['mad-data', 'build', '--ouut', 'x']\n"
        "from mad_data.__main__ import main\n"
        "main()\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith("error: No such option: --ouut") and len(done.stderr.splitlines()) == 1


def test_bare_command_prints_the_commands_without_a_traceback():
    done = run()
    assert done.returncode in (0, 2)  # click 8.2+ exits 2 for a group called bare, older 0
    out = done.stdout + done.stderr
    assert "Commands:" in out and "build" in out
    assert "Traceback" not in out


def test_the_usage_error_classes_include_typers_own():
    from mad_data.cli_compat import click_exceptions

    usage, aborts = click_exceptions()
    click = pytest.importorskip("click")

    assert click.ClickException in usage and click.exceptions.Abort in aborts
    try:
        from typer._click import exceptions as vendored
    except ImportError:
        return
    assert vendored.ClickException in usage


def test_a_click_copied_under_an_unknown_path_still_ends_in_its_exit_code(monkeypatch, capsys):
    """A typer that vendors click somewhere click_exceptions does not look: its usage errors and
    its Exit are still known by their classes' names, never a traceback."""
    from mad_data import cli

    class ClickException(Exception):
        exit_code = 2
        ctx = None

        def format_message(self):
            return "No such option: --ouut"

    class UsageError(ClickException):
        pass

    class Exit(RuntimeError):
        exit_code = 2

    for raised, expected in ((UsageError(), 2), (Exit(), 2)):

        def app(standalone_mode, raised=raised):
            raise raised

        monkeypatch.setattr(cli, "app", app)
        with pytest.raises(SystemExit) as ended:
            cli.main()
        assert ended.value.code == expected
    assert capsys.readouterr().err == "error: No such option: --ouut\n"
    monkeypatch.setattr(cli, "app", lambda standalone_mode: (_ for _ in ()).throw(ValueError("a bug")))
    with pytest.raises(ValueError):
        cli.main()
