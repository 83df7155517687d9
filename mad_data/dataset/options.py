"""``[dataset]``: what the dataset card says that the data cannot."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class DatasetSection(BaseModel):
    """``[dataset]``: what the dataset card says that the data cannot."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(default="mad-data-driving-styles", description="dataset name (card title, Croissant name)")
    license: str = Field(default="cc-by-4.0", description="licence id in the card header (Hugging Face style)")
    license_url: str | None = Field(default=None, description="licence URL for Croissant; default: known ids' URL")
    synthetic: bool = Field(
        default=False,
        description="the data is the toolkit's synthetic sample (the card says so "
        "at the top); the sample's mad-data.toml sets it",
    )
    url: str | None = Field(default=None, description="where the dataset is published, if anywhere")
    citation: str | None = Field(default=None, description="how to cite the dataset (BibTeX or text)")
    task_categories: list[str] = Field(
        default_factory=lambda: ["tabular-classification", "text-generation"],
        description="Hugging Face task categories of the card header",
    )
    tags: list[str] = Field(
        default_factory=lambda: ["driving-style", "can-bus", "llm-agents", "autonomous-driving", "human-alignment"],
        description="card header tags",
    )
