"""The command line's shared help texts and every command's examples (``--help`` ends with them,
docs/cli.md shows them): kept apart from cli.py so the commands stay short."""

EXAMPLES = {
    "build": [
        "mad-data build --raw raw --out processed --jobs 4",
        "mad-data build --raw my-study --out my-processed --on-bad-frame skip",
    ],
    "validate": ["mad-data validate raw"],
    "sample": ["mad-data sample --out /tmp/sample-study"],
    "evaluate": ["mad-data evaluate raw/runs --out results"],
    "prompts": [
        "mad-data prompts --template processed/prompts/demonstration_risky.txt --style cautious --out driver.txt",
        "mad-data prompts --template processed/prompts/demonstration_risky.txt --extract",
    ],
    "report": ["mad-data report --processed processed --results results --humaneval raw/humaneval --out report"],
    "ingest": [
        "mad-data ingest raw/can/D01.blf --dbc raw/can/vehicle.dbc --channel speed_mps=VEHICLE_SPEED.SPEED "
        "--channel throttle_pct=PEDALS.THROTTLE --out d01.parquet"
    ],
    "inspect": ["mad-data inspect raw/can/D01.blf --dbc raw/can/vehicle.dbc"],
    "init": ["mad-data init my-study"],
    "schemas": ["mad-data schemas --out schemas"],
}


def epilog(command: str) -> str:
    """The ``Example:`` paragraph of ``command``'s help; ``\\b`` keeps click from rewrapping the lines."""
    return "Example:\n\n\b\n" + "\n".join(f"  {line}" for line in EXAMPLES[command])


JOBS_HELP = "worker processes (default: the machine's cores, at most 8)"
QUIET_HELP = "no progress bar and no summary (errors are still printed)"
EXECUTOR_HELP = (
    "local (processes on this machine, --jobs of them) or dask (needs the dask extra: pip install '.[dask]')"
)
SCHEDULER_HELP = (
    "with --executor dask: the scheduler's address (tcp://host:8786); default: a local cluster of --jobs workers"
)
