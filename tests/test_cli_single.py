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

#: what a plain ingest or inspect run as a process imports none of
HEAVY = ("typer", "click", "pandas", "pydantic", "importlib.metadata", "importlib.resources")
#: the same arguments through typer's app (what every process ran before the fast path)
TYPER = "import sys\nfrom mad_data.cli import app\napp(sys.argv[1:], prog_name='mad-data')\n"
#: through the fast path, reporting what it imported
FAST = (
    f"import sys\nHEAVY = {HEAVY!r}\nfrom mad_data.cli_single import run_argv\n"
    "try:\n    run_argv(sys.argv[1:])\n"
    "finally:\n    print('MODULES', *(m for m in HEAVY if m in sys.modules), file=sys.stderr)\n"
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
    slow = run(TYPER, [*args, "--out", tmp_path / "slow.parquet"], tmp_path)  # and the database cached
    assert slow.returncode == 0, slow.stderr
    fast = run(FAST, [*args, "--out", tmp_path / "fast.parquet"], tmp_path)  # a warm run
    assert fast.returncode == 0, fast.stderr
    stderr, _, modules = fast.stderr.rpartition("MODULES")
    assert (tmp_path / "fast.parquet").read_bytes() == (tmp_path / "slow.parquet").read_bytes()
    assert fast.stdout.replace("fast.parquet", "slow.parquet") == slow.stdout
    assert stderr == slow.stderr
    assert extra == ["--json"] or slow.stdout.startswith("D01.blf: blf log read by")
    # neither typer nor click nor pandas nor pydantic; --json validates the report to dump it
    # (pydantic itself then imports importlib.metadata and importlib.resources)
    if extra == ["--json"]:
        assert "pydantic" in modules.split() and not {"typer", "click", "pandas"} & set(modules.split())
    else:
        assert modules.split() == []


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
    """argparse never reports: a call it cannot read goes to typer, whose click says what is wrong
    (in one ``error:`` line)."""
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
        lines = done.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and says in lines[0], done.stderr
        assert "Traceback" not in done.stderr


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


def test_the_plain_options_are_the_models_defaults():
    from mad_data.can.single import BOUNDS_DEFAULTS, CAN_DEFAULTS, RESAMPLE_DEFAULTS
    from mad_data.core.options.can import CanSection, ChannelBounds, ResampleSection

    for model, defaults in ((CanSection, CAN_DEFAULTS), (ChannelBounds, BOUNDS_DEFAULTS)):
        assert {k: model.model_fields[k].default for k in defaults} == defaults
    assert {k: ResampleSection.model_fields[k].default for k in RESAMPLE_DEFAULTS} == RESAMPLE_DEFAULTS
    # every field the decoding path could read has its plain value
    assert set(CAN_DEFAULTS) | {"database", "channels", "bus", "bounds", "drivers"} == set(CanSection.model_fields)
    assert set(RESAMPLE_DEFAULTS) | {"rate_hz"} == set(ResampleSection.model_fields)


GOOD = ({"speed_mps": "A.B", "brake_pct": "_x.y9"}, {"speed_mps": "kph"}, 2.5, 1, {"brake_pct": 255.0})


def test_plain_options_hold_the_values_the_models_hold():
    from mad_data.can.single import _plain_options, single_log_options

    plain = _plain_options(Path("x.dbc"), *GOOD)
    models = single_log_options(Path("x.dbc"), *GOOD)
    for got, want in zip(plain, models, strict=True):
        for name in type(want).model_fields:
            if name not in ("channels", "bounds"):
                assert getattr(got, name) == getattr(want, name), name
    assert vars(plain[0].bounds) == dict(models[0].bounds)
    for channel, spec in models[0].channels.items():
        mine = plain[0].channels[channel]
        assert (mine.signal, mine.message, mine.signal_name, mine.unit, mine.full_scale) == (
            spec.signal,
            spec.message,
            spec.signal_name,
            spec.unit,
            spec.full_scale,
        )
    assert plain[0].bus_for("LOG") == models[0].bus_for("LOG") == 1


@pytest.mark.parametrize(
    "change",
    [
        {"channels": {"speed_mps": "SPEED"}},
        {"channels": {"speed_mps": "A.B.C"}},
        {"channels": {"speed_mps": "A." + "b" * 10_000}},
        {"channels": {}},
        {"units": {"steering_deg": "deg"}},
        {"rate_hz": 0.0},
        {"rate_hz": 1000.5},
        {"rate_hz": float("nan")},
        {"full_scales": {"brake_pct": float("inf")}},
    ],
)
def test_a_value_the_models_might_refuse_is_left_to_them(change):
    """Never a plain section for a value the models refuse: they word the error."""
    from mad_data.can.single import _plain_options, single_log_options
    from mad_data.core.errors import InputError

    args = dict(zip(("channels", "units", "rate_hz", "bus", "full_scales"), GOOD, strict=True)) | change
    assert _plain_options(Path("x.dbc"), **args) is None
    with pytest.raises(InputError):
        single_log_options(Path("x.dbc"), **args)


@pytest.mark.skipif(not LOG.exists(), reason="the bundled sample log is not there")
def test_the_plain_report_is_the_record(tmp_path, monkeypatch):
    from mad_data.can.single import ingest_one, report_lines

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    channels = {"speed_mps": "VEHICLE_SPEED.SPEED", "brake_pct": "PEDALS.BRAKE"}
    kwargs = {"units": {"speed_mps": "kph"}, "full_scales": {"brake_pct": 50.0}}
    record = ingest_one(LOG, DBC, channels, tmp_path / "a.parquet", **kwargs)
    plain = ingest_one(LOG, DBC, channels, tmp_path / "b.parquet", plain=True, **kwargs)
    assert type(record.report).__name__ == "IngestReport" and type(plain.report).__name__ == "PlainIngestReport"
    assert plain.report.model_dump(mode="json") == record.report.model_dump(mode="json")
    assert plain.report.record() == record.report
    assert report_lines(plain.report) == report_lines(record.report)
    assert record.report.channel_ranges and record.report.warnings  # ranges and warnings compared, not empty
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "b.parquet").read_bytes()


def test_a_closed_standard_output_ends_quietly_in_1_as_clicks_does(capsys):
    """``mad-data inspect LOG | head -1`` of a long listing: typer's path exits 1 without a word."""
    from mad_data.cli_single import with_signals

    def call():
        raise BrokenPipeError(32, "Broken pipe")

    assert with_signals(call) == 1
    assert capsys.readouterr().err == ""
