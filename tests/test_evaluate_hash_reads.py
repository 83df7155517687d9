"""A run's input digests come from the bytes its readers parsed (each log is read once, and the
digests are the files' sha256: the files the readers do not read whole are hashed by a read);
the clean canbus reader's frame has the sample columns in order."""

from __future__ import annotations

import gzip

import pytest

from mad_data.core.files import sha256_file
from mad_data.evaluate import load_options, score
from mad_data.evaluate.layout import discover
from mad_data.evaluate.readers import hashing_reads, read_bytes
from mad_data.sample.runs import write_runs


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sample") / "runs"
    write_runs(folder)
    return folder


def test_logs_are_hashed_from_the_bytes_read_not_read_again(runs, monkeypatch):
    options, _ = load_options(None, runs)
    second_reads = []
    real = score.sha256_of
    monkeypatch.setattr(score, "sha256_of", lambda path: second_reads.append(path.name) or real(path))
    checked, scored = 0, 0
    for spec in discover(runs):
        second_reads.clear()
        result = score.score_run(str(runs), spec, options)
        for name, digest in result.inputs.items():
            assert digest == sha256_file(runs / name), name
            checked += 1
        if result.metrics["status"] == "ok" and spec.kind == "framework":
            # every log was read: only run.toml (the TOML loader's own read) is read again
            assert [name for name in second_reads if name != "run.toml"] == [], spec.run_id
            scored += 1
    assert checked > 40 and scored > 5


def test_a_gz_log_is_hashed_from_its_compressed_bytes(tmp_path):
    path = tmp_path / "log.csv.gz"
    path.write_bytes(gzip.compress(b"a,b\n1,2\n"))
    with hashing_reads() as read:
        assert read_bytes(path, "log.csv.gz") == b"a,b\n1,2\n"
    assert read == {}  # inflated bytes are not the file's: hashed by a read of the file
    plain = tmp_path / "log.csv"
    plain.write_bytes(b"x\n")
    with hashing_reads() as read:
        read_bytes(plain, "log.csv")
    assert read == {str(plain): sha256_file(plain)}
    read_bytes(plain, "log.csv")  # outside the context: nothing is collected
    assert len(read) == 1


def test_a_clean_canbus_log_gives_the_sample_columns_in_order():
    from mad_data.evaluate.readers.framework import SAMPLE_COLUMNS, _canbus_fast

    frame = _canbus_fast(b"timestamp,speed,throttle,brake\n10.0,36.0,0.5,0\n11.0,72.0,0.25,0.1\n", "km/h", 100.0, 5.0)
    assert list(frame.columns) == SAMPLE_COLUMNS
    assert [str(t) for t in frame.dtypes] == ["int64", "float64", "float64", "float64", "float64"]
    assert frame["line"].tolist() == [2, 3] and frame["speed_mps"].tolist() == [10.0, 20.0]
    assert frame["throttle_pct"].tolist() == [50.0, 25.0] and frame["brake_pct"].tolist() == [0.0, 0.1 * 100.0]
