"""``[report]``: how the report shows numbers and draws figures."""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import Field

from mad_data.core.options import OptionsModel


@dataclass(frozen=True)
class Formats:
    """How numbers are shown (from the ``[report]`` options)."""

    decimals: int = 2
    stat_decimals: int = 3
    p_decimals: int = 3


class ReportSection(OptionsModel):
    """``[report]``: how the report shows numbers and draws figures."""

    title: str = Field(default="mad-data report", description="the heading of index.md and index.html")
    decimals: int = Field(
        default=2, ge=0, le=10, description="decimals of measured values: speeds, percentages, deviations, means"
    )
    stat_decimals: int = Field(
        default=3, ge=0, le=10, description="decimals of test statistics, correlations and effect sizes"
    )
    p_decimals: int = Field(
        default=3, ge=1, le=10, description="decimals of p-values; smaller p-values are shown as `< 0.001` (for 3)"
    )
    figures: bool = Field(default=True, description="draw the figures (PNG and PDF)")
    dpi: int = Field(default=150, ge=50, le=600, description="resolution of the PNG figures (and raster parts of PDFs)")
    latex_float: bool = Field(
        default=True,
        description="wrap each LaTeX tabular in a table float with caption and "
        "label tab:<name>; false: the bare tabular",
    )

    def formats(self) -> Formats:
        return Formats(self.decimals, self.stat_decimals, self.p_decimals)
