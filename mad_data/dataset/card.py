"""The publishable dataset: a dataset card (``README.md`` with a YAML header), a Croissant 1.1
description (``croissant.json``) and ``SHA256SUMS`` for a built ``processed/`` folder.

Everything is derived from the folder's files and the options (:class:`DatasetSection`): no dates,
no absolute paths, rows sorted, so the same folder gives the same bytes. ``SHA256SUMS`` is written
last and lists every file (hidden ones excepted) but itself, ``README.md`` and ``croissant.json``
included; ``croissant.json`` describes the data files with their sha256.
"""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow.parquet as pq

from mad_data import __version__
from mad_data.core.errors import InputError
from mad_data.core.files import sha256_file
from mad_data.dataset.options import DatasetSection  # noqa: F401 (re-exported)

CARD, CROISSANT, SUMS = "README.md", "croissant.json", "SHA256SUMS"
OWN_FILES = (CARD, CROISSANT, SUMS)
CROISSANT_VERSION = "http://mlcommons.org/croissant/1.1"
LICENSE_URLS = {
    "cc-by-4.0": "https://creativecommons.org/licenses/by/4.0/",
    "cc-by-sa-4.0": "https://creativecommons.org/licenses/by-sa/4.0/",
    "cc-by-nc-4.0": "https://creativecommons.org/licenses/by-nc/4.0/",
    "cc0-1.0": "https://creativecommons.org/publicdomain/zero/1.0/",
    "mit": "https://opensource.org/licenses/MIT",
    "odc-by": "https://opendatacommons.org/licenses/by/1-0/",
}
ENCODINGS = {".csv": "text/csv", ".parquet": "application/x-parquet", ".json": "application/json",
             ".jsonl": "application/jsonlines", ".txt": "text/plain", ".md": "text/markdown",
             ".tex": "application/x-tex", ".png": "image/png", ".pdf": "application/pdf", ".html": "text/html"}


_sha256 = sha256_file


def data_files(processed: Path) -> list[str]:
    """Every file of the folder, relative, sorted; hidden files and folders are left out."""
    out = []
    for path in processed.rglob("*"):
        rel = path.relative_to(processed)
        if path.is_file() and not any(part.startswith(".") for part in rel.parts):
            out.append(rel.as_posix())
    return sorted(out)


def size_category(n: int) -> str:
    """The Hugging Face size bucket of ``n`` records."""
    for limit, name in ((1_000, "n<1K"), (10_000, "1K<n<10K"), (100_000, "10K<n<100K"), (1_000_000, "100K<n<1M"),
                        (10_000_000, "1M<n<10M"), (100_000_000, "10M<n<100M"), (1_000_000_000, "100M<n<1B")):
        if n < limit:
            return name
    return "n>1B"


def _parquet_rows(path: Path) -> int:
    return pq.ParquetFile(path).metadata.num_rows


def _data_type(arrow_type) -> str:
    import pyarrow as pa

    if pa.types.is_boolean(arrow_type):
        return "sc:Boolean"
    if pa.types.is_integer(arrow_type):
        return "sc:Integer"
    if pa.types.is_floating(arrow_type):
        return "sc:Float"
    return "sc:Text"


def _descriptions() -> dict[str, str]:
    from mad_data.core.records import DriverRow

    return {name: f.description for name, f in DriverRow.model_fields.items() if f.description}


TELEMETRY_FIELDS = {
    "t_s": ("sc:Float", "time since the log's first frame, on the resampling grid (s)"),
    "speed_mps": ("sc:Float", "vehicle speed (m/s)"),
    "throttle_pct": ("sc:Float", "accelerator pedal (%, 0–100)"),
    "brake_pct": ("sc:Float", "brake pedal (%, 0–100)"),
    "steering_deg": ("sc:Float", "steering wheel angle (deg)"),
}
DEMONSTRATION_FIELDS = {
    "Situation": ("sc:Text", "the circumstances before the driver acts"),
    "Reasoning": ("sc:Text", "the decision process, in the driver's words"),
    "Action": ("sc:Text", "one of the framework's atomic actions"),
    "style": ("sc:Text", "cautious or risky"),
    "rank": ("sc:Integer", "order in the prompt"),
    "driver_id": ("sc:Text", "the interviewed driver"),
    "condition": ("sc:Text", "the driving condition the unit is about"),
}


def _field(record: str, name: str, data_type: str, description: str | None, source: dict) -> dict:
    out = {"@type": "cr:Field", "@id": f"{record}/{name}", "name": name, "dataType": data_type,
           "source": source}
    if description:
        out["description"] = description
    return out


def croissant(processed: Path, files: list[str], options: DatasetSection, counts: dict[str, int]) -> dict:
    """The Croissant 1.1 JSON-LD of the folder."""
    distribution, record_sets = [], []
    described: set[str] = set()

    def file_object(rel: str, description: str) -> None:
        distribution.append({"@type": "cr:FileObject", "@id": rel, "name": rel, "description": description,
                             "contentUrl": rel, "encodingFormat": ENCODINGS.get(Path(rel).suffix, "application/octet-stream"),
                             "sha256": _sha256(processed / rel)})
        described.add(rel)

    def file_set(identifier: str, pattern: str, encoding: str, description: str, members: list[str]) -> None:
        distribution.append({"@type": "cr:FileSet", "@id": identifier, "name": identifier, "description": description,
                             "encodingFormat": encoding, "includes": pattern})
        described.update(members)

    table = "drivers.parquet" if "drivers.parquet" in files else None
    if "drivers.csv" in files:
        file_object("drivers.csv", "one row per driver: means, deviations, outlier tests, MDSI scores, label, reason")
    if table:
        file_object(table, "the driver table in Parquet (same rows and columns as drivers.csv)")
        schema = pq.read_schema(processed / table)
        descriptions = _descriptions()
        fields = [_field("drivers", f.name, _data_type(f.type), descriptions.get(f.name),
                         {"fileObject": {"@id": table}, "extract": {"column": f.name}}) for f in schema
                  if not f.name.startswith("__")]
        record_sets.append({"@type": "cr:RecordSet", "@id": "drivers", "name": "drivers",
                            "description": "the drivers of the study, their driving and questionnaire statistics "
                                           "and the style label", "key": {"@id": "drivers/driver_id"},
                            "field": fields})
    for rel, text in (("cohort.json", "cohort figures behind the driver table: means, sd, every outlier test"),
                      ("manifest.json", "the build: sha256 of every input, option and output; tool versions")):
        if rel in files:
            file_object(rel, text)
    telemetry = [f for f in files if f.startswith("telemetry/") and f.endswith(".parquet")]
    if telemetry:
        file_set("telemetry-files", "telemetry/driver=*/part-0.parquet", "application/x-parquet",
                 "tidy telemetry per driver, hive-partitioned by driver", telemetry)
        schema = pq.read_schema(processed / telemetry[0])
        fields = [_field("telemetry", "driver_id", "sc:Text", "the driver, from the partition folder driver=<id>",
                         {"fileSet": {"@id": "telemetry-files"}, "extract": {"fileProperty": "fullpath"},
                          "transform": {"regex": "^.*driver=([^/]+)/part-0\\.parquet$"}})]
        fields += [_field("telemetry", f.name, TELEMETRY_FIELDS.get(f.name, (_data_type(f.type), None))[0],
                          TELEMETRY_FIELDS.get(f.name, (None, None))[1],
                          {"fileSet": {"@id": "telemetry-files"}, "extract": {"column": f.name}})
                   for f in schema if not f.name.startswith("__")]
        record_sets.append({"@type": "cr:RecordSet", "@id": "telemetry", "name": "telemetry",
                            "description": "the drives as time series on the resampling grid", "field": fields})
    ingest = [f for f in files if f.startswith("ingest/") and f.endswith(".json")]
    if ingest:
        file_set("ingest-reports", "ingest/*.json", "application/json",
                 "per CAN log: frames read and decoded, unknown ids, gaps, bad frames", ingest)
    demos = [f for f in files if f.startswith("demonstrations/") and f.endswith(".jsonl")]
    if demos:
        file_set("demonstration-files", "demonstrations/*.jsonl", "application/jsonlines",
                 "the chosen demonstrations, one memory unit per line, in prompt order", demos)
        present = _demonstration_keys(processed, demos)
        fields = [_field("demonstrations", name, kind, text,
                         {"fileSet": {"@id": "demonstration-files"}, "extract": {"column": name}})
                  for name, (kind, text) in DEMONSTRATION_FIELDS.items() if name in present]
        record_sets.append({"@type": "cr:RecordSet", "@id": "demonstrations", "name": "demonstrations",
                            "description": "memory units {Situation, Reasoning, Action} with their style and "
                                           "provenance", "field": fields})
    if "demonstrations/units.parquet" in files:
        file_object("demonstrations/units.parquet", "every decision unit read from the interviews, structured and "
                                                    "scored, with why it was or was not chosen")
    prompts = [f for f in files if f.startswith("prompts/") and f.endswith(".txt")]
    if prompts:
        file_set("prompt-files", "prompts/*.txt", "text/plain", "driver and coach prompt files with the demonstrations",
                 prompts)
    for rel in files:
        if rel not in described and rel not in OWN_FILES:
            file_object(rel, "a file of the build")
    license_url = options.license_url or LICENSE_URLS.get(options.license.lower(), options.license)
    document = {
        "@context": _context(),
        "@type": "sc:Dataset",
        "conformsTo": CROISSANT_VERSION,
        "name": options.name,
        "description": _summary(options, counts),
        "license": license_url,
        "version": __version__,
        "keywords": options.tags,
        "isLiveDataset": False,
        "distribution": distribution,
        "recordSet": record_sets,
    }
    if options.url:
        document["url"] = options.url
    if options.citation:
        document["citeAs"] = options.citation
    return document


def _demonstration_keys(processed: Path, files: list[str]) -> set[str]:
    """Keys that every demonstration record has (a field must exist in all of them)."""
    common: set[str] | None = None
    for rel in files:
        for number, line in enumerate((processed / rel).read_text(encoding="utf-8").splitlines(), 1):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
            except json.JSONDecodeError as exc:
                raise InputError(processed / rel, f"not a JSON object: {exc.msg}", line=number) from None
            keys = set(record) if isinstance(record, dict) else set()
            common = keys if common is None else common & keys
    return common or set()


def _context() -> dict:
    """The Croissant 1.1 JSON-LD context."""
    return {
        "@language": "en", "@vocab": "https://schema.org/", "arrayShape": "cr:arrayShape", "citeAs": "cr:citeAs",
        "column": "cr:column", "conformsTo": "dct:conformsTo", "containedIn": "cr:containedIn",
        "cr": "http://mlcommons.org/croissant/", "rai": "http://mlcommons.org/croissant/RAI/",
        "data": {"@id": "cr:data", "@type": "@json"}, "dataType": {"@id": "cr:dataType", "@type": "@vocab"},
        "dct": "http://purl.org/dc/terms/", "description": {"@container": "@language"},
        "equivalentProperty": "cr:equivalentProperty",
        "examples": {"@id": "cr:examples", "@type": "@json"}, "extract": "cr:extract", "field": "cr:field",
        "fileProperty": "cr:fileProperty", "fileObject": "cr:fileObject", "fileSet": "cr:fileSet",
        "format": "cr:format", "includes": "cr:includes", "isArray": "cr:isArray",
        "isLiveDataset": "cr:isLiveDataset", "jsonPath": "cr:jsonPath", "key": "cr:key", "md5": "cr:md5", "name": {"@container": "@language"},
        "parentField": "cr:parentField", "path": "cr:path", "recordSet": "cr:recordSet",
        "references": "cr:references", "regex": "cr:regex", "repeated": "cr:repeated", "replace": "cr:replace",
        "samplingRate": "cr:samplingRate", "sc": "https://schema.org/", "separator": "cr:separator",
        "source": "cr:source", "subField": "cr:subField", "transform": "cr:transform",
    }


def _counts(processed: Path, files: list[str]) -> dict[str, int]:
    counts = {"drivers": 0, "telemetry_rows": 0, "demonstrations": 0, "units": 0}
    if "drivers.parquet" in files:
        counts["drivers"] = _parquet_rows(processed / "drivers.parquet")
    elif "drivers.csv" in files:
        counts["drivers"] = max(0, len((processed / "drivers.csv").read_text(encoding="utf-8").splitlines()) - 1)
    counts["telemetry_rows"] = sum(_parquet_rows(processed / f) for f in files
                                   if f.startswith("telemetry/") and f.endswith(".parquet"))
    counts["demonstrations"] = sum(sum(1 for line in (processed / f).read_text(encoding="utf-8").splitlines()
                                       if line.strip())
                                   for f in files if f.startswith("demonstrations/") and f.endswith(".jsonl"))
    if "demonstrations/units.parquet" in files:
        counts["units"] = _parquet_rows(processed / "demonstrations/units.parquet")
    return counts


def _summary(options: DatasetSection, counts: dict[str, int]) -> str:
    text = (f"Naturalistic driving data turned into driving-style labels and demonstrations for LLM driver agents: "
            f"{counts['drivers']} drivers, {counts['telemetry_rows']} telemetry rows, "
            f"{counts['demonstrations']} demonstrations. Built by mad-data {__version__}.")
    if options.synthetic:
        text = "SYNTHETIC SAMPLE: no real driver is in it. " + text
    return text


def _cohort_facts(processed: Path) -> dict:
    path = processed / "cohort.json"
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise InputError(path, f"not valid JSON: {exc.msg}", line=exc.lineno) from None


def _rate(processed: Path, files: list[str]) -> float | None:
    for rel in files:
        if rel.startswith("ingest/") and rel.endswith(".json"):
            try:
                return float(json.loads((processed / rel).read_text(encoding="utf-8")).get("rate_hz"))
            except (json.JSONDecodeError, TypeError, ValueError):
                return None
    return None


def card(processed: Path, files: list[str], options: DatasetSection, counts: dict[str, int]) -> str:
    """The dataset card, in the project's own words."""
    cohort = _cohort_facts(processed)
    labels = cohort.get("labels", {})
    rate = _rate(processed, files)
    header = ["---", f"license: {options.license}", "language:", "- zh", "- en", "task_categories:",
              *[f"- {t}" for t in options.task_categories], "tags:", *[f"- {t}" for t in options.tags],
              "size_categories:", f"- {size_category(max(counts.values()) if counts else 0)}",
              f"pretty_name: {options.name}", "configs:", "- config_name: drivers", "  data_files: drivers.csv"]
    if counts["telemetry_rows"]:
        header += ["- config_name: telemetry", "  data_files: telemetry/*/part-0.parquet"]
    if counts["demonstrations"]:
        header += ["- config_name: demonstrations", "  data_files: demonstrations/*.jsonl"]
    header.append("---")
    lines = header + ["", f"# {options.name}", ""]
    if options.synthetic:
        lines += ["> **This dataset is synthetic.** It is the sample study that ships with mad-data, generated "
                  "from one seed and calibrated to the published cohort figures. No real driver, vehicle or "
                  "interview is in it; use it to try the toolkit and to test code, never as evidence about drivers.",
                  ""]
    lines += [
        "Driving-style data for LLM driver agents that are aligned to human driving styles: what a cohort of "
        "drivers did on one urban route (CAN-bus telemetry), what they said about their style (MDSI "
        "questionnaire), which of them the data labels risky or cautious, and the demonstrations - decision "
        "processes from their post-drive interviews, as `{Situation, Reasoning, Action}` memory units - that "
        "the agents load. Built by `mad-data build`; every number can be traced to its input through "
        "`manifest.json`.",
        "",
        "| record set | records | files |",
        "| --- | ---: | --- |",
        f"| drivers | {counts['drivers']} | `drivers.csv`, `drivers.parquet` |",
    ]
    if counts["telemetry_rows"]:
        lines.append(f"| telemetry | {counts['telemetry_rows']} | `telemetry/driver=<id>/part-0.parquet` |")
    if counts["demonstrations"]:
        lines.append(f"| demonstrations | {counts['demonstrations']} | `demonstrations/<style>.jsonl` |")
    if counts["units"]:
        lines.append(f"| decision units | {counts['units']} | `demonstrations/units.parquet` |")
    lines += ["", f"`croissant.json` describes the files and record sets (Croissant 1.1); `{SUMS}` holds the sha256 "
                  f"of every file (`sha256sum -c {SUMS}`).", ""]
    lines += [
        "## Collection", "",
        f"{counts['drivers']} drivers drove the same urban route. The vehicle's CAN bus gave speed, throttle, brake "
        f"and steering angle, decoded with the study's signal database and resampled to a common grid"
        f"{f' of {rate:g} Hz' if rate else ''} (SI units: m/s, %, deg). Each driver answered the Multidimensional "
        "Driving Style Inventory (6-point scale) and, after the drive, recalled in an interview how they decided "
        "each driving action; interviews are in Chinese, some with an English translation.", "",
        "## Labelling", "",
        "A driver is labelled only when the questionnaire and the driving agree: risky when the MDSI's risky and "
        "high-velocity factors dominate and the mean speed is an outlier above the cohort "
        f"({cohort.get('outlier_test', 'esd')} test) with throttle above the cohort mean; cautious symmetrically "
        "(patient and careful factors, below). Everyone else stays unlabelled, and `label_reason` says why.",
    ]
    if labels:
        lines += ["", "Labels: " + "; ".join(f"{len(labels.get(k, []))} {k}" + (f" ({', '.join(labels[k])})" if k != 'unlabelled'
                                                                  and labels.get(k) else "")
                               for k in ("risky", "cautious", "unlabelled")) + "."]
    lines += ["", "Demonstrations come from the interviews of labelled drivers only: decision units are "
                  "structured into Situation, Reasoning and an atomic action (`stop`, `lane_changing_left`, "
                  "`lane_changing_right`, `normal_behavior`, `maintain_speed`, `speed_up`, `speed_down`), scored, "
                  "and chosen per style; every unit keeps the file and line or cell it came from.", ""]
    lines += [
        "## Intended use", "",
        "- building and comparing driver agents aligned to a driving style (few-shot demonstrations, coach "
        "feedback);", "- reproducing the cohort statistics and labels of the study;",
        "- teaching and testing tools for CAN-bus data, questionnaires and interview coding.", "",
        "Not intended for: judging or ranking real people's driving, insurance or employment decisions, or any "
        "safety-critical control of a real vehicle.", "",
        "## Limitations", "",
        f"- A small cohort ({counts['drivers']} drivers) on one route: styles and thresholds do not generalise "
        "to other roads, cities or traffic.",
        "- Two styles only (risky, cautious); the labels depend on the outlier test and its options, recorded in "
        "`cohort.json`.",
        "- Self-reports and recalled decisions are subjective; the action of a demonstration is assigned by a "
        "lexicon and should be curated.",
        "- The sample study bundled with mad-data (its `raw/` folder and the `processed/` built from it) is "
        "synthetic; only a build of a study's own raw data describes real drivers"
        + (" - and this build is that synthetic sample." if options.synthetic else "."),
        "- Interviews may name places or people; review before publishing a real study's data.", "",
        "## Licence", "", f"{options.license}"
        + (f" ({LICENSE_URLS[options.license.lower()]})" if options.license.lower() in LICENSE_URLS else "") + ".",
    ]
    if options.citation:
        lines += ["", "## Citation", "", "```", options.citation.strip(), "```"]
    return "\n".join(lines) + "\n"


def write_dataset_card(processed: Path, options: DatasetSection | None = None) -> list[str]:
    """Write ``README.md``, ``croissant.json`` and ``SHA256SUMS`` into ``processed``; returns them."""
    options = options or DatasetSection()
    processed = Path(processed)
    if not processed.is_dir():
        raise InputError(processed, "not a folder")
    files = [f for f in data_files(processed) if f not in OWN_FILES]
    if "drivers.csv" not in files and "drivers.parquet" not in files:
        raise InputError(processed / "drivers.csv", "not found: the dataset card describes a built processed/ folder")
    counts = _counts(processed, files)
    (processed / CARD).write_text(card(processed, files, options, counts), encoding="utf-8")
    document = croissant(processed, files, options, counts)
    (processed / CROISSANT).write_text(json.dumps(document, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
    listed = [f for f in data_files(processed) if f != SUMS]
    (processed / SUMS).write_text("".join(f"{_sha256(processed / f)}  {f}\n" for f in listed), encoding="utf-8")
    return [CARD, CROISSANT, SUMS]
