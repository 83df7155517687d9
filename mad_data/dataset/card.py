"""The publishable dataset: a dataset card (``README.md`` with a YAML header), a Croissant 1.1
description (``croissant.json``, :mod:`mad_data.dataset.croissant`) and ``SHA256SUMS``
(:mod:`mad_data.dataset.checksums`) for a built ``processed/`` folder.

Everything is derived from the folder's files and the options (:class:`DatasetSection`): no dates,
no absolute paths, rows sorted, so the same folder gives the same bytes. ``SHA256SUMS`` is written
last and lists every file (hidden ones excepted) but itself, ``README.md`` and ``croissant.json``
included; ``croissant.json`` describes the data files with their sha256.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from mad_data.core.catalog import Processed, members
from mad_data.core.errors import InputError
from mad_data.core.options.dataset import DatasetSection
from mad_data.dataset.checksums import SUMS, data_files, write_checksums
from mad_data.dataset.croissant import CROISSANT, LICENSE_URLS, write_croissant

CARD = Processed.CARD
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
    layout = Processed(processed)
    if Processed.DRIVERS_PARQUET in files:
        counts["drivers"] = _parquet_rows(layout.drivers_parquet)
    elif Processed.DRIVERS_CSV in files:
        counts["drivers"] = max(0, len(layout.drivers_csv.read_text(encoding="utf-8").splitlines()) - 1)
    counts["telemetry_rows"] = sum(_parquet_rows(processed / f) for f in members(files, Processed.TELEMETRY_GLOB))
    counts["demonstrations"] = sum(
        sum(1 for line in (processed / f).read_text(encoding="utf-8").splitlines() if line.strip())
        for f in members(files, Processed.DEMONSTRATIONS_GLOB)
    )
    if Processed.UNITS_PARQUET in files:
        counts["units"] = _parquet_rows(layout.units_parquet)
    return counts


def _cohort_facts(processed: Path) -> dict:
    path = Processed(processed).cohort_json
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise InputError(path, f"not valid JSON: {exc.msg}", line=exc.lineno) from None


def _rate(processed: Path, files: list[str]) -> float | None:
    for rel in members(files, Processed.INGEST_GLOB):  # the first ingest report gives the rate
        try:
            return float(json.loads((processed / rel).read_text(encoding="utf-8")).get("rate_hz"))
        except (json.JSONDecodeError, TypeError, ValueError):
            return None
    return None


def _label_sources(processed: Path, files: list[str]) -> dict[str, int]:
    """Labelled drivers by where the label came from: ``given`` (drivers.csv) or ``computed``."""
    found = {"given": 0, "computed": 0}
    if Processed.DRIVERS_PARQUET in files:
        table = pq.read_table(Processed(processed).drivers_parquet)
        if not {"label", "label_source"} <= set(table.column_names):
            return found
        rows: Iterable[tuple[Any, Any]] = zip(
            table.column("label").to_pylist(), table.column("label_source").to_pylist(), strict=True
        )
    elif Processed.DRIVERS_CSV in files:
        with open(Processed(processed).drivers_csv, encoding="utf-8", newline="") as handle:
            rows = [(r.get("label"), r.get("label_source")) for r in csv.DictReader(handle)]
    else:
        return found
    for label, source in rows:
        if label in ("risky", "cautious"):
            found["given" if source == "given" else "computed"] += 1
    return found


def inputs_used(processed: Path, files: list[str], counts: dict[str, int]) -> dict[str, bool]:
    """Which of the study's kinds of input the build used: the card names only those."""
    cohort = _cohort_facts(processed)
    return {
        "can": counts["telemetry_rows"] > 0,
        "mdsi": bool(cohort.get("mdsi")),
        "interviews": counts["demonstrations"] > 0 or counts["units"] > 0,
    }


NOT_STATED = "not stated"
DEMONSTRATIONS_TABLE = Processed.DEMONSTRATIONS_PARQUET


def generic_description(used: dict[str, bool]) -> str:
    """What the card says the data is when ``[dataset].description`` does not: the inputs used only."""
    parts = []
    if used["can"]:
        parts.append("what a cohort of drivers did (CAN-bus telemetry)")
    else:
        parts.append("a roster of drivers")
    if used["mdsi"]:
        parts.append("what they said about their style (MDSI questionnaire)")
    parts.append(
        "which of them are labelled risky or cautious"
        if not used["can"]
        else "which of them the data labels risky or cautious"
    )
    if used["interviews"]:
        parts.append(
            "and the demonstrations - decision processes from their post-drive interviews, as "
            "`{Situation, Reasoning, Action}` memory units - that the agents load"
        )
    else:
        parts[-1] = "and " + parts[-1]
    return "Driving-style data for LLM driver agents: " + ", ".join(parts) + "."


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


def _header(options: DatasetSection, counts: dict[str, int], used: dict[str, bool]) -> list[str]:
    header = ["---", f"license: {options.license or 'unknown'}"]
    if options.language:
        header += ["language:", *[f"- {code}" for code in options.language]]
    header += [
        "task_categories:",
        *[f"- {t}" for t in options.task_categories],
        "tags:",
        *[f"- {t}" for t in _tags(options, used)],
        "size_categories:",
        f"- {size_category(max(counts.values()) if counts else 0)}",
    ]
    if options.name:
        header.append(f"pretty_name: {json.dumps(options.name, ensure_ascii=False)}")
    # one format (Parquet) for every config: `datasets` picks one builder for all of them
    header += ["configs:", "- config_name: drivers", f"  data_files: {Processed.DRIVERS_PARQUET}"]
    if counts["telemetry_rows"]:
        header += ["- config_name: telemetry", f'  data_files: "{Processed.TELEMETRY_DIR}/*/part-0.parquet"']
    if counts["demonstrations"]:
        header += ["- config_name: demonstrations", f"  data_files: {DEMONSTRATIONS_TABLE}"]
    return header + ["---"]


def _tags(options: DatasetSection, used: dict[str, bool]) -> list[str]:
    """The header tags; the default ``can-bus`` only when the build used CAN telemetry."""
    if "tags" in options.model_fields_set or used["can"]:
        return list(options.tags)
    return [t for t in options.tags if t != "can-bus"]


def _labelling(cohort: dict, used: dict[str, bool], sources: dict[str, int]) -> list[str]:
    """Where the labels came from: the rule that ran on the inputs used, labels given by hand, or both."""
    test = cohort.get("outlier_test", "esd")
    if used["can"] and used["mdsi"]:
        rule = (
            f"A driver is labelled{' by the rule' if sources['given'] else ''} only when the questionnaire and "
            "the driving agree: risky when the "
            "MDSI's risky and high-velocity factors dominate and the mean speed is an outlier above the cohort "
            f"({test} test) with throttle above the cohort mean; cautious symmetrically (patient and careful "
            "factors, below)."
        )
    elif used["can"]:
        rule = (
            "There were no MDSI answers, so the rule used the driving alone where it labels at all "
            "(style.require_questionnaire): risky when the mean speed is an outlier above the cohort "
            f"({test} test) with throttle above the cohort mean; cautious symmetrically (below)."
        )
    else:
        rule = (
            "No CAN telemetry was used, so the label rule (which needs the driving) labelled no one"
            + ("" if used["mdsi"] else " and no MDSI questionnaire either")
            + "."
        )
    parts = [] if (sources["given"] and not used["can"]) else [rule]
    if sources["given"]:
        parts.append(
            f"{sources['given']} label(s) were given by hand in the study's drivers.csv and used as given "
            "(`label_source` = `given`)"
            + (
                f"; {sources['computed']} come from the rule (`label_source` = `computed`)."
                if sources["computed"]
                else "."
            )
        )
        if not used["can"]:
            parts.append(
                "Neither CAN telemetry nor "
                + ("" if not used["mdsi"] else "the driving for ")
                + ("the MDSI questionnaire" if not used["mdsi"] else "the rule")
                + " was used to label anyone."
            )
    parts.append("Everyone else stays unlabelled, and `label_reason` says why.")
    return [" ".join(parts)]


def _demonstrations(used: dict[str, bool]) -> list[str]:
    if not used["interviews"]:
        return ["No interviews were used: the build holds no demonstrations.", ""]
    return [
        "Demonstrations come from the interviews of labelled drivers only: decision units are "
        "structured into Situation, Reasoning and an atomic action (`stop`, `lane_changing_left`, "
        "`lane_changing_right`, `normal_behavior`, `maintain_speed`, `speed_up`, `speed_down`), scored, "
        "and chosen per style; every unit keeps the file and line or cell it came from.",
        "",
    ]


def _subjective(used: dict[str, bool]) -> list[str]:
    said = [w for w, k in (("Self-reports", "mdsi"), ("recalled decisions", "interviews")) if used[k]]
    if not said:
        return []
    line = f"- {' and '.join(said)} are subjective" if len(said) > 1 else f"- {said[0]} are subjective"
    if used["interviews"]:
        line += "; the action of a demonstration is assigned by a lexicon and should be curated"
    return [line + "."]


def _files_table(counts: dict[str, int]) -> list[str]:
    lines = [
        "| record set | records | files |",
        "| --- | ---: | --- |",
        f"| drivers | {counts['drivers']} | `{Processed.DRIVERS_CSV}`, `{Processed.DRIVERS_PARQUET}` |",
    ]
    if counts["telemetry_rows"]:
        lines.append(f"| telemetry | {counts['telemetry_rows']} | `{Processed.rel_telemetry('<id>')}` |")
    if counts["demonstrations"]:
        lines.append(
            f"| demonstrations | {counts['demonstrations']} | `{Processed.rel_demonstrations('<style>')}`, "
            f"`{DEMONSTRATIONS_TABLE}` |"
        )
    if counts["units"]:
        lines.append(f"| decision units | {counts['units']} | `{Processed.UNITS_PARQUET}` |")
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
    used = inputs_used(processed, files, counts)
    lines = _header(options, counts, used) + ["", f"# {options.name or 'Dataset (name not stated)'}", ""]
    if options.synthetic:
        lines += [
            "> **This dataset is synthetic.** It is the sample study that ships with mad-data, generated "
            "from one seed and calibrated to the published cohort figures. No real driver, vehicle or "
            "interview is in it; use it to try the toolkit and to test code, never as evidence about drivers.",
            "",
        ]
    lines += [
        (" ".join(options.description.split()) if options.description else generic_description(used))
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
        *_labelling(cohort, used, _label_sources(processed, files)),
        *_labels_line(cohort.get("labels", {})),
        "",
        *_demonstrations(used),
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
        "- Two styles only (risky, cautious)"
        + (
            "; the labels depend on the outlier test and its options, recorded in `cohort.json`."
            if used["can"]
            else "; the labels are the study's own, given by hand."
        ),
        *_subjective(used),
        "- The sample study bundled with mad-data (its `raw/` folder and the `processed/` built from it) is "
        "synthetic; only a build of a study's own raw data describes real drivers"
        + (" - and this build is that synthetic sample." if options.synthetic else "."),
        *(
            ["- Interviews may name places or people; review before publishing a real study's data."]
            if used["interviews"]
            else []
        ),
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
        for rel in sorted(members(files, Processed.DEMONSTRATIONS_GLOB))
        for _, row in jsonl_objects(processed / rel, (processed / rel).read_text(encoding="utf-8").splitlines())
    ]
    if not rows:
        return None
    names = list(dict.fromkeys(key for row in rows for key in row))
    try:
        table = pa.Table.from_pylist([{k: row.get(k) for k in names} for row in rows])
    except (pa.ArrowInvalid, pa.ArrowTypeError) as exc:
        raise InputError(Processed(processed).demonstrations_dir, f"records do not make one table: {exc}") from None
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
    if Processed.DRIVERS_CSV not in files and Processed.DRIVERS_PARQUET not in files:
        raise InputError(
            Processed(processed).drivers_csv, "not found: the dataset card describes a built processed/ folder"
        )
    counts = _counts(processed, files)
    table = write_demonstrations_table(processed, files)
    files = sorted([*files, table]) if table else files
    (processed / CARD).write_text(card(processed, files, options, counts), encoding="utf-8")
    write_croissant(processed, files, options, counts, OWN_FILES)
    write_checksums(processed)
    return [*([table] if table else []), CARD, CROISSANT, SUMS]
