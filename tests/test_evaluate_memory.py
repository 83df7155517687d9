"""What the calling process holds after scoring a fleet grows by a few hundred bytes a run, not by
run records (issue 25: flat memory), and the stores that keep the rest on disk give back what they
were given."""

from __future__ import annotations

import gc
import json
import os
import tracemalloc
from pathlib import Path

import pytest

from mad_data.evaluate import api
from mad_data.evaluate.api import load_options
from mad_data.evaluate.runstore import CompactRuns, InputDigests, write_metrics_json
from mad_data.sample.runs import CONFIG, PROFILES, _run

CODES = list(PROFILES)


def _fleet(root: Path, runs: int, pool: list[tuple[str, Path]]) -> Path:
    """``runs`` run folders hard-linked round-robin from the ``pool`` of generated ones."""
    for i in range(runs):
        code, source = pool[i % len(pool)]
        dest = root / code / f"run-{i:05d}"
        dest.mkdir(parents=True)
        for f in source.iterdir():
            os.link(f, dest / f.name)
    steps = "\n".join(f"{c} = {p['step']}" for c, p in PROFILES.items())
    (root / "mad-data.toml").write_text(CONFIG.format(steps=steps), encoding="utf-8")
    return root


@pytest.fixture(scope="module")
def pool(tmp_path_factory):
    base = tmp_path_factory.mktemp("pool")
    sources = []
    for i, code in enumerate(CODES):
        folder = base / code / f"p{i}"
        folder.mkdir(parents=True)
        for name, text in _run(code, 100 + i, 1000 + i, 17).items():
            (folder / name).write_text(text, encoding="utf-8")
        sources.append((code, folder))
    return sources


def _held_after_scoring(root: Path) -> int:
    """Bytes still allocated (tracemalloc) while the evaluation of ``root`` is held, after it."""
    options, config = load_options(None, root)
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        evaluation = api.evaluate(root, options, jobs=1, config_file=config)
        gc.collect()
        held = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    assert evaluation.summary.status_counts["ok"] == len(evaluation.runs)
    del evaluation
    return held


def test_the_calling_process_holds_no_per_run_records_after_scoring(pool, tmp_path):
    small_fleet = _fleet(tmp_path / "small", 32, pool)
    _held_after_scoring(small_fleet)  # warm: the first evaluation fills import-time caches
    small = _held_after_scoring(small_fleet)
    large = _held_after_scoring(_fleet(tmp_path / "large", 160, pool))
    per_run = (large - small) / (160 - 32)
    # a run record is ~3 KB as JSON (~13 KB as Python objects) and its input digests ~1 KB: what
    # stays is the columns of its scalars, its part file's path and its minute and collision rows
    assert per_run < 2000, f"{per_run:.0f} bytes held per run"


def _peak_while_evaluating(root: Path, out: Path) -> int:
    """The peak of what is allocated (tracemalloc) while ``root`` is scored and its outputs written."""
    options, config = load_options(None, root)
    options = options.model_copy(update={"figures": False})
    gc.collect()
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        api.write_outputs(api.evaluate(root, options, jobs=1, config_file=config), out, options)
        return tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()


def test_the_calling_process_peak_does_not_grow_with_the_runs(pool, tmp_path):
    # 64 and 192 runs: batches of 16 both (scored here, jobs=1: a batch's own scoring is in the peak)
    small_fleet = _fleet(tmp_path / "small", 64, pool)
    _peak_while_evaluating(small_fleet, tmp_path / "warm")  # the first evaluation fills import-time caches
    small = _peak_while_evaluating(small_fleet, tmp_path / "out-small")
    large = _peak_while_evaluating(_fleet(tmp_path / "large", 192, pool), tmp_path / "out-large")
    per_run = (large - small) / (192 - 64)
    # batches stream through: a batch's results (~13 KB a run) are stored before the next comes, the
    # run specs leave as their runs are given out and the tables in output order are not copied to be
    # sorted (holding a 256-run chunk's results at once, this was ~17 KB a run)
    assert per_run < 2000, f"{per_run:.0f} bytes a run more at the peak"


def test_compact_runs_give_back_each_value_with_its_type():
    records = [
        {"run_id": "DC/a", "status": "ok", "samples": 10, "mean": 1.5, "rate": None, "moved": True, "r": []},
        {"run_id": "DC/b", "status": "failed", "samples": None, "mean": None, "rate": 2, "moved": False, "r": ["x"]},
        {"run_id": "DN/c", "status": "ok", "samples": 2**70, "mean": 0.25, "rate": 0.5, "moved": None, "r": []},
        {"run_id": "DN/d", "status": "ok", "per_minute": [1], "notes": ["n"], "extra": 3},
    ]
    runs = CompactRuns(records)
    assert len(runs) == 4
    for got, want in zip(runs, records, strict=True):
        kept = {k: v for k, v in want.items() if k not in ("per_minute", "notes", "gpt")}
        assert dict(got) == kept
        assert [type(v) for v in got.values()] == [type(v) for v in kept.values()]
    assert runs[-1]["extra"] == 3 and "samples" not in runs[-1]
    with pytest.raises(KeyError):
        runs[0]["extra"]
    assert runs[1]["rate"] == 2 and type(runs[1]["rate"]) is int  # a column of ints and floats
    assert type(runs[0]["samples"]) is int and runs[2]["samples"] == 2**70


def test_input_digests_are_merged_in_path_order_into_metrics_json(tmp_path):
    digests = InputDigests()
    digests.add({"b/x.csv": "2", "a/z.csv": "1"})
    digests.add({"a/y.csv": "3", "b/x.csv": "2"})  # a file two runs share counts once
    digests.add({})
    assert list(digests.items()) == [("a/y.csv", "3"), ("a/z.csv", "1"), ("b/x.csv", "2")]
    head = {"runs": [], "provenance": {"config": {"inputs": {}}, "inputs": {}, "version": "1"}, "z": 1}
    runs = [{"run_id": "a", "v": 1.5}]
    write_metrics_json(head, runs, tmp_path / "m.json", digests.items())
    whole = {**head, "runs": runs, "provenance": {**head["provenance"], "inputs": dict(digests.items())}}
    assert (tmp_path / "m.json").read_text() == json.dumps(whole, indent=2, sort_keys=True) + "\n"
    write_metrics_json(head, runs, tmp_path / "e.json", iter(()))  # no inputs: the empty dict
    assert json.loads((tmp_path / "e.json").read_text())["provenance"]["inputs"] == {}
    digests.close()
    assert not digests.folder.exists()


def test_fleet_tables_written_in_slices_are_the_bytes_of_the_whole(tmp_path, monkeypatch):
    import pandas as pd

    from mad_data.core.writers import write_csv, write_csv_parts

    frame = pd.DataFrame(
        {
            "run_id": [f"DC/r{i}" for i in range(10)],
            "minute": pd.array([i if i % 3 else None for i in range(10)], dtype="Int64"),
            "mean_speed_mps": [i / 7 if i % 4 else float("nan") for i in range(10)],
            "detail": ["=x" if i == 5 else None for i in range(10)],
        }
    )
    from mad_data.evaluate import tables

    monkeypatch.setattr(tables, "_SLICE_ROWS", 3)
    assert len(list(api._slices(frame))) == 4
    write_csv(frame, tmp_path / "whole.csv")
    write_csv_parts(api._slices(frame), tmp_path / "parts.csv", list(frame.columns))
    assert (tmp_path / "parts.csv").read_bytes() == (tmp_path / "whole.csv").read_bytes()


def test_the_fleet_tables_are_not_held_while_the_evaluation_is(pool, tmp_path):
    # the per-minute and collision rows (~0.8 KB a run as frames) and the part files' paths (~0.1 KB)
    # are on disk (evaluate/spill.py); what stays per run is its compact record (~0.4 KB), its id
    # in the condition's record and the allocator's rounding: the starting code held ~1.7 KB a run
    small_fleet = _fleet(tmp_path / "small", 64, pool)
    _held_after_scoring(small_fleet)  # warm
    small = _held_after_scoring(small_fleet)
    large = _held_after_scoring(_fleet(tmp_path / "large", 320, pool))
    per_run = (large - small) / (320 - 64)
    assert per_run < 1300, f"{per_run:.0f} bytes held per run"


def test_a_fleet_table_out_of_order_is_written_sorted_with_the_bytes_of_the_whole(tmp_path):
    import pandas as pd

    from mad_data.core.writers import write_csv
    from mad_data.evaluate.batches import _sorted
    from mad_data.evaluate.spill import FleetTable

    columns = ["run_id", "condition", "minute", "mean_speed_mps"]
    rows = [("DN/b", "DN", 0, 1.0), ("DC/a", "DC", 1, None), ("DC/a", "DC", 0, 2.5)]
    table = FleetTable(columns, ("run_id", "minute"), ("mean_speed_mps",))
    for row in rows:  # a chunk each; the second starts before the first in output order
        table.add(pd.DataFrame([row], columns=columns))
    assert not table.in_order and table.rows == 3
    table.write_csv(tmp_path / "parts.csv")
    write_csv(_sorted(pd.DataFrame(rows, columns=columns), "run_id", "minute"), tmp_path / "whole.csv")
    assert (tmp_path / "parts.csv").read_text() == (tmp_path / "whole.csv").read_text()
    assert (tmp_path / "parts.csv").read_text().splitlines()[1:] == [
        "DC/a,DC,0,2.500000",
        "DC/a,DC,1,",
        "DN/b,DN,0,1.000000",
    ]
    assert table.of("DC", ["minute"])["minute"].tolist() == [1, 0]
    table.close()
    assert not table.parts.folder.exists()


def test_run_specs_are_held_packed_and_given_back_equal(tmp_path):
    from mad_data.evaluate.layout import RunSpec, pack, unpack

    specs = [
        RunSpec(
            "DC/r1",
            "DC",
            "DC/r1",
            {"canbus": ("DC/r1/canbus_log.csv",), "gpt": ("DC/r1/a.csv", "x/b.csv")},
            "DC/r1/run.toml",
        ),
        RunSpec("a.b", "MR", "runs.toml#a.b", {"telemetry": ("t/x.parquet",)}, None, 0.05, 7, "why"),
        RunSpec("FN", "FN", "FN", {}, None, problem="FN: no telemetry"),
    ]
    for spec in specs:
        assert unpack(pack(spec)) == spec
    assert sorted(pack(s) for s in specs) == [pack(specs[0]), pack(specs[2]), pack(specs[1])]  # DC, FN, MR


def test_a_run_id_twice_is_refused_naming_both(pool, tmp_path):
    from mad_data.core.errors import InputError
    from mad_data.evaluate.layout import discover

    root = tmp_path / "runs"
    for folder in ("DC", "demonstrations-cautious"):
        (root / folder / "r1").mkdir(parents=True)
        (root / folder / "r1" / "canbus_log.csv").write_text("x\n")
    with pytest.raises(InputError) as info:
        discover(root)
    assert str(info.value).endswith("run id DC/r1 twice (also DC/r1)")
    assert "demonstrations-cautious/r1" in str(info.value)


def test_the_spilled_tables_are_read_back_on_the_c_heap(pool, tmp_path, monkeypatch):
    # Arrow's default pool (mimalloc/jemalloc) keeps what it frees: reading the spilled answers back
    # a condition at a time grew the calling process's peak by ~8 KB a run of the fleet (3,000 runs:
    # 274 MB; 235 MB on the system pool, docs/fleet.md); evaluate and write_outputs take the system pool
    import pyarrow as pa

    from mad_data.evaluate import aggregate as aggregate_module

    root = _fleet(tmp_path / "runs", 16, pool)
    options, config = load_options(None, root)
    options = options.model_copy(update={"figures": False})
    retaining = pa.default_memory_pool()
    seen = []
    summary = aggregate_module.gpt_stats_parts

    def recording(parts, with_series=True):
        seen.append(pa.default_memory_pool().backend_name)
        return summary(parts, with_series)

    monkeypatch.setattr(aggregate_module, "gpt_stats_parts", recording)
    evaluation = api.evaluate(root, options, jobs=1, config_file=config)
    assert evaluation.summary.status_counts["ok"] == 16
    assert seen and set(seen) == {"system"}
    assert pa.default_memory_pool().backend_name == retaining.backend_name  # the pool before again


def test_a_conditions_gpt_summary_added_up_in_parts_is_the_summary_of_the_whole():
    import numpy as np
    import pandas as pd

    from mad_data.evaluate.gptstats import gpt_stats, gpt_stats_parts

    rng = np.random.default_rng(5)
    n = 500
    whole = pd.DataFrame(
        {
            "role": rng.choice(["driver", "coach", "unknown"], n),
            "parse": rng.choice(["json", "repaired", "failed"], n),
            "action": rng.choice(["accelerate", "brake", "keep", "other", "jump"], n),
            "evaluation": rng.choice(["good", "bad", None], n),
            "latency_s": np.where(rng.random(n) < 0.1, np.nan, rng.gamma(2.0, 0.7, n)),
            "guideline_chars": pd.array(np.where(rng.random(n) < 0.2, None, rng.integers(0, 4000, n)), dtype="Int64"),
        }
    )
    cuts = [0, 1, 1, 77, 260, 261, n]  # an empty part and parts of one row among them
    parts = [whole.iloc[a:b] for a, b in zip(cuts, cuts[1:], strict=False)]
    for series in (False, True):
        assert gpt_stats_parts(iter(parts), with_series=series) == gpt_stats(whole, with_series=series)
    assert gpt_stats_parts([whole.iloc[:0]]) is None
