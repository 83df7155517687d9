"""The publishable dataset: card, Croissant 1.1 (validated by mlcroissant), SHA256SUMS."""

from __future__ import annotations

import hashlib
import itertools
import json
import shutil
from pathlib import Path

import pandas as pd
import pytest

from conftest import PROCESSED
from mad_data.core.errors import InputError
from mad_data.core.writers import write_parquet
from mad_data.dataset.card import DatasetSection, size_category, unstated, write_dataset_card

DEMOS = [
    {
        "Situation": "Turning at a junction: poor view into the side street.",
        "Reasoning": "Something could come out.",
        "Action": "speed_down",
        "style": "cautious",
        "rank": 1,
        "driver_id": "D08",
        "condition": "turning",
        "provenance": {"source": "interviews/D08.txt", "line": 40},
    },
    {
        "Situation": "Entering the main road: a short merge lane.",
        "Reasoning": "I wanted in before the truck.",
        "Action": "speed_up",
        "style": "risky",
        "rank": 1,
        "driver_id": "D03",
        "condition": "entering_main_road",
        "provenance": {"source": "interviews/D03.txt", "line": 12},
    },
]


@pytest.fixture()
def processed(tmp_path) -> Path:
    """A small built folder: the committed driver table and cohort, two drivers' telemetry, demonstrations."""
    folder = tmp_path / "processed"
    folder.mkdir()
    for name in ("drivers.csv", "drivers.parquet", "cohort.json"):
        shutil.copy(PROCESSED / name, folder / name)
    for driver in ("D03", "D08"):
        target = folder / "telemetry" / f"driver={driver}"
        target.mkdir(parents=True)
        part = pd.read_parquet(PROCESSED / "telemetry" / f"driver={driver}" / "part-0.parquet")
        if "driver_id" not in part:  # a processed/ built before telemetry rows named their driver
            part.insert(0, "driver_id", driver)
        write_parquet(part, target / "part-0.parquet")
        (folder / "ingest").mkdir(exist_ok=True)
        shutil.copy(PROCESSED / "ingest" / f"{driver}.json", folder / "ingest" / f"{driver}.json")
    (folder / "demonstrations").mkdir()
    for record in DEMOS:
        path = folder / "demonstrations" / f"{record['style']}.jsonl"
        path.write_text(json.dumps(record) + "\n", encoding="utf-8")
    return folder


def test_card_states_only_what_the_study_states(processed):
    write_dataset_card(processed, DatasetSection(), study_name="Lyon night drives")
    text = (processed / "README.md").read_text(encoding="utf-8")
    header = text.split("---\n")[1]
    assert header.startswith("license: unknown\ntask_categories:\n")  # no language claimed
    assert 'pretty_name: "Lyon night drives"' in header and "# Lyon night drives\n" in text
    assert "cc-by-4.0" not in text and "urban route" not in text and "\n- zh" not in header
    assert "Not stated: the study's `[dataset].license` is not set" in text
    assert "(languages: not stated)" in text
    document = json.loads((processed / "croissant.json").read_text(encoding="utf-8"))
    assert document["name"] == "Lyon night drives" and "license" not in document
    assert unstated(DatasetSection()) == [
        "no licence stated ([dataset].license): the dataset card says `license: unknown`",
        "no dataset name stated ([dataset].name or [study].name)",
        "no language stated ([dataset].language)",
    ]
    assert unstated(DatasetSection(name="x", license="mit", language=["en"])) == []


def test_card_header_sections_and_synthetic_banner(processed):
    stated = DatasetSection(synthetic=True, license="cc-by-4.0", language=["zh", "en"])
    assert write_dataset_card(processed, stated) == [
        "demonstrations.parquet",
        "README.md",
        "croissant.json",
        "SHA256SUMS",
    ]
    text = (processed / "README.md").read_text(encoding="utf-8")
    header = text.split("---\n")[1]
    assert header.startswith("license: cc-by-4.0\nlanguage:\n- zh\n- en\ntask_categories:\n- tabular-classification\n")
    assert "size_categories:\n- 10K<n<100K\n" in header  # 2 drives × about 9000 rows
    for heading in ("## Collection", "## Labelling", "## Intended use", "## Limitations"):
        assert heading in text
    assert "> **This dataset is synthetic.**" in text
    assert "Labels: 3 risky (D03, D11, D17); 2 cautious (D08, D20); 19 unlabelled." in text
    write_dataset_card(processed)
    plain = (processed / "README.md").read_text(encoding="utf-8")
    assert "This dataset is synthetic" not in plain
    assert (
        "The sample study bundled with mad-data (its `raw/` folder and the `processed/` built from it) is "
        "synthetic" in plain
    )


def test_checksums_cover_every_file_sorted_and_deterministic(processed):
    write_dataset_card(processed)
    first = {p: p.read_bytes() for p in processed.rglob("*") if p.is_file()}
    lines = (processed / "SHA256SUMS").read_text(encoding="utf-8").splitlines()
    names = [line.split("  ", 1)[1] for line in lines]
    assert names == sorted(names) and "SHA256SUMS" not in names
    assert {"README.md", "croissant.json", "drivers.csv", "telemetry/driver=D03/part-0.parquet"} <= set(names)
    assert len(names) == len(first) - 1
    for line in lines:
        digest, name = line.split("  ", 1)
        assert hashlib.sha256((processed / name).read_bytes()).hexdigest() == digest
    write_dataset_card(processed)
    assert {p: p.read_bytes() for p in processed.rglob("*") if p.is_file()} == first


def test_croissant_structure(processed):
    write_dataset_card(processed, DatasetSection(license="cc-by-4.0"))
    document = json.loads((processed / "croissant.json").read_text(encoding="utf-8"))
    assert document["conformsTo"] == "http://mlcommons.org/croissant/1.1" and document["@type"] == "sc:Dataset"
    assert document["license"] == "https://creativecommons.org/licenses/by/4.0/"
    objects = {d["@id"]: d for d in document["distribution"]}
    assert objects["drivers.csv"]["sha256"] == hashlib.sha256((processed / "drivers.csv").read_bytes()).hexdigest()
    assert objects["telemetry-files"]["includes"] == "telemetry/driver=*/part-0.parquet"
    assert "README.md" not in objects and "SHA256SUMS" not in objects
    sets = {r["@id"]: r for r in document["recordSet"]}
    assert set(sets) == {"drivers", "telemetry", "demonstrations"}
    drivers = {f["name"]: f for f in sets["drivers"]["field"]}
    assert drivers["mean_speed_mps"]["dataType"] == "sc:Float" and drivers["label"]["dataType"] == "sc:Text"
    assert drivers["speed_esd_outlier"]["dataType"] == "sc:Boolean"
    assert [f["name"] for f in sets["demonstrations"]["field"]] == [
        "Situation",
        "Reasoning",
        "Action",
        "style",
        "rank",
        "driver_id",
        "condition",
    ]


def test_croissant_validates_and_reads_with_mlcroissant(processed):
    mlc = pytest.importorskip("mlcroissant", reason="mlcroissant is a test extra")
    write_dataset_card(processed)
    dataset = mlc.Dataset(jsonld=processed / "croissant.json")
    drivers = {r["drivers/driver_id"].decode(): r for r in dataset.records("drivers")}
    assert len(drivers) == 24
    assert drivers["D03"]["drivers/mean_speed_mps"] == pytest.approx(7.7297, abs=5e-3)
    assert drivers["D03"]["drivers/label"] == b"risky"
    first = next(iter(dataset.records("telemetry")))
    assert first["telemetry/driver_id"] in (b"D03", b"D08") and first["telemetry/t_s"] == 0.0
    demos = sorted(
        (r["demonstrations/style"], r["demonstrations/Action"])
        for r in itertools.islice(dataset.records("demonstrations"), 10)
    )
    assert demos == [(b"cautious", b"speed_down"), (b"risky", b"speed_up")]


def test_size_categories_and_bad_folder(tmp_path):
    assert [size_category(n) for n in (0, 999, 1000, 215253, 10**7)] == [
        "n<1K",
        "n<1K",
        "1K<n<10K",
        "100K<n<1M",
        "10M<n<100M",
    ]
    with pytest.raises(InputError) as caught:
        write_dataset_card(tmp_path)
    assert caught.value.path.endswith("drivers.csv") and "not found" in caught.value.message
