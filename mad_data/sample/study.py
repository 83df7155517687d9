"""Writing the sample study: configuration, README, DBC, roster, questionnaires, interviews,
agent runs, human evaluation and the CAN logs, into a staging folder moved into place at the end.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from mad_data.core.errors import InputError
from mad_data.engine.commit import StagedOutput, resolve_out
from mad_data.engine.executor import run_all
from mad_data.engine.guard import check_not_inside_output, foreign_error, foreign_files
from mad_data.sample import interviews, mdsi
from mad_data.sample.canlogs import bus_log, write_log
from mad_data.sample.humaneval import write_humaneval
from mad_data.sample.roster import SampleDriver, roster
from mad_data.sample.runs import write_runs

SEED = 20240624

CONFIG_TOML = """\
# mad-data study configuration. Paths are relative to this folder.

[study]
name = "mad-data sample study (synthetic)"
drivers = "drivers.csv"

[can]
database = "can/vehicle.dbc"
on_bad_frame = "error"   # "skip" counts malformed frames in the ingest report instead

[can.channels.speed_mps]
signal = "VEHICLE_SPEED.SPEED"   # km/h in the DBC, converted to m/s
[can.channels.throttle_pct]
signal = "PEDALS.THROTTLE"
[can.channels.brake_pct]
signal = "PEDALS.BRAKE"
[can.channels.steering_deg]
signal = "STEERING.STEER_ANGLE"

[resample]
rate_hz = 10.0      # tidy time base
max_gap_s = 1.0     # no value is held across a longer gap between frames

[driver_stats]
stationary = "include"        # or "exclude": drop samples below stationary_speed_mps
stationary_speed_mps = 0.1

[mdsi]
answers = "mdsi/answers.csv"
key = "mdsi/key.csv"
min_answered = 0.75       # a factor with fewer of its items answered is missing
style_rule = "threshold"  # or "dominant": the style of the highest factor
style_threshold = 4.0     # risky: mean(risky, high-velocity) >= this and above mean(patient, careful)

[style]
speed_test = "esd"        # generalised ESD; or "z", "iqr" (all three are reported)
alpha = 0.05
# max_outliers = 6        # ESD upper bound; default a quarter of the cohort
z_threshold = 2.0
iqr_k = 1.5
throttle_rule = "above_mean"   # or "outlier", "ignore"

[interviews]
folder = "interviews"

[dataset]
synthetic = true   # the dataset card says so
name = "mad-data-driving-styles"
license = "cc-by-4.0"
language = ["zh", "en"]
description = '''Driving-style data for LLM driver agents that are aligned to human driving styles: what a cohort
of drivers did on one urban route (CAN-bus telemetry), what they said about their style (MDSI questionnaire),
which of them the data labels risky or cautious, and the demonstrations - decision processes from their
post-drive interviews, as `{Situation, Reasoning, Action}` memory units - that the agents load. Interviews
are in Chinese, some with an English translation.'''
"""


def _write_driver_log(driver: SampleDriver, index: int, folder: str, seed: int) -> str:
    path = Path(folder) / driver.can_log
    write_log(bus_log(driver, index, seed), path)
    return driver.can_log


SAMPLE_MARK = "# The mad-data sample study (synthetic)"


def _is_sample(folder: Path) -> bool:
    readme = folder / "README.md"
    return readme.is_file() and readme.read_text(encoding="utf-8").startswith(SAMPLE_MARK)


def write_sample(out: str | Path, seed: int = SEED, jobs: int = 1, progress=None, force: bool = False) -> list[str]:
    """Write the sample study into ``out`` (replacing it whole) and return the files written.

    ``progress(label, total)``, when given, returns a function called once per log written.
    The study is written into a temporary sibling folder first and moved into place at the end,
    so an interrupted run leaves ``out`` as it was; a second run on the same folder (under any
    spelling of its path) is refused while the first holds the lock."""
    out = Path(out)
    target = resolve_out(out)
    if target.exists() and not target.is_dir():
        raise InputError(out, "exists and is a file, not a folder; choose another --out")
    check_not_inside_output(out, target, "sample")  # e.g. processed/raw: the next build removes it
    if target.is_dir() and any(target.iterdir()) and not _is_sample(target) and not force:
        raise InputError(out, "exists and is not a mad-data sample study; choose another --out or pass --force")
    with StagedOutput(out, "sample", "sample") as commit:  # locked, staged, moved into place at the end
        _write_study(commit.staging, seed, jobs, progress)
        # the sample is deterministic: what an earlier sample wrote is what this one wrote, so any
        # other file in the folder is the user's (checked before anything is replaced)
        foreign = [] if force else foreign_files(commit.out, commit.staging)
        if foreign:
            raise foreign_error(out, foreign, "the sample", "the sample", tense="does not write")
    out = commit.out
    return sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())


def _write_study(staging: Path, seed: int, jobs: int, progress) -> None:
    (staging / "can").mkdir(parents=True)
    (staging / "mdsi").mkdir()
    (staging / "interviews").mkdir()
    drivers = roster(seed)
    (staging / "mad-data.toml").write_text(CONFIG_TOML, encoding="utf-8")
    (staging / "README.md").write_text(
        resources.files("mad_data.sample").joinpath("README.md").read_text(encoding="utf-8"), encoding="utf-8"
    )
    dbc = resources.files("mad_data.sample").joinpath("vehicle.dbc").read_text(encoding="utf-8")
    (staging / "can" / "vehicle.dbc").write_text(dbc, encoding="utf-8")
    lines = ["driver_id,group,can_log"] + [f"{d.driver_id},{d.group},{d.can_log}" for d in drivers]
    (staging / "drivers.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    (staging / "mdsi" / "key.csv").write_text(mdsi.key_csv(seed), encoding="utf-8")
    (staging / "mdsi" / "answers.csv").write_text(mdsi.answers_csv(drivers, seed), encoding="utf-8")
    interviews.write_interviews(staging / "interviews", drivers, seed)
    write_runs(staging / "runs", seed)  # agent runs of the eight conditions, for `mad-data evaluate`
    write_humaneval(staging / "humaneval", seed)  # questionnaires, for `mad-data report --humaneval`
    tick = progress("writing CAN logs", len(drivers)) if progress else None
    run_all(_write_driver_log, [(d, i, str(staging), seed) for i, d in enumerate(drivers)], jobs=jobs, progress=tick)
