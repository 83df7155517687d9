"""Run records go to disk as they are scored, and the outputs streamed from them are the bytes the
whole-table writers give (issue 25: flat memory in the calling process)."""

from __future__ import annotations

import json

import pytest

from mad_data.core.writers import write_csv
from mad_data.evaluate import api
from mad_data.evaluate.api import load_options, run_evaluation, run_table
from mad_data.evaluate.runstore import CompactRun, RunStore
from mad_data.sample.runs import write_runs


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sample") / "runs"
    write_runs(folder)
    return folder


def test_run_records_are_on_disk_before_the_next_batch_is_scored(runs, tmp_path, monkeypatch):
    stored_at_call: list[int] = []
    stores: list[RunStore] = []
    original_add, original_score = RunStore.add_texts, api._score_batch

    def add(self, line, body):  # the records come as the texts the workers made of them
        if self not in stores:
            stores.append(self)
        original_add(self, line, body)

    def score(*args, **kwargs):  # what the store holds each time a batch is scored
        stored_at_call.append(len(stores[0]) if stores else 0)
        return original_score(*args, **kwargs)

    monkeypatch.setattr(RunStore, "add_texts", add)
    monkeypatch.setattr(api, "_score_batch", score)
    options, config = load_options(None, runs)
    result = run_evaluation(runs, tmp_path / "out", options, jobs=1, config_file=config)
    # 24 runs in batches of 6 (four a worker): each batch's records were written before the next was scored
    assert stored_at_call == [0, 6, 12, 18]
    # what stays in memory is the compact record: no per-minute series, notes or gpt summary
    assert len(result.runs) == 24 and all(isinstance(r, CompactRun) for r in result.runs)
    assert not {"per_minute", "notes", "gpt"} & set(result.runs[0])
    assert result.runs[0]["run_id"] == "DC/run-01" and dict(result.runs[0])["samples"] == 874
    with pytest.raises(TypeError):
        result.runs[0]["samples"] = 0  # read-only: the pooling reads, never writes
    # the whole evaluation is still there when asked for, read back from metrics.json
    assert len(result.metrics.runs) == 24 and result.metrics.runs[0].per_minute


def test_streamed_metrics_and_run_table_equal_the_whole_table_writers(runs, tmp_path):
    options, config = load_options(None, runs)
    out = tmp_path / "out"
    run_evaluation(runs, out, options, jobs=2, config_file=config)
    whole = api.evaluate(runs, options, jobs=1, config_file=config).metrics  # every run record, as one model
    dumped = whole.model_dump(mode="json")
    expected_json = json.dumps(dumped, indent=2, sort_keys=True, ensure_ascii=False) + "\n"
    assert (out / "metrics.json").read_text(encoding="utf-8") == expected_json
    write_csv(run_table(whole, dumped), tmp_path / "runs.csv")
    assert (out / "runs.csv").read_bytes() == (tmp_path / "runs.csv").read_bytes()
    # the failed run's empty counts make those columns floats in both (whole numbers as 118620.000000)
    header, first = (out / "runs.csv").read_text().splitlines()[:2]
    assert dict(zip(header.split(","), first.split(","), strict=False))["ticks"] == "118620.000000"


def test_an_evaluation_without_runs_in_the_store_writes_an_empty_list(tmp_path):
    from mad_data.evaluate.runstore import write_metrics_json

    head = {"b": 1, "runs": [], "a": {"x": [1, 2]}}
    write_metrics_json(head, [], tmp_path / "m.json")
    assert (tmp_path / "m.json").read_text() == json.dumps(head, indent=2, sort_keys=True) + "\n"
    runs = [{"z": "é", "per_minute": [{"m": 0, "v": 1.5}]}, {"z": None, "per_minute": []}]
    write_metrics_json(head, runs, tmp_path / "m.json")
    want = json.dumps({**head, "runs": runs}, indent=2, sort_keys=True, ensure_ascii=False) + "\n"
    assert (tmp_path / "m.json").read_text(encoding="utf-8") == want
