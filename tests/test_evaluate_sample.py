"""The synthetic runs: deterministic, small, documented as synthetic, and scored the way the
paper reports its conditions; the evaluation's outputs are the same bytes every time."""

import filecmp
import json

import jsonschema
import pandas as pd
import pytest

from conftest import RAW
from mad_data.core.conditions import CONDITIONS
from mad_data.evaluate import load_options, run_evaluation
from mad_data.evaluate.models import PUBLIC_RECORDS, EvaluationMetrics
from mad_data.sample.runs import write_runs


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sample") / "runs"
    files = write_runs(folder)
    assert files == sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())
    return folder


@pytest.fixture(scope="module")
def scored(runs, tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "results"
    options, config = load_options(None, runs)
    result = run_evaluation(runs, out, options, jobs=2, config_file=config)
    return result


def files_of(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


def test_regenerating_gives_identical_bytes_and_the_sample_is_small(runs, tmp_path):
    again = tmp_path / "again"
    write_runs(again)
    assert files_of(again) == files_of(runs)
    match, mismatch, errors = filecmp.cmpfiles(runs, again, files_of(runs), shallow=False)
    assert mismatch == [] and errors == []
    assert sum(p.stat().st_size for p in runs.rglob("*") if p.is_file()) < 3 * 1024 * 1024
    readme = (runs / "README.md").read_text()
    assert readme.startswith("# Synthetic agent runs") and "**Everything in this folder is synthetic.**" in readme
    assert sorted(p.name for p in runs.iterdir() if p.is_dir()) == sorted(CONDITIONS)
    other = tmp_path / "other"
    write_runs(other, seed=1)
    assert files_of(other) != files_of(runs)  # file stamps and contents follow the seed


def test_committed_sample_runs_match_the_generator(runs):
    committed = RAW / "runs"
    if not committed.is_dir():
        pytest.skip("raw/runs is not in the repository yet (mad-data sample writes it once integrated)")
    assert files_of(committed) == files_of(runs)
    _, mismatch, errors = filecmp.cmpfiles(committed, runs, files_of(runs), shallow=False)
    assert mismatch == [] and errors == []


def test_defective_runs_have_their_statuses_and_reasons(scored, runs):
    def name(run, pattern):
        return next((runs / run).glob(pattern)).relative_to(runs).as_posix()

    result = {r.run_id: r for r in scored.metrics.runs}
    assert len(result) == 24
    assert {k: r.status for k, r in result.items() if r.status != "ok"} == {
        "DN/run-03": "partial",
        "DR/run-02": "partial",
        "FC/run-03": "failed",
        "FR/run-02": "partial",
    }
    assert scored.status_counts == {"ok": 20, "partial": 3, "failed": 1}
    dn = name("DN/run-03", "canbus_log*")
    last = (runs / dn).read_text().splitlines()[-1]
    n_lines = len((runs / dn).read_text().splitlines())
    assert result["DN/run-03"].reasons == [
        f"{dn}:{n_lines}: expected 4 comma-separated fields (timestamp,speed,throttle,brake), got 3: {last!r}"
    ]
    dr = name("DR/run-02", "collision*")
    assert len(result["DR/run-02"].reasons) == 1
    assert result["DR/run-02"].reasons == [
        f"{dr}:3: tick count '73O1' is not a count; the collision counts, its time placed by its waypoints "
        "(119 in run_time_number 2)"
    ]
    # all four lines count: the one with the garbled tick is placed by its waypoints
    assert (result["DR/run-02"].collisions_logged, result["DR/run-02"].collisions) == (4, 4)
    assert result["FC/run-03"].reasons == [f"{name('FC/run-03', 'canbus_log*')}: empty log (0 bytes)"]
    fr = name("FR/run-02", "canbus_log*")
    reasons = result["FR/run-02"].reasons
    assert reasons[:2] == [f"{fr}:121: speed is nan (2 such lines: 121, 122)", f"{fr}:301: negative speed -0.412 km/h"]
    assert reasons[2].startswith(f"{fr}:502: timestamp ") and reasons[2].endswith(" (line 501)") and len(reasons) == 3
    mc = result["MC/run-02"]
    assert (mc.status, mc.sim_clock, mc.collisions) == ("ok", "last_event", 0)
    gpt = result["MR/run-01"].gpt
    assert (result["MR/run-01"].status, gpt.repaired, gpt.parse_failed) == ("ok", 3, 2)
    fc = next(c for c in scored.metrics.conditions if c.condition == "FC")
    assert (fc.n_runs, fc.n_scored, fc.n_failed, fc.run_ids) == (3, 2, 1, ["FC/run-01", "FC/run-02", "FC/run-03"])


def test_conditions_differ_the_way_the_paper_reports(scored):
    c = {x.condition: x for x in scored.metrics.conditions}
    for method in "DFM":
        cautious, risky = c[method + "C"], c[method + "R"]
        middle = c.get(method + "N", c["DN"])
        assert cautious.mean_speed_mps < middle.mean_speed_mps < risky.mean_speed_mps
        assert cautious.mean_throttle_pct < middle.mean_throttle_pct < risky.mean_throttle_pct
        assert cautious.mean_brake_pct > middle.mean_brake_pct > risky.mean_brake_pct
        assert cautious.collisions_per_km_study < risky.collisions_per_km_study
    speed = {k: v.mean_speed_mps for k, v in c.items()}
    assert speed["DC"] > speed["FC"] > speed["MC"] and speed["DR"] < speed["FR"] < speed["MR"]
    assert speed["DN"] > speed["FN"] and c["DN"].mean_brake_pct < c["FN"].mean_brake_pct
    rate = {k: v.collisions_per_km_study for k, v in c.items()}
    assert rate["MC"] < rate["FC"] < rate["DC"] and rate["MR"] > rate["FR"] > rate["DR"] and rate["DN"] > rate["FN"]
    separation = scored.metrics.comparisons.separation
    for metric in ("speed", "throttle", "brake", "collisions_per_km_study"):
        ranks = {s.method: s.rank for s in separation if s.metric == metric}
        assert ranks == {"multi-alignment": 1, "feedback": 2, "demonstrations": 3}, metric
    # at run level (3 runs a condition, FC 2) the Welch interval of the difference of run means
    # decides: the aligned conditions of feedback and multi-alignment differ from their baselines
    # as intended; demonstrations' DC and DR are within noise of DN but not shown equivalent
    # either: undetermined (before issue 23 all six read "not-distinguishable, agrees = no",
    # because no Mann–Whitney p of 3 vs 3 runs can go below 0.1)
    checks = {s.condition: s for s in scored.metrics.comparisons.style_check}
    assert {k: (s.measured, s.agrees) for k, s in checks.items()} == {
        "DC": ("undetermined", None),
        "DN": ("baseline", None),
        "DR": ("undetermined", None),
        "FC": ("cautious", True),
        "FN": ("baseline", None),
        "FR": ("risky", True),
        "MC": ("cautious", True),
        "MR": ("risky", True),
    }
    assert checks["MR"].baseline == "DN" and checks["FR"].baseline == "FN"
    assert (checks["MR"].unit, checks["MR"].n, checks["MR"].n_baseline, checks["MR"].test) == ("run", 3, 3, "welch")
    dr = checks["DR"]
    assert dr.speed_ci_low < 0 < dr.speed_ci_high and dr.speed_mde > abs(dr.speed_effect)
    assert dr.reason.endswith("but the interval reaches beyond ± 5 % of DN: the data cannot decide")
    # the paper's claim as planned contrasts: speed and throttle support it, brake and the
    # collision rate cannot decide at 3 runs a condition
    contrasts = scored.metrics.comparisons.contrasts
    assert {c.metric: c.verdict for c in contrasts.claims} == {
        "speed": "supported",
        "throttle": "supported",
        "brake": "undetermined",
        "collisions_per_km_study": "undetermined",
    }
    assert contrasts.verdict == "undetermined" and len(contrasts.contrasts) == 24
    kw = {k.metric: k for k in scored.metrics.comparisons.kruskal_wallis}
    assert all(kw[m].p_value < 0.01 for m in ("speed", "throttle", "brake", "collisions_per_km_study"))
    assert kw["speed"].n == {"DC": 3, "DN": 3, "DR": 3, "FC": 2, "FN": 3, "FR": 3, "MC": 3, "MR": 3}


def test_minute_level_style_check_is_an_option_labelled_as_such(runs, tmp_path):
    options = load_options(None, runs)[0].model_copy(update={"comparison_unit": "minute", "figures": False})
    comparisons = run_evaluation(runs, tmp_path / "out", options).metrics.comparisons
    assert comparisons.unit == "minute" and "independent" in comparisons.unit_note
    assert {s.condition: s.measured for s in comparisons.style_check} == {
        "DC": "cautious",
        "DN": "baseline",
        "DR": "risky",
        "FC": "cautious",
        "FN": "baseline",
        "FR": "risky",
        "MC": "cautious",
        "MR": "risky",
    }
    assert {p.unit for p in comparisons.pairwise} == {"minute"}
    assert {s.metric for s in comparisons.separation} == {
        "speed",
        "throttle",
        "brake",
        "collisions_per_km_binned_minutes",
    }


def test_metrics_json_follows_its_schema_and_says_which_choices_produced_it(scored, runs):
    data = json.loads((scored.out_dir / "metrics.json").read_text())
    jsonschema.validate(data, EvaluationMetrics.model_json_schema())
    assert {name: model.__name__ for name, model in PUBLIC_RECORDS.items()} == {
        "evaluation_metrics": "EvaluationMetrics",
        "run_metrics": "RunMetrics",
        "condition_metrics": "ConditionMetrics",
    }
    run = data["runs"][0]
    assert (run["time_base"], run["distance_source"], run["collision_rate"], run["integration"]) == (
        "sim",
        "speed",
        "study",
        "trapezoid",
    )
    assert run["fixed_step_s"] == 0.0015  # from the sample's fixed_step_s_by_condition
    prov = data["provenance"]
    assert prov["config_file"] == "mad-data.toml" and prov["config"]["fixed_step_s_by_condition"]["MC"] == 0.0009
    in_runs = [p for code in CONDITIONS for p in (runs / code).rglob("*") if p.is_file()]
    assert sorted(prov["inputs"]) == sorted(p.relative_to(runs).as_posix() for p in in_runs)
    assert all(len(v) == 64 for v in prov["inputs"].values())
    text = (scored.out_dir / "metrics.json").read_text()
    assert "NaN" not in text and "Infinity" not in text


def test_outputs_are_complete_and_the_same_bytes_every_time(scored, runs, tmp_path):
    out = scored.out_dir
    assert files_of(out) == [
        ".mad-data-output.json",  # the marker: evaluate wrote this folder, and these files
        "collisions.csv",
        "comparisons/contrast_claims.csv",
        "comparisons/contrasts.csv",
        "comparisons/kruskal_wallis.csv",
        "comparisons/mixed_model.csv",
        "comparisons/pairwise.csv",
        "comparisons/separation.csv",
        "comparisons/style_check.csv",
        "condition_minutes.csv",
        "conditions.csv",
        "figures/coach_judgements.pdf",
        "figures/coach_judgements.png",
        "figures/collision_rate.pdf",
        "figures/collision_rate.png",
        "figures/driver_actions.pdf",
        "figures/driver_actions.png",
        "figures/guideline_growth.pdf",
        "figures/guideline_growth.png",
        "figures/pedals_speed.pdf",
        "figures/pedals_speed.png",
        "figures/per_minute_brake.pdf",
        "figures/per_minute_brake.png",
        "figures/per_minute_speed.pdf",
        "figures/per_minute_speed.png",
        "figures/per_minute_throttle.pdf",
        "figures/per_minute_throttle.png",
        "gpt_answers.csv",
        "metrics.json",
        "per_minute.csv",
        "runs.csv",
    ] + sorted(
        f"steps/condition={r.condition}/run={r.run_id.split('/')[1]}/part-0.parquet"
        for r in scored.metrics.runs
        if r.samples
    )
    import pyarrow.dataset as ds

    steps = ds.dataset(out / "steps", partitioning="hive").to_table().to_pandas()
    assert list(steps.columns) == [
        "run_id",
        "line",
        "wall_s",
        "t_s",
        "speed_mps",
        "throttle_pct",
        "brake_pct",
        "moving",
        "distance_m",
        "minute",
        "condition",
        "run",
    ]
    assert len(steps) == sum(r.samples for r in scored.metrics.runs)
    assert list(pd.read_csv(out / "runs.csv")["run_id"]) == [r.run_id for r in scored.metrics.runs]
    assert (out / "figures/collision_rate.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "figures/collision_rate.pdf").read_bytes()[:5] == b"%PDF-"
    again = tmp_path / "again"
    options, config = load_options(None, runs)
    run_evaluation(runs, again, options, jobs=1, config_file=config)
    assert files_of(again) == files_of(out)
    for name in files_of(out):
        if name.endswith(".parquet"):
            assert pd.read_parquet(again / name).equals(pd.read_parquet(out / name))
        else:
            assert (again / name).read_bytes() == (out / name).read_bytes(), name
