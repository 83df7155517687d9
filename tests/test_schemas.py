import json

import jsonschema

from conftest import PROCESSED, REPO
from mad_data.core.records import DriverStats, IngestReport, Manifest, MemoryUnit
from mad_data.schemas import schema_texts


def test_committed_schemas_match_the_models():
    folder = REPO / "schemas"
    expected = schema_texts()
    committed = {p.name: p.read_text(encoding="utf-8") for p in folder.glob("*.schema.json")}
    assert sorted(committed) == sorted(expected), "run `mad-data schemas` to regenerate schemas/"
    for name, text in expected.items():
        assert committed[name] == text, f"schemas/{name} drifted from mad_data.core.records; run `mad-data schemas`"


def test_committed_outputs_validate_against_the_schemas():
    schemas = {name: json.loads(text) for name, text in schema_texts().items()}
    manifest = json.loads((PROCESSED / "manifest.json").read_text())
    jsonschema.validate(manifest, schemas["manifest.schema.json"])
    report = json.loads((PROCESSED / "ingest" / "D01.json").read_text())
    jsonschema.validate(report, schemas["ingest_report.schema.json"])
    IngestReport.model_validate(report)
    Manifest.model_validate(manifest)


def test_memory_unit_uses_the_frameworks_keys():
    unit = MemoryUnit.model_validate(
        {"Situation": "red light ahead", "Reasoning": "too close to stop", "Action": "speed_down"}
    )
    assert unit.model_dump(by_alias=True, mode="json") == {
        "Situation": "red light ahead",
        "Reasoning": "too close to stop",
        "Action": "speed_down",
    }
    schema = json.loads(schema_texts()["memory_unit.schema.json"])
    assert schema["required"] == ["Situation", "Reasoning", "Action"]
    assert set(schema["$defs"]["Action"]["enum"]) == {
        "stop",
        "lane_changing_left",
        "lane_changing_right",
        "normal_behavior",
        "maintain_speed",
        "speed_up",
        "speed_down",
    }
    assert "mean_speed_mps" in DriverStats.model_json_schema()["properties"]
