"""The tidy telemetry of one log: the canonical channels held on the resampling grid, the same
table whichever path (fast readers or the python-can reference) decoded the samples."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mad_data.can.resample import hold, make_grid
from mad_data.core.channels import CHANNELS

if TYPE_CHECKING:  # pydantic's model: a single log's ingest imports none (mad_data.can.single)
    from mad_data.core.options.can import ResampleSection


def telemetry_columns() -> list[str]:
    return ["driver_id", "t_s", *CHANNELS]


def telemetry_table(
    duration_s: float,
    series: dict[str, tuple[np.ndarray, np.ndarray]],
    resample: ResampleSection,
    driver_id: str = "",
):
    """``(table, gaps, samples)``: the driver's id on every row (so a file read alone, without
    its ``driver=<id>`` folder, still names its driver), each channel's ``(times from the first frame, values)`` held
    on the grid, channels without samples all NaN; the gaps longer than ``resample.max_gap_s``
    per channel; the number of grid samples. The caller has checked the grid's size
    (:func:`mad_data.can.resample.check_grid`) where its path wants that error to come."""
    columns, gaps, samples = telemetry_arrays(duration_s, series, resample, driver_id)
    return columns_frame(columns), gaps, samples


def telemetry_arrays(
    duration_s: float,
    series: dict[str, tuple[np.ndarray, np.ndarray]],
    resample: ResampleSection,
    driver_id: str = "",
) -> tuple[dict[str, np.ndarray], dict[str, int], int]:
    """:func:`telemetry_table` as ``{column: array}`` in :func:`telemetry_columns` order, without
    pandas (``mad-data ingest`` writes its Parquet from these with pyarrow alone)."""
    grid = make_grid(duration_s, resample.rate_hz)
    columns: dict[str, np.ndarray] = {"driver_id": np.full(grid.shape, driver_id, dtype=object), "t_s": grid}
    for channel in CHANNELS:
        columns[channel] = np.full(grid.shape, np.nan)
    gaps: dict[str, int] = {}
    for channel, (times, values) in series.items():
        columns[channel], gaps[channel] = hold(times, values, grid, resample.max_gap_s)
    return {name: columns[name] for name in telemetry_columns()}, gaps, int(grid.size)


def columns_frame(columns: dict[str, np.ndarray]):
    """The pandas table of :func:`telemetry_arrays`' columns."""
    # pandas only here, where the table is made: importing the ingest modules stays light
    import pandas as pd

    return pd.DataFrame(columns, columns=telemetry_columns())
