"""``mad-data ingest`` and ``inspect`` as a process run without typer (mad_data.cli_single): the
same output file bytes, report lines, error lines and exit codes as typer's commands, and help and
usage errors still click's (left to typer)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from mad_data.cli_single import parse_single

REPO = Path(__file__).resolve().parents[1]
LOG = REPO / "raw" / "can" / "D01.blf"
DBC = REPO / "raw" / "can" / "vehicle.dbc"
CHANNELS = ["--channel", "speed_mps=VEHICLE_SPEED.SPEED", "--channel", "throttle_pct=PEDALS.THROTTLE"]

#: the same arguments through typer's app (what every process ran before the fast path)
TYPER = "import sys\nfrom mad_data.cli import app\napp(sys.argv[1:], prog_name='mad-data')\n"
#: through the fast path, reporting what it imported
FAST = (
    "import sys\nfrom mad_data.cli_single import run_argv\n"
    "try:\n    run_argv(sys.argv[1:])\n"
    "finally:\n    print('MODULES', *(m for m in ('typer', 'click', 'pandas') if m in sys.modules), file=sys.stderr)\n"
)


def run(script: str, args: list, tmp_path: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache"), "PYTHONPATH": str(REPO)}
    command = [sys.executable, "-c", script, *map(str, args)]
    return subprocess.run(command, capture_output=True, text=True, env=env, cwd=tmp_path, check=False)


def both(args: list, tmp_path: Path) -> tuple[subprocess.CompletedProcess, subprocess.CompletedProcess, str]:
    """``(typer's run, the fast path's run, the modules the fast path imported)``."""
    slow = run(TYPER, args, tmp_path)
    fast = run(FAST, args, tmp_path)
    stderr, _, modules = fast.stderr.rpartition("MODULES")
    fast.stderr = stderr
    return slow, fast, modules.strip()


@pytest.mark.skipif(not LOG.exists(), reason="the bundled sample log is not there")
@pytest.mark.parametrize("extra", [[], ["--json"], ["--rate", "5", "--unit", "speed_mps=kph"]])
def test_ingest_writes_the_same_bytes_and_report_as_the_typer_command(tmp_path, extra):
    args = ["ingest", LOG, "--dbc", DBC, *CHANNELS, *extra]
    slow, fast, modules = both([*args, "--out", tmp_path / "slow.parquet"], tmp_path)
    assert slow.returncode == 0, slow.stderr
    fast2 = run(FAST, [*args, "--out", tmp_path / "fast.parquet"], tmp_path)
    assert fast2.returncode == 0, fast2.stderr
    assert (tmp_path / "fast.parquet").read_bytes() == (tmp_path / "slow.parquet").read_bytes()
    assert fast2.stdout.replace("fast.parquet", "slow.parquet") == slow.stdout
    assert "D01.blf: blf log read by" in slow.stdout.splitlines()[0] or extra == ["--json"]
    assert modules == ""  # neither typer nor click nor pandas


@pytest.mark.skipif(not LOG.exists(), reason="the bundled sample log is not there")
def test_inspect_prints_the_same_lines_as_the_typer_command(tmp_path):
    for extra in ([], ["--json"]):
        slow, fast, modules = both(["inspect", LOG, "--dbc", DBC, *extra], tmp_path)
        assert (
            (fast.returncode, fast.stdout, fast.stderr)
            == (slow.returncode, slow.stdout, slow.stderr)
            == (
                0,
                slow.stdout,
                "",
            )
        )
        assert modules == ""


BAD = {
    "missing log": (
        ["ingest", "nope.blf", "--dbc", DBC, *CHANNELS, "--out", "t.parquet"],
        "error: nope.blf: CAN log not found",
    ),
    "bad channel pair": (
        ["ingest", LOG, "--dbc", DBC, "--channel", "speed_mps", "--out", "t.parquet"],
        "error: --channel: expected CHANNEL=VALUE, got 'speed_mps'",
    ),
    "unknown channel": (
        ["ingest", LOG, "--dbc", DBC, "--channel", "speed=VEHICLE_SPEED.SPEED", "--out", "t.parquet"],
        "error: --channel: unknown channel 'speed'; expected one of ",
    ),
    "inspect a missing log": (["inspect", "nope.blf"], "error: nope.blf: CAN log not found"),
}


@pytest.mark.parametrize("name", list(BAD))
def test_bad_input_is_the_same_one_error_line_and_exit_2(tmp_path, name):
    args, line = BAD[name]
    slow, fast, modules = both(args, tmp_path)
    assert fast.returncode == slow.returncode == 2
    assert fast.stdout == slow.stdout == ""
    assert fast.stderr == slow.stderr
    assert fast.stderr.splitlines()[0].startswith(line), fast.stderr
    assert len(fast.stderr.splitlines()) == 1 and "Traceback" not in fast.stderr
    assert not (tmp_path / "t.parquet").exists()


@pytest.mark.parametrize(
    "args, says",
    [
        (["ingest", "LOG", "--dbc", "x.dbc", "--chanel", "a=B.C", "--out", "t.csv"], "No such option: --chanel"),
        (["ingest", "LOG", "--dbc", "x.dbc", "--chan", "a=B.C", "--out", "t.csv"], "No such option: --chan"),
        (["ingest", "LOG", "--dbc", "x.dbc", "--channel", "a=B.C", "--out", "t.csv", "--rate", "fast"], "'--rate'"),
        (["ingest", "LOG", "--channel", "a=B.C", "--out", "t.csv"], "Missing option '--dbc'"),
        (["inspect", "a.blf", "b.blf"], "unexpected extra argument"),
    ],
)
def test_a_usage_error_is_clicks_through_every_entry_point(tmp_path, args, says):
    """argparse never reports: a call it cannot read goes to typer, whose click says what is wrong."""
    assert parse_single(args) is None
    for entry in (["-m", "mad_data"], ["-m", "mad_data.cli"]):
        done = subprocess.run(
            [sys.executable, *entry, *args],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            check=False,
            env={**os.environ, "PYTHONPATH": str(REPO)},
        )
        assert done.returncode == 2, done.stderr
        errors = [line for line in done.stderr.splitlines() if line.startswith("Error: ")]
        assert len(errors) == 1 and says in errors[0], done.stderr
        assert done.stderr.startswith("Usage: ") and "Traceback" not in done.stderr


def test_help_is_typers():
    done = subprocess.run(
        [sys.executable, "-m", "mad_data", "ingest", "--help"],
        capture_output=True,
        text=True,
        check=False,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("Usage: ") and "--channel CHANNEL=MESSAGE.SIGNAL" in done.stdout
    assert "Example:" in done.stdout


def test_parse_single_reads_what_the_typer_command_reads():
    command, options = parse_single(
        [
            "ingest",
            "a.blf",
            "--dbc=x.dbc",
            "--channel",
            "a=B.C",
            "-q",
            "--channel",
            "b=C.D",
            "--bus",
            "-1",
            "--out",
            "o.parquet",
            "--full-scale",
            "brake_pct=255",
            "--rate",
            "2.5",
            "--force",
        ]
    )
    assert command == "ingest"
    assert vars(options) == {
        "log": Path("a.blf"),
        "json_output": False,
        "dbc": Path("x.dbc"),
        "channel": ["a=B.C", "b=C.D"],
        "unit": [],
        "full_scale": ["brake_pct=255"],
        "rate": 2.5,
        "bus": -1,
        "out": Path("o.parquet"),
        "quiet": True,
        "force": True,
    }
    assert vars(parse_single(["inspect", "a.blf"])[1]) == {"log": Path("a.blf"), "json_output": False, "dbc": None}
    for left_to_typer in (["build"], ["ingest", "--help"], ["--version"], ["inspect"], ["inspect", "a", "--dbc"]):
        assert parse_single(left_to_typer) is None, left_to_typer


def test_the_console_script_is_the_entry_that_skips_typer():
    import tomllib

    scripts = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["mad-data"] == "mad_data.__main__:main"
