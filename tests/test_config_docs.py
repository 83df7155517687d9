"""docs/config.md is generated from the option models, and every option has a description."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from pydantic import BaseModel

from mad_data.study_plan.config import Config
from mad_data.study_plan.config_docs import _tables, _without_none, default_text, render, type_name

PAGE = Path(__file__).resolve().parents[1] / "docs" / "config.md"
REGENERATE = "python -m mad_data.study_plan.config_docs > docs/config.md"


def _all_tables():
    seen: dict[type, str] = {}
    for name, field in Config.model_fields.items():
        yield from (
            (path, model)
            for path, model in _tables(_without_none(field.annotation), name, seen)
            if not isinstance(model, str)
        )


def test_config_md_is_what_the_generator_writes():
    assert PAGE.read_text(encoding="utf-8") == render(), f"docs/config.md is stale: run `{REGENERATE}`"


def test_the_module_writes_the_page_to_stdout():
    done = subprocess.run(
        [sys.executable, "-m", "mad_data.study_plan.config_docs"], capture_output=True, text=True, check=True
    )
    assert done.stdout == render()


def test_every_field_of_every_section_has_a_description():
    missing = [f"{name} (Config)" for name, f in Config.model_fields.items() if not (f.description or "").strip()]
    tables = list(_all_tables())
    for path, model in tables:
        missing += [f"{path}.{name}" for name, f in model.model_fields.items() if not (f.description or "").strip()]
    assert missing == []
    paths = {path for path, _ in tables}
    # the nested tables are walked too, not only the top-level sections
    assert {"can.channels.<channel>", "can.drivers.<driver_id>", "interviews.segmentation"} <= paths


def test_every_section_and_key_is_on_the_page():
    page = render()
    for name in Config.model_fields:
        assert f"\n## `[{name}]`\n" in page
    for path, model in _all_tables():
        for key in model.model_fields:
            assert f"\n| `{key}` |" in page, f"{path}.{key}"
    assert (
        "\n### `[can.drivers.<driver_id>.channels.<channel>]`\n\nThe same keys as `[can.channels.<channel>]`." in page
    )


def test_rows_carry_type_default_and_description():
    page = render()
    assert (
        '| `on_bad_frame` | "error" \\| "skip" | `"error"` | `error`: a malformed frame or line stops the build; '
        "`skip`: it is counted and skipped. |" in page
    )
    assert "| `signal` | string | required | `MESSAGE.SIGNAL` as the database names them |" in page
    assert '| `style_baselines` | table of string | `{ D = "DN", F = "FN", M = "DN" }` |' in page
    assert '| `sheets` | array of string | `["Bilingual ver."]` |' in page
    assert "| `segmentation` | table | see `[interviews.segmentation]` |" in page
    # the hand-written prose stays: the intro and the units table under the channel map
    assert "Unknown keys are errors, so a typo does not" in page
    assert "| `speed_mps` | `km/h`, `kph`, `kmh`, `km/hr`, `mph`, `m/s`, `mps` |" in page
    assert REGENERATE in page.splitlines()[2]


def test_type_and_default_rendering():
    class M(BaseModel):
        a: int | None = None
        b: float = 0.5
        c: bool = False
        d: tuple[str, ...] = ("x", 'y"z')

    fields = M.model_fields
    assert [type_name(fields[n].annotation) for n in "abcd"] == ["integer", "float", "boolean", "array of string"]
    assert [default_text(fields[n], n) for n in "abcd"] == ["none", "`0.5`", "`false`", '`["x", "y\\"z"]`']


def test_descriptions_reach_the_json_schema():
    schema = Config.model_json_schema()
    defs = schema["$defs"]
    assert defs["CanSection"]["properties"]["on_bad_frame"]["description"].startswith("``error``: a malformed")
    assert defs["StyleSection"]["properties"]["alpha"]["description"] == "significance level of the generalised ESD"
    assert schema["properties"]["demos"]["description"] == (
        "how interview units become demonstrations and which are chosen"
    )
