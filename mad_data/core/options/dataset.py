"""``[dataset]``: what the dataset card says that the data cannot."""

from __future__ import annotations

from pydantic import Field

from mad_data.core.options import OptionsModel


class DatasetSection(OptionsModel):
    """``[dataset]``: what the dataset card says that the data cannot."""

    name: str | None = Field(
        default=None,
        description="dataset name (card title, Croissant name); default: [study].name when the study states one, "
        "else the card says the name is not stated",
    )
    license: str | None = Field(
        default=None,
        description="licence id in the card header (Hugging Face style, e.g. cc-by-4.0); unset: the card says "
        "`license: unknown` and that no licence was stated",
    )
    language: list[str] = Field(
        default_factory=list,
        description="languages of the text (ISO 639-1, e.g. zh, en); empty: the card says they are not stated",
    )
    description: str | None = Field(
        default=None,
        description="what the data is (who drove where, how it was collected); unset: the card describes only "
        "what the built files show",
    )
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
