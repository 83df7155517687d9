"""The cohort section: the driver table, the speed and throttle distribution with the labelled
drivers marked, and the study's summary sentence computed from ``processed/drivers.csv`` and
``processed/cohort.json``."""

from __future__ import annotations

from pathlib import Path

from mad_data.core.catalog import DRIVER_REQUIRED, Processed
from mad_data.core.records import MDSI_COLUMNS
from mad_data.report import figures as fig
from mad_data.report.cohort_robustness import questionnaire_blocks, sensitivity_blocks
from mad_data.report.document import (
    Column,
    Figure,
    Formats,
    Paragraph,
    Section,
    Table,
    format_value,
)
from mad_data.report.inputs import Inputs, flag, get, number, read_csv, read_json
from mad_data.stats import OUTLIER_TEST_NAMES

REQUIRED = DRIVER_REQUIRED
LABELS = ("risky", "cautious", "unlabelled")
_FACTOR_NAMES = {column: factor for factor, column in MDSI_COLUMNS.items()}


def read_drivers(processed: Path, inputs: Inputs) -> tuple[list[dict], dict, list[str]]:
    """The driver rows (typed), the cohort figures, and the MDSI factor columns present."""
    path = Processed(processed).drivers_csv
    rows = read_csv(path, REQUIRED)
    drivers = []
    header = set(rows[0][1]) if rows else set()
    factors = [c for c in MDSI_COLUMNS.values() if c in header]
    for line, row in rows:
        if not row["driver_id"]:
            raise_input(path, line, "driver_id", "empty driver id")
        if row["label"] not in LABELS:
            raise_input(path, line, "label", f"expected one of {', '.join(LABELS)}, got {row['label']!r}")
        test = row.get("outlier_test") or "esd"
        d = {
            "driver_id": row["driver_id"],
            "group": row.get("group", ""),
            "label": row["label"],
            "label_reason": row["label_reason"],
            "mdsi_style": row.get("mdsi_style") or None,
            "outlier_test": test,
            "line": line,
        }
        for column in (
            "mean_speed_mps",
            "mean_throttle_pct",
            "mean_brake_pct",
            "speed_dev_pct",
            "throttle_dev_pct",
            "speed_z",
            "throttle_z",
            "mdsi_risky_score",
            "mdsi_cautious_score",
            *factors,
        ):
            d[column] = number(path, line, column, row.get(column))
        d["speed_outlier"] = flag(path, line, f"speed_{test}_outlier", row.get(f"speed_{test}_outlier"))
        d["throttle_outlier"] = flag(path, line, f"throttle_{test}_outlier", row.get(f"throttle_{test}_outlier"))
        drivers.append(d)
    if not drivers:
        raise_input(path, 2, None, "no driver rows")
    inputs.note("processed", processed, path)
    cohort_path = Processed(processed).cohort_json
    cohort = read_json(cohort_path)
    if not isinstance(cohort, dict):
        raise_input(cohort_path, None, None, "expected a JSON object")
    for channel in ("speed", "throttle"):
        get(cohort, cohort_path, channel, "n", kind=int)
    inputs.note("processed", processed, cohort_path)
    return drivers, cohort, factors


def raise_input(path, line, field, message):
    from mad_data.core.errors import InputError

    raise InputError(path, message, line=line, field=field)


def _mean_of(cohort: dict, path: Path, channel: str, drivers: list[dict], column: str) -> float | None:
    value = get(cohort, path, channel, "mean", required=False)
    if isinstance(value, (int, float)):
        return float(value)
    values = [d[column] for d in drivers if d[column] is not None]
    return sum(values) / len(values) if values else None


def _dev(value: float, formats: Formats) -> str:
    text = format_value(abs(value), "float", formats)
    return f"{text} % {'higher' if value > 0 else 'lower'} than average"


def summary_sentence(drivers: list[dict], speed: float | None, throttle: float | None, formats: Formats) -> str:
    """The study's sentence, with the numbers computed from the data."""
    f = lambda v: format_value(v, "float", formats)
    if speed is None or throttle is None:
        return "The cohort has no speed or throttle means."
    parts = [
        f"Across the {len(drivers)} drivers, the average speed of all drivers was {f(speed)} m/s and the "
        f"average throttle percentage was {f(throttle)} %."
    ]
    for label, order, word in (("risky", True, "above"), ("cautious", False, "below")):
        members = sorted(
            (d for d in drivers if d["label"] == label and d["mean_speed_mps"] is not None),
            key=lambda d: d["mean_speed_mps"],
            reverse=order,
        )
        if not members:
            parts.append(f"No driver is labelled {label}.")
            continue
        speeds = ", ".join(
            f"{d['driver_id']} {f(d['mean_speed_mps'])} m/s ({_dev(d['speed_dev_pct'], formats)})" for d in members
        )
        throttles = ", ".join(
            f"{f(d['mean_throttle_pct'])} % ({_dev(d['throttle_dev_pct'], formats)})"
            for d in members
            if d["mean_throttle_pct"] is not None
        )
        count = f"{len(members)} driver{'s' if len(members) != 1 else ''}"
        parts.append(
            f"{count} labelled {label} drove {word} the cohort: {speeds}; throttle {throttles}; "
            f"their questionnaire reported a {label} style."
        )
    claimed = [d for d in drivers if d["label"] == "unlabelled" and d["mdsi_style"] in ("risky", "cautious")]
    if claimed:
        names = ", ".join(f"{d['driver_id']} ({d['mdsi_style']})" for d in claimed)
        parts.append(
            f"{len(claimed)} driver{'s' if len(claimed) != 1 else ''} reported a style the driving data "
            f"did not support and stay unlabelled: {names}."
        )
    return " ".join(parts)


def _signed(value: float | None) -> str:
    return "no throttle" if value is None else f"{value:+.2f} %"


def throttle_claim(drivers: list[dict], test: str) -> dict:
    """The paper says its risky drivers' speeds *and throttle percentages* were "significantly above
    the average". The speed half is what the label rule tests; the throttle half is tested here,
    from the data: which drivers the throttle outlier test (the configured one) flags, and whether
    every driver labelled risky is among those flagged above the mean."""
    flagged = [d for d in drivers if d["throttle_outlier"]]
    above = sorted(d["driver_id"] for d in flagged if (d["throttle_dev_pct"] or 0) > 0)
    below = sorted(d["driver_id"] for d in flagged if (d["throttle_dev_pct"] or 0) < 0)
    risky = sorted(d["driver_id"] for d in drivers if d["label"] == "risky")
    missing = [r for r in risky if r not in above]
    by_id = {d["driver_id"]: d["throttle_dev_pct"] for d in drivers}
    name = OUTLIER_TEST_NAMES.get(test, test)
    listed = lambda ids: ", ".join(ids) if ids else "none"
    text = (
        f"Throttle, tested: the paper reports its risky drivers' throttle as significantly above the average. "
        f"The throttle outlier test ({name}) flags {listed(above)} above the cohort mean and {listed(below)} below it."
    )
    if not risky:
        holds, text = None, text + " No driver is labelled risky, so the claim cannot be checked."
    elif missing:
        holds = False
        text += (
            f" Of the {len(risky)} drivers labelled risky ({', '.join(risky)}), {len(risky) - len(missing)} "
            f"{'is' if len(risky) - len(missing) == 1 else 'are'} flagged, so the claim does not hold for throttle "
            f"in these data: {', '.join(f'{d} ({_signed(by_id[d])} against the mean)' for d in missing)} "
            f"{'is' if len(missing) == 1 else 'are'} not flagged."
        )
    else:
        holds = True
        text += f" Every driver labelled risky ({', '.join(risky)}) is flagged above the mean: the claim holds."
    return {
        "test": test,
        "above": above,
        "below": below,
        "risky": risky,
        "not_flagged": missing,
        "holds": holds,
        "text": text,
    }


def cohort_section(processed: Path, inputs: Inputs, formats: Formats, figures_dir: Path | None, dpi: int) -> Section:
    drivers, cohort, factors = read_drivers(processed, inputs)
    cohort_path = Processed(processed).cohort_json
    speed = _mean_of(cohort, cohort_path, "speed", drivers, "mean_speed_mps")
    throttle = _mean_of(cohort, cohort_path, "throttle", drivers, "mean_throttle_pct")
    test = drivers[0]["outlier_test"]
    section = Section("cohort", "Cohort: driving styles of the human drivers")
    sentence = summary_sentence(drivers, speed, throttle, formats)
    section.add(Paragraph(sentence))
    claim = throttle_claim(drivers, test)
    section.add(Paragraph(claim["text"]))

    def member(d):
        return {
            k: d[k]
            for k in (
                "driver_id",
                "mean_speed_mps",
                "speed_dev_pct",
                "mean_throttle_pct",
                "throttle_dev_pct",
                "mdsi_style",
            )
        }

    section.numbers = {
        "drivers": len(drivers),
        "mean_speed_mps": speed,
        "mean_throttle_pct": throttle,
        "sd_speed_mps": get(cohort, cohort_path, "speed", "sd", required=False),
        "sd_throttle_pct": get(cohort, cohort_path, "throttle", "sd", required=False),
        "outlier_test": test,
        "stationary": cohort.get("stationary"),
        "labels": {label: sorted(d["driver_id"] for d in drivers if d["label"] == label) for label in LABELS},
        "risky": [
            member(d) for d in sorted(drivers, key=lambda d: -(d["mean_speed_mps"] or 0)) if d["label"] == "risky"
        ],
        "cautious": [
            member(d) for d in sorted(drivers, key=lambda d: d["mean_speed_mps"] or 0) if d["label"] == "cautious"
        ],
        "reported_not_shown": [
            {"driver_id": d["driver_id"], "mdsi_style": d["mdsi_style"]}
            for d in drivers
            if d["label"] == "unlabelled" and d["mdsi_style"] in ("risky", "cautious")
        ],
        "sentence": sentence,
        "throttle_claim": claim,
    }
    summary_rows = []
    for channel, column, unit in (("speed", "mean_speed_mps", "m/s"), ("throttle", "mean_throttle_pct", "%")):
        values = [d[column] for d in drivers if d[column] is not None]
        esd = get(cohort, cohort_path, channel, "tests", "esd", "outliers", required=False)
        summary_rows.append(
            [
                f"mean {channel} ({unit})",
                len(values),
                get(cohort, cohort_path, channel, "mean", required=False),
                get(cohort, cohort_path, channel, "sd", required=False),
                min(values) if values else None,
                max(values) if values else None,
                esd,
            ]
        )
    section.add(
        Table(
            "cohort_summary",
            "Cohort statistics of the drivers' means (each driver weighs the same; sd "
            "with n − 1; outliers by the generalised ESD).",
            [
                Column("quantity", "quantity", "text"),
                Column("n", "drivers", "int"),
                Column("mean", "mean"),
                Column("sd", "sd"),
                Column("min", "min"),
                Column("max", "max"),
                Column("esd_outliers", "ESD outliers", "int"),
            ],
            summary_rows,
        )
    )
    rows = [
        [
            d["driver_id"],
            d["group"],
            d["mean_speed_mps"],
            d["speed_dev_pct"],
            d["mean_throttle_pct"],
            d["throttle_dev_pct"],
            d["speed_outlier"],
            d["mdsi_risky_score"],
            d["mdsi_cautious_score"],
            d["mdsi_style"],
            d["label"],
            d["label_reason"],
        ]
        for d in drivers
    ]
    section.add(
        Table(
            "cohort_drivers",
            f"Drivers: mean speed and throttle, deviation from the cohort mean, speed outlier "
            f"({test}), MDSI style scores (1–6), self-reported style, label and why.",
            [
                Column("driver_id", "driver", "text"),
                Column("group", "group", "text"),
                Column("mean_speed_mps", "speed", unit="m/s"),
                Column("speed_dev_pct", "speed dev.", unit="%"),
                Column("mean_throttle_pct", "throttle", unit="%"),
                Column("throttle_dev_pct", "throttle dev.", unit="%"),
                Column("speed_outlier", "outlier", "bool"),
                Column("mdsi_risky_score", "MDSI risky"),
                Column("mdsi_cautious_score", "MDSI cautious"),
                Column("mdsi_style", "reported", "text"),
                Column("label", "label", "text"),
                Column("label_reason", "reason", "text", latex="p{5.2cm}"),
            ],
            rows,
        )
    )
    sensitivity_blocks(section, cohort, formats)
    questionnaire_blocks(section, cohort)
    if factors:
        section.add(
            Table(
                "cohort_mdsi",
                "MDSI factor scores (mean of the factor's items, reverse-keyed items as 7 − x; scale 1–6).",
                [
                    Column("driver_id", "driver", "text"),
                    *[Column(c, _FACTOR_NAMES[c]) for c in factors],
                    Column("label", "label", "text"),
                ],
                [[d["driver_id"], *[d[c] for c in factors], d["label"]] for d in drivers],
            )
        )
    if figures_dir is not None:
        means = {"speed": speed, "throttle": throttle}
        fig.cohort_distribution(figures_dir, drivers, means, dpi)
        section.add(
            Figure(
                "cohort_distribution",
                "Distribution of the drivers' mean speed (m/s) and mean throttle "
                "(%); labelled drivers marked (risky: solid vermillion, cautious: "
                "dotted blue); dashed: cohort mean.",
            )
        )
        fig.cohort_scatter(figures_dir, drivers, means, dpi)
        section.add(
            Figure("cohort_scatter", "Mean throttle (%) against mean speed (m/s) per driver, labelled drivers named.")
        )
    return section
