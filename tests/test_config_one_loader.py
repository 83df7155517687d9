"""One loader for mad-data.toml (issue 24, point 2): the evaluator and the report read their tables
from the same :class:`Config` the build and validate load, so ``Config.evaluate`` is what the
evaluator uses and a file one command accepts no other refuses."""

import pytest

from conftest import RAW
from mad_data.core import config as config_module
from mad_data.core.errors import ConfigError
from mad_data.evaluate.api import load_options
from mad_data.report.build import load_report_options


def test_the_evaluator_and_the_report_read_through_load_config_file(monkeypatch):
    calls = []
    real = config_module.load_config_file

    def spy(path, *args, **kwargs):
        calls.append(path.name)
        return real(path, *args, **kwargs)

    monkeypatch.setattr(config_module, "load_config_file", spy)
    options, path = load_options(None, RAW / "runs")
    assert path == RAW / "runs" / "mad-data.toml"
    assert options == real(path).evaluate  # Config.evaluate is the evaluator's options
    assert options.fixed_step_s == 0.0014 and options.fixed_step_s_by_condition["DC"] == 0.0015
    report, humaneval = load_report_options(RAW / "mad-data.toml")
    study = real(RAW / "mad-data.toml")
    assert (report, humaneval) == (study.report, study.humaneval)
    assert calls == ["mad-data.toml", "mad-data.toml"]


def test_a_table_the_build_refuses_is_refused_by_the_evaluator_and_the_report_too(tmp_path):
    # before: the evaluator read [evaluate] alone and the report [report] and [humaneval] alone,
    # so a file whose [resample] the build refuses passed both
    path = tmp_path / "mad-data.toml"
    path.write_text('[evaluate]\ntime_base = "sim"\n\n[resample]\nrate_hz = -1\n', encoding="utf-8")
    for load in (lambda: load_options(path), lambda: load_report_options(path)):
        with pytest.raises(ConfigError) as caught:
            load()
        assert str(caught.value) == f"{path}:5: resample.rate_hz: Input should be greater than 0"


def test_a_bad_evaluate_option_names_its_line_through_the_one_loader(tmp_path):
    path = tmp_path / "mad-data.toml"
    path.write_text('[study]\nname = "x"\n\n[evaluate]\ntime_base = "moon"\n', encoding="utf-8")
    with pytest.raises(ConfigError, match=r"mad-data.toml:5: evaluate.time_base: "):
        load_options(path)
