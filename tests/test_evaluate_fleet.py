"""Fleet-scale evaluation: the gpt answers are spilled to disk chunk by chunk and written back
part by part, with the same bytes as when the whole table was held; the per-step parts are
written where the run is scored; the fleet benchmark's pandas reference agrees with the
evaluator on every run."""

import gc
import sys
from pathlib import Path

import pandas as pd
import pytest

from mad_data.core.writers import write_csv, write_csv_parts
from mad_data.evaluate import api, load_options, run_evaluation
from mad_data.evaluate.gptstats import ANSWER_COLUMNS
from mad_data.sample.runs import write_runs

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import fleet_evaluate  # noqa: E402


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sample") / "runs"
    write_runs(folder)
    return folder


def test_chunked_answers_give_the_same_bytes_and_the_spill_goes_with_the_evaluation(runs, tmp_path, monkeypatch):
    options, config = load_options(None, runs)
    options = options.model_copy(update={"figures": False})
    whole = run_evaluation(runs, tmp_path / "whole", options, config_file=config)
    monkeypatch.setattr(api, "CHUNK_RUNS", 5)  # 24 runs in batches of 6: a part a batch, conditions split across them
    chunked = run_evaluation(runs, tmp_path / "chunked", options, jobs=2, config_file=config)
    assert whole.files == chunked.files
    for rel in whole.files:
        assert (tmp_path / "whole" / rel).read_bytes() == (tmp_path / "chunked" / rel).read_bytes(), rel
    answers = pd.read_csv(tmp_path / "chunked" / "gpt_answers.csv")
    assert len(answers) > 1000 and answers["run_id"].is_monotonic_increasing

    evaluation = api.evaluate(runs, options)
    spill = evaluation.answer_parts.folder
    assert len(evaluation.answer_parts.parts) == 4 and spill.is_dir()
    assert evaluation.answers["run_id"].tolist() == answers["run_id"].tolist()
    fc = evaluation.answer_parts.frame("FC")
    assert set(fc["condition"]) == {"FC"} and len(fc) == (answers["condition"] == "FC").sum()
    del evaluation
    gc.collect()
    assert not spill.exists()


def test_write_csv_parts_is_write_csv_of_the_concatenation(tmp_path):
    a = pd.DataFrame({"x": [1.5, 2.25], "n": pd.array([1, None], dtype="Int64"), "s": ["a", "b,c"]})
    b = pd.DataFrame({"x": [3.0], "n": pd.array([None], dtype="Int64"), "s": ['q"uote']})
    write_csv(pd.concat([a, b], ignore_index=True), tmp_path / "whole.csv")
    write_csv_parts([a, pd.DataFrame(columns=a.columns), b], tmp_path / "parts.csv", list(a.columns))
    assert (tmp_path / "parts.csv").read_bytes() == (tmp_path / "whole.csv").read_bytes()
    write_csv_parts([], tmp_path / "empty.csv", ANSWER_COLUMNS)
    assert (tmp_path / "empty.csv").read_text() == ",".join(ANSWER_COLUMNS) + "\n"


def test_the_benchmarks_pandas_reference_agrees_with_the_evaluator(tmp_path):
    root = tmp_path / "runs"
    rows = fleet_evaluate.write_fleet(root, runs=24, pool=12)
    assert rows > 24 * 800  # about 15 wall-clock minutes at 1 Hz per run
    assert sum(1 for _ in root.glob("*/run-*")) == 24
    out = tmp_path / "out"
    options, config = load_options(None, root)
    run_evaluation(root, out, options.model_copy(update={"figures": False}), config_file=config)
    expected = fleet_evaluate.reference(root)
    assert len(expected) == 24
    assert fleet_evaluate.compare(out, expected) == []
    # and the comparison can fail: a reference that is off by one part in a million is caught
    first = next(iter(expected))
    expected[first]["mean_speed_mps"] *= 1 + 1e-6
    assert [p.split(":")[0] for p in fleet_evaluate.compare(out, expected)] == [f"{first} mean_speed_mps"]


def test_a_latency_between_datetimes_is_exact_to_the_microsecond(tmp_path):
    from mad_data.evaluate.readers import Problems
    from mad_data.evaluate.readers.gpt import read_gpt_log

    log = tmp_path / "gpt_log_1.csv"
    log.write_text(
        "time_s,time_r,message,response\n"
        '2024-06-11 06:14:17.052490,2024-06-11 06:14:18.779817,m,"{""Action"": ""stop""}"\n'
        '2024-06-11T06:14:17.000001+02:00,2024-06-11T04:14:17.500000+00:00,m,"{""Action"": ""stop""}"\n'
        '1718086452.25,1718086453.75,m,"{""Action"": ""stop""}"\n',
        encoding="utf-8",
    )
    answers = read_gpt_log(log, "gpt_log_1.csv", True, Problems())
    # was 1.7273271083831787: seconds since 1970 as floats keep only about a quarter microsecond
    assert [a.latency_s for a in answers] == [1.727327, 0.499999, 1.5]


def test_the_guideline_figure_of_a_fleet_draws_each_conditions_median_not_every_run(tmp_path, monkeypatch):
    from mad_data.core import figures
    from mad_data.evaluate import figures_coach

    drawn = {}
    real = figures.new_figure

    def spy(*args, **kwargs):
        figure = real(*args, **kwargs)
        drawn[len(drawn)] = figure
        return figure

    monkeypatch.setattr(figures_coach, "new_figure", spy)
    runs = [
        {"condition": code, "gpt": {"guideline_chars": [10 * k + i for k in range(1, 6)]}}
        for i in range(40)
        for code in ("FC", "MR")
    ]
    conditions = [{"condition": c, "gpt": {"coach_good": 1, "coach_bad": 1, "actions": {}}} for c in ("FC", "MR")]
    figures_coach.coach_figures(tmp_path, runs, conditions)
    growth = drawn[1].axes[0]
    assert [line.get_label() for line in growth.get_lines()] == ["FC", "MR"]  # 80 runs, two medians
    assert list(growth.get_lines()[0].get_ydata()) == [29.5, 39.5, 49.5, 59.5, 69.5]  # median of i = 0..39
    figures_coach.coach_figures(tmp_path, runs[:10], conditions)
    assert len(drawn[4].axes[0].get_lines()) == 10  # a study: one line per run
