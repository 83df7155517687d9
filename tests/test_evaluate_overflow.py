"""A fleet of 40 runs a condition: scipy's exact Mann–Whitney counts C(80, 40) ≈ 1.1 × 10²³ splits,
a whole number beyond int64. The comparison tables write it digit for digit (the crash it was:
``OverflowError: Python int too large to convert to C long`` in ``_typed``), and every output of
the evaluation is written."""

import json
import math
import re
from pathlib import Path

import pandas as pd
import pytest

from mad_data.core.catalog import Results
from mad_data.core.writers import write_csv
from mad_data.evaluate import api, load_options, run_evaluation
from mad_data.sample.runs import CONFIG, PROFILES, _run

RUNS = 40  # a condition: 80 pooled values, within the exact test's 100 and C(80, 40) > 2**63 − 1
SPLITS = math.comb(2 * RUNS, RUNS)
ROW = re.compile(r"^([^,\n]+),([^,\n]+),([^,\n]+),([^,\n]+)$", re.MULTILINE)


def _scaled(canbus: str, i: int) -> str:
    """The canbus log of copy ``i``: speeds up and pedals down by a per mille each, so each run has
    its own means and every pair of conditions is tested without ties (scipy's exact test, no
    Monte Carlo to wait for)."""
    up, down = 1.0 + i / 1000.0, 1.0 - i / 1000.0
    header, body = canbus.split("\n", 1)
    return (
        header
        + "\n"
        + ROW.sub(
            lambda m: (
                f"{m.group(1)},{float(m.group(2)) * up:.3f},{float(m.group(3)) * down:.4f},"
                f"{float(m.group(4)) * down:.4f}"
            ),
            body,
        )
    )


def _fleet(root: Path) -> None:
    """``RUNS`` runs a condition of the eight, in the framework's formats (the fleet benchmark's
    run writer): one generated run a condition, its copies' speeds scaled apart."""
    for k, code in enumerate(PROFILES):
        files = _run(code, 100 + k, 1000 + k, 17)
        for i in range(RUNS):
            folder = root / code / f"run-{i:03d}"
            folder.mkdir(parents=True)
            for name, text in files.items():
                if name.startswith("canbus_log"):
                    text = _scaled(text, i)
                (folder / name).write_text(text, encoding="utf-8")
    steps = "\n".join(f"{c} = {p['step']}" for c, p in PROFILES.items())
    (root / "mad-data.toml").write_text(CONFIG.format(steps=steps), encoding="utf-8")


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    root = tmp_path_factory.mktemp("fleet")
    _fleet(root / "runs")
    options, config = load_options(None, root / "runs")
    options = options.model_copy(update={"figures": False})
    return run_evaluation(root / "runs", root / "out", options, config_file=config)


def test_the_exact_tests_split_count_beyond_int64_is_written_digit_for_digit(fleet):
    out = Results(fleet.out_dir)
    text = pd.read_csv(out.comparison("pairwise"), dtype=str, keep_default_na=False)
    speed = text[(text["metric"] == "speed") & (text["a"] == "DC") & (text["b"] == "DN")].iloc[0]
    assert (speed["n_a"], speed["n_b"], speed["test_method"]) == ("40", "40", "exact")
    assert speed["permutations"] == "107507208733336176461620" == str(SPLITS)
    assert SPLITS > 2**63 - 1
    pairs = json.loads(out.metrics_json.read_text())["comparisons"]["pairwise"]
    record = next(p for p in pairs if (p["metric"], p["a"], p["b"]) == ("speed", "DC", "DN"))
    assert record["permutations"] == SPLITS  # the CSV says what metrics.json says
    # every pair of every metric: 40 against 40 distinct values, the same count
    assert set(text["test_method"]) == {"exact"} and set(text["permutations"]) == {str(SPLITS)}


def test_every_output_of_the_fleet_is_written(fleet):
    files = set(fleet.files)
    tables = ("kruskal_wallis", "pairwise", "separation", "style_check", "contrasts", "contrast_claims")
    expected = {
        Results.METRICS_JSON,
        Results.RUNS_CSV,
        Results.CONDITIONS_CSV,
        Results.PER_MINUTE_CSV,
        Results.CONDITION_MINUTES_CSV,
        Results.COLLISIONS_CSV,
        Results.GPT_ANSWERS_CSV,
        *(Results.rel_comparison(name) for name in tables),
    }
    assert expected <= files, expected - files
    assert sum(f.startswith(Results.STEPS_DIR + "/") for f in files) == RUNS * len(PROFILES)
    for rel in expected:
        assert (fleet.out_dir / rel).stat().st_size > 0, rel
    runs = pd.read_csv(fleet.out_dir / Results.RUNS_CSV)
    assert len(runs) == RUNS * len(PROFILES) and runs["mean_speed_mps"].nunique() == len(runs)


def test_typed_keeps_whole_numbers_beyond_int64_and_types_the_rest_as_before(tmp_path):
    u64 = math.comb(68, 34)  # beyond int64, within uint64: the smallest such count of n against n
    frame = api._typed(
        [
            {"big": SPLITS, "u64": u64, "u64_gap": u64, "small": 3, "gap": 1},
            {"big": None, "u64": u64 + 1, "u64_gap": None, "small": 4, "gap": None},
            {"big": 5, "u64": 7, "u64_gap": 7, "small": 2**63 - 1, "gap": 2},
        ]
    )
    assert str(frame["small"].dtype) == "Int64"  # within int64: Int64, as before
    assert frame["big"].tolist() == [SPLITS, None, 5]
    write_csv(frame, tmp_path / "t.csv")
    assert (tmp_path / "t.csv").read_text().splitlines() == [
        "big,u64,u64_gap,small,gap",
        f"{SPLITS},{u64},{u64},3,1.000000",  # a gap makes the small whole numbers floats, as before
        f",{u64 + 1},,4,",
        f"5,7,7,{2**63 - 1},2.000000",
    ]
