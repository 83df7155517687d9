"""Every config of the built dataset card loads with Hugging Face `datasets`, offline."""

from __future__ import annotations

import pyarrow.parquet as pq
import pytest


def test_every_config_of_the_card_loads_with_datasets(built, tmp_path, monkeypatch):
    datasets = pytest.importorskip("datasets", reason="Hugging Face datasets is a test extra")
    monkeypatch.setenv("HF_DATASETS_OFFLINE", "1")
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf"))
    header = (built / "README.md").read_text(encoding="utf-8").split("---")[1]
    names = [line.split(": ", 1)[1] for line in header.splitlines() if line.startswith("- config_name: ")]
    assert names == ["drivers", "telemetry", "demonstrations"]
    loaded = {
        name: datasets.load_dataset(str(built), name, cache_dir=str(tmp_path / "cache"))["train"] for name in names
    }
    parts = sorted((built / "telemetry").glob("driver=*/part-0.parquet"))
    assert loaded["telemetry"].num_rows == sum(pq.ParquetFile(p).metadata.num_rows for p in parts)
    assert loaded["drivers"].num_rows == 24
    lines = sum(
        1 for f in (built / "demonstrations").glob("*.jsonl") for line in f.read_text("utf-8").splitlines() if line
    )
    assert loaded["demonstrations"].num_rows == lines
    assert loaded["telemetry"].column_names[0] == "driver_id"
    assert sorted(set(loaded["telemetry"]["driver_id"])) == [p.parent.name.split("=")[1] for p in parts]
    assert set(loaded["demonstrations"]["Action"]) <= {
        "stop",
        "lane_changing_left",
        "lane_changing_right",
        "normal_behavior",
        "maintain_speed",
        "speed_up",
        "speed_down",
    }
