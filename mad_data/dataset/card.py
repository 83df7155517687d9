"""The publishable dataset: a dataset card (``README.md`` with a YAML header), a Croissant 1.1
description (``croissant.json``, :mod:`mad_data.dataset.croissant`) and ``SHA256SUMS``
(:mod:`mad_data.dataset.checksums`) for a built ``processed/`` folder.

Everything is derived from the folder's files and the options (:class:`DatasetSection`): no dates,
no absolute paths, rows sorted, so the same folder gives the same bytes. ``SHA256SUMS`` is written
last and lists every file (hidden ones excepted) but itself, ``README.md`` and ``croissant.json``
included; ``croissant.json`` describes the data files with their sha256.
"""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow.parquet as pq

from mad_data.core.errors import InputError
from mad_data.dataset.checksums import SUMS, data_files, write_checksums
from mad_data.dataset.croissant import CROISSANT, LICENSE_URLS, write_croissant
from mad_data.dataset.options import DatasetSection

CARD = "README.md"
OWN_FILES = (CARD, CROISSANT, SUMS)


def size_category(n: int) -> str:
    """The Hugging Face size bucket of ``n`` records."""
    for limit, name in (
        (1_000, "n<1K"),
        (10_000, "1K<n<10K"),
        (100_000, "10K<n<100K"),
        (1_000_000, "100K<n<1M"),
        (10_000_000, "1M<n<10M"),
        (100_000_000, "10M<n<100M"),
        (1_000_000_000, "100M<n<1B"),
    ):
        if n < limit:
            return name
    return "n>1B"


def _parquet_rows(path: Path) -> int:
    return pq.ParquetFile(path).metadata.num_rows


def _counts(processed: Path, files: list[str]) -> dict[str, int]:
    counts = {"drivers": 0, "telemetry_rows": 0, "demonstrations": 0, "units": 0}
    if "drivers.parquet" in files:
        counts["drivers"] = _parquet_rows(processed / "drivers.parquet")
    elif "drivers.csv" in files:
        counts["drivers"] = max(0, len((processed / "drivers.csv").read_text(encoding="utf-8").splitlines()) - 1)
    counts["telemetry_rows"] = sum(
        _parquet_rows(processed / f) for f in files if f.startswith("telemetry/") and f.endswith(".parquet")
    )
    counts["demonstrations"] = sum(
        sum(1 for line in (processed / f).read_text(encoding="utf-8").splitlines() if line.strip())
        for f in files
        if f.startswith("demonstrations/") and f.endswith(".jsonl")
    )
    if "demonstrations/units.parquet" in files:
        counts["units"] = _parquet_rows(processed / "demonstrations/units.parquet")
    return counts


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


NOT_STATED = "not stated"
DEMONSTRATIONS_TABLE = "demonstrations.parquet"

#: what the sample study says of itself when ``[dataset].description`` is not given
GENERIC_DESCRIPTION = (
    "Driving-style data for LLM driver agents: what a cohort of drivers did (CAN-bus telemetry), what they said "
    "about their style (MDSI questionnaire), which of them the data labels risky or cautious, and the "
    "demonstrations - decision processes from their post-drive interviews, as `{Situation, Reasoning, Action}` "
    "memory units - that the agents load."
)


def card_options(options: DatasetSection | None, study_name: str | None = None) -> DatasetSection:
    """``[dataset]`` with ``study_name`` (``[study].name`` when the study states it) as the name
    unless ``[dataset].name`` gives one."""
    options = options or DatasetSection()
    return options.model_copy(update={"name": study_name}) if not options.name and study_name else options


def unstated(options: DatasetSection) -> list[str]:
    """What the dataset card cannot say because ``[dataset]`` (or ``[study].name``) does not."""
    missing = []
    if not options.license:
        missing.append("no licence stated ([dataset].license): the dataset card says `license: unknown`")
    if not options.name:
        missing.append("no dataset name stated ([dataset].name or [study].name)")
    if not options.language:
        missing.append("no language stated ([dataset].language)")
    return missing


def _header(options: DatasetSection, counts: dict[str, int]) -> list[str]:
    header = ["---", f"license: {options.license or 'unknown'}"]
    if options.language:
        header += ["language:", *[f"- {code}" for code in options.language]]
    header += [
        "task_categories:",
        *[f"- {t}" for t in options.task_categories],
        "tags:",
        *[f"- {t}" for t in options.tags],
        "size_categories:",
        f"- {size_category(max(counts.values()) if counts else 0)}",
    ]
    if options.name:
        header.append(f"pretty_name: {json.dumps(options.name, ensure_ascii=False)}")
    # one format (Parquet) for every config: `datasets` picks one builder for all of them
    header += ["configs:", "- config_name: drivers", "  data_files: drivers.parquet"]
    if counts["telemetry_rows"]:
        header += ["- config_name: telemetry", '  data_files: "telemetry/*/part-0.parquet"']
    if counts["demonstrations"]:
        header += ["- config_name: demonstrations", f"  data_files: {DEMONSTRATIONS_TABLE}"]
    return header + ["---"]


def _files_table(counts: dict[str, int]) -> list[str]:
    lines = [
        "| record set | records | files |",
        "| --- | ---: | --- |",
        f"| drivers | {counts['drivers']} | `drivers.csv`, `drivers.parquet` |",
    ]
    if counts["telemetry_rows"]:
        lines.append(f"| telemetry | {counts['telemetry_rows']} | `telemetry/driver=<id>/part-0.parquet` |")
    if counts["demonstrations"]:
        lines.append(
            f"| demonstrations | {counts['demonstrations']} | `demonstrations/<style>.jsonl`, "
            f"`{DEMONSTRATIONS_TABLE}` |"
        )
    if counts["units"]:
        lines.append(f"| decision units | {counts['units']} | `demonstrations/units.parquet` |")
    return lines


def _collection(options: DatasetSection, counts: dict[str, int], rate: float | None) -> list[str]:
    parts = [f"{counts['drivers']} drivers."]
    if counts["telemetry_rows"]:
        parts.append(
            "The vehicle's CAN bus gave speed, throttle, brake and steering angle, decoded with the study's signal "
            f"database and resampled to a common grid{f' of {rate:g} Hz' if rate else ''} (SI units: m/s, %, deg); "
            "every telemetry row carries its `driver_id`."
        )
    if counts["demonstrations"]:
        languages = ", ".join(options.language) if options.language else NOT_STATED
        parts.append(f"Demonstrations come from post-drive interviews (languages: {languages}).")
    return ["## Collection", "", " ".join(parts)]


def _labels_line(labels: dict) -> list[str]:
    if not labels:
        return []
    return [
        "",
        "Labels: "
        + "; ".join(
            f"{len(labels.get(k, []))} {k}"
            + (f" ({', '.join(labels[k])})" if k != "unlabelled" and labels.get(k) else "")
            for k in ("risky", "cautious", "unlabelled")
        )
        + ".",
    ]


def _licence(options: DatasetSection) -> list[str]:
    if not options.license:
        return ["## Licence", "", "Not stated: the study's `[dataset].license` is not set; ask its authors."]
    url = LICENSE_URLS.get(options.license.lower())
    return ["## Licence", "", f"{options.license}" + (f" ({url})" if url else "") + "."]


def card(processed: Path, files: list[str], options: DatasetSection, counts: dict[str, int]) -> str:
    """The dataset card: what ``[dataset]`` states and what the files show, nothing assumed."""
    cohort = _cohort_facts(processed)
    rate = _rate(processed, files)
    lines = _header(options, counts) + ["", f"# {options.name or 'Dataset (name not stated)'}", ""]
    if options.synthetic:
        lines += [
            "> **This dataset is synthetic.** It is the sample study that ships with mad-data, generated "
            "from one seed and calibrated to the published cohort figures. No real driver, vehicle or "
            "interview is in it; use it to try the toolkit and to test code, never as evidence about drivers.",
            "",
        ]
    lines += [
        (" ".join(options.description.split()) if options.description else GENERIC_DESCRIPTION)
        + " Built by `mad-data build`; every number can be traced to its input through `manifest.json`.",
        "",
        *_files_table(counts),
        "",
        f"`croissant.json` describes the files and record sets (Croissant 1.1); `{SUMS}` holds the sha256 "
        f"of every file (`sha256sum -c {SUMS}`).",
        "",
        *_collection(options, counts, rate),
        "",
        "## Labelling",
        "",
        "A driver is labelled only when the questionnaire and the driving agree: risky when the MDSI's risky and "
        "high-velocity factors dominate and the mean speed is an outlier above the cohort "
        f"({cohort.get('outlier_test', 'esd')} test) with throttle above the cohort mean; cautious symmetrically "
        "(patient and careful factors, below). Everyone else stays unlabelled, and `label_reason` says why.",
        *_labels_line(cohort.get("labels", {})),
        "",
        "Demonstrations come from the interviews of labelled drivers only: decision units are "
        "structured into Situation, Reasoning and an atomic action (`stop`, `lane_changing_left`, "
        "`lane_changing_right`, `normal_behavior`, `maintain_speed`, `speed_up`, `speed_down`), scored, "
        "and chosen per style; every unit keeps the file and line or cell it came from.",
        "",
        "## Intended use",
        "",
        "- building and comparing driver agents aligned to a driving style (few-shot demonstrations, coach feedback);",
        "- reproducing the cohort statistics and labels of the study;",
        "- teaching and testing tools for CAN-bus data, questionnaires and interview coding.",
        "",
        "Not intended for: judging or ranking real people's driving, insurance or employment decisions, or any "
        "safety-critical control of a real vehicle.",
        "",
        "## Limitations",
        "",
        f"- A small cohort ({counts['drivers']} drivers): styles and thresholds need not generalise to other "
        "drivers, roads, cities or traffic.",
        "- Two styles only (risky, cautious); the labels depend on the outlier test and its options, recorded in "
        "`cohort.json`.",
        "- Self-reports and recalled decisions are subjective; the action of a demonstration is assigned by a "
        "lexicon and should be curated.",
        "- The sample study bundled with mad-data (its `raw/` folder and the `processed/` built from it) is "
        "synthetic; only a build of a study's own raw data describes real drivers"
        + (" - and this build is that synthetic sample." if options.synthetic else "."),
        "- Interviews may name places or people; review before publishing a real study's data.",
        "",
        *_licence(options),
    ]
    if options.citation:
        lines += ["", "## Citation", "", "```", options.citation.strip(), "```"]
    return "\n".join(lines) + "\n"


def write_demonstrations_table(processed: Path, files: list[str]) -> str | None:
    """The demonstrations JSONL files as one Parquet table (sorted files, lines in order), so every
    config of the card has the one format `datasets` reads them all with."""
    import pyarrow as pa

    from mad_data.core.files import jsonl_objects

    rows = [
        row
        for rel in sorted(f for f in files if f.startswith("demonstrations/") and f.endswith(".jsonl"))
        for _, row in jsonl_objects(processed / rel, (processed / rel).read_text(encoding="utf-8").splitlines())
    ]
    if not rows:
        return None
    names = list(dict.fromkeys(key for row in rows for key in row))
    try:
        table = pa.Table.from_pylist([{k: row.get(k) for k in names} for row in rows])
    except (pa.ArrowInvalid, pa.ArrowTypeError) as exc:
        raise InputError(processed / "demonstrations", f"records do not make one table: {exc}") from None
    pq.write_table(table, processed / DEMONSTRATIONS_TABLE, compression="zstd", use_dictionary=False)
    return DEMONSTRATIONS_TABLE


def write_dataset_card(
    processed: Path, options: DatasetSection | None = None, study_name: str | None = None
) -> list[str]:
    """Write ``README.md``, ``croissant.json``, ``SHA256SUMS`` (and ``demonstrations.parquet`` when
    there are demonstrations) into ``processed``; returns them. ``study_name``: ``[study].name``
    when the study states it, the dataset's name unless ``[dataset].name`` gives one."""
    options = card_options(options, study_name)
    processed = Path(processed)
    if not processed.is_dir():
        raise InputError(processed, "not a folder")
    (processed / DEMONSTRATIONS_TABLE).unlink(missing_ok=True)
    files = [f for f in data_files(processed) if f not in OWN_FILES and f != DEMONSTRATIONS_TABLE]
    if "drivers.csv" not in files and "drivers.parquet" not in files:
        raise InputError(processed / "drivers.csv", "not found: the dataset card describes a built processed/ folder")
    counts = _counts(processed, files)
    table = write_demonstrations_table(processed, files)
    files = sorted([*files, table]) if table else files
    (processed / CARD).write_text(card(processed, files, options, counts), encoding="utf-8")
    write_croissant(processed, files, options, counts, OWN_FILES)
    write_checksums(processed)
    return [*([table] if table else []), CARD, CROISSANT, SUMS]
