"""One loader for mad-data.toml (issue 24, points 1 and 2), in two halves: core reads the file and
validates one table at a time (``core/config.py``); the study floor composes every table into
:class:`Config` (``study_plan/config.py``). The commands read the file whole through the study
floor, so ``evaluate --config`` and ``report --config`` refuse any table the build refuses, with
the build's line; the evaluator's and the report's library loaders, below the study plan, read
their own tables through core and refuse those (and a table no study file has)."""

import subprocess
import sys

import pytest

from conftest import RAW, cli_runner
from mad_data.cli import app
from mad_data.core import config as core_config
from mad_data.core.errors import ConfigError
from mad_data.evaluate.api import load_options
from mad_data.report.build import load_report_options
from mad_data.study_plan import config as study_config

BAD_RESAMPLE = '[evaluate]\ntime_base = "sim"\n\n[resample]\nrate_hz = -1\n'


def one_error(result) -> str:
    assert result.exit_code == 2, (result.exit_code, result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in result.stderr, result.stderr
    return lines[0]


def test_the_commands_refuse_a_table_the_build_refuses_with_the_builds_line(tmp_path):
    # the evaluator and the report read [evaluate] and [report] alone; their commands read the
    # file whole, as the build does, so a [resample] the build refuses is refused by all three
    raw = tmp_path / "raw"
    raw.mkdir()
    path = raw / "mad-data.toml"
    path.write_text(BAD_RESAMPLE, encoding="utf-8")
    runner = cli_runner()
    expected = f"error: {path}:5: resample.rate_hz: Input should be greater than 0"
    build = one_error(runner.invoke(app, ["build", "--raw", str(raw), "--out", str(tmp_path / "out"), "--quiet"]))
    evaluate = one_error(
        runner.invoke(app, ["evaluate", str(RAW / "runs"), "--config", str(path), "--out", str(tmp_path / "r")])
    )
    report = one_error(runner.invoke(app, ["report", "--config", str(path), "--out", str(tmp_path / "rep")]))
    assert build == evaluate == report == expected
    assert not (tmp_path / "r").exists() and not (tmp_path / "rep").exists()


def test_the_library_loaders_refuse_their_own_tables_with_the_line(tmp_path):
    path = tmp_path / "mad-data.toml"
    path.write_text('[study]\nname = "x"\n\n[evaluate]\ntime_base = "moon"\n\n[report]\ndpi = 0\n', encoding="utf-8")
    with pytest.raises(ConfigError) as caught:
        load_options(path)
    assert str(caught.value).startswith(f"{path}:5: evaluate.time_base: Input should be ")
    with pytest.raises(ConfigError) as caught:
        load_report_options(path)
    assert str(caught.value) == f"{path}:8: report.dpi: Input should be greater than or equal to 50"


def test_the_library_loaders_leave_the_studys_tables_to_the_study_floor(tmp_path):
    path = tmp_path / "mad-data.toml"
    path.write_text(BAD_RESAMPLE, encoding="utf-8")
    assert load_options(path)[0].time_base == "sim"  # [resample] is the build's (and the commands')
    assert load_report_options(path) == (core_config.ReportSection(), core_config.HumanEvalSection())
    with pytest.raises(ConfigError, match=r"mad-data.toml:5: resample.rate_hz: Input should be greater than 0"):
        study_config.load_config_file(path)


def test_a_table_no_study_file_has_and_a_file_that_is_no_toml_are_refused_below_too(tmp_path):
    path = tmp_path / "mad-data.toml"
    path.write_text('[study]\nname = "x"\n\n[evalute]\ntime_base = "sim"\n', encoding="utf-8")
    for load in (load_options, load_report_options, study_config.load_config_file):
        with pytest.raises(ConfigError) as caught:
            load(path)
        assert str(caught.value) == f"{path}:4: evalute: Extra inputs are not permitted"
    path.write_text("[evaluate\n", encoding="utf-8")
    for load in (load_options, load_report_options, study_config.load_config_file):
        with pytest.raises(ConfigError, match=r"mad-data.toml:1: not valid TOML"):
            load(path)


def test_one_table_below_is_the_composed_configs_table():
    runs_file = RAW / "runs" / "mad-data.toml"
    whole = study_config.load_config_file(runs_file)
    options, path = load_options(None, RAW / "runs")
    assert path == runs_file
    assert options == whole.evaluate == study_config.evaluate_options(None, RAW / "runs")[0]
    assert options.fixed_step_s == 0.0014 and options.fixed_step_s_by_condition["DC"] == 0.0015
    study = study_config.load_config(RAW)
    assert load_report_options(RAW / "mad-data.toml") == (study.report, study.humaneval)
    assert study_config.report_options(RAW / "mad-data.toml") == (study.report, study.humaneval)


def test_core_names_the_tables_the_composed_config_has():
    assert tuple(study_config.Config.model_fields) == core_config.TABLES


def test_below_the_study_plan_nothing_loads_the_composed_config():
    # the engine, the evaluator, the report and the demonstrations stage read one table each
    code = (
        "import sys, mad_data.engine.runner, mad_data.evaluate.api, mad_data.report.build, mad_data.demos.stage, "
        "mad_data.core.roster; print(sorted(m for m in sys.modules if m.startswith('mad_data.study_plan')))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"
    assert not hasattr(core_config, "Config") and not hasattr(core_config, "load_config")


def test_the_demonstrations_worker_reads_its_tables_with_the_overrides(tmp_path):
    from mad_data.demos.stage import stage_options

    path = tmp_path / "mad-data.toml"
    path.write_text("[demos]\nk_risky = 3\n\n[resample]\nrate_hz = -1\n", encoding="utf-8")
    options, demos = stage_options(tmp_path, (("demos.k_risky", 5),))
    assert (options.folder, demos.k_risky) == ("interviews", 5)


def test_the_old_names_still_import_from_where_they_are_now():
    import mad_data
    from mad_data.core.config import CONFIG_NAME, CanSection, StyleSection, declared, resolve_in  # noqa: F401
    from mad_data.core.options.study import StyleSection as study_style

    assert mad_data.Config is study_config.Config and mad_data.load_config is study_config.load_config
    assert StyleSection is study_style and CanSection.__module__ == "mad_data.core.options.can"
    assert study_config.resolve_in is resolve_in and study_config.CONFIG_NAME == CONFIG_NAME == "mad-data.toml"


def test_reading_the_config_one_table_at_a_time_loads_no_model_until_a_table_is_read():
    code = "import sys, mad_data.core.config; print(sorted(m for m in ('pydantic', 'mad_data.core.options') if m in sys.modules))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"  # before: pydantic and all 7 options modules
