"""Options models whose limits stay out of their dump while at their defaults.

A limit (a longest line, a largest inflated size) only refuses an input; it never changes what a
build writes. Left out of a section's dump at its default, it stays out of the stage digests, so
adding a limit, or a new release's default for one, reruns no stage of an earlier build.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

from pydantic import BaseModel, model_serializer


class BoundedModel(BaseModel):
    """A model whose ``limit_fields`` are dumped only when they differ from their default."""

    limit_fields: ClassVar[tuple[str, ...]] = ()

    @model_serializer(mode="wrap")
    def _without_default_limits(self, handler: Callable[[Any], Any]) -> Any:
        data = handler(self)
        for name in self.limit_fields:
            if isinstance(data, dict) and getattr(self, name) == type(self).model_fields[name].default:
                data.pop(name, None)
        return data
