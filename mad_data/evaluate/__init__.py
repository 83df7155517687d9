"""The evaluator: score agent telemetry on the study's metrics, per run and per condition, and
compare the conditions (``docs/evaluate.md``).

```python
from mad_data.evaluate import EvaluateSection, run_evaluation

result = run_evaluation("raw/runs", "results", EvaluateSection(time_base="sim"), jobs=4)
print(result.status_counts, result.metrics.conditions[0].collisions_per_km_study)
```

Names are imported on first use, so that the study's config (``mad_data.study_plan.config``) can import
:class:`~mad_data.core.options.evaluate.EvaluateSection` without loading pandas and scipy.
"""

from __future__ import annotations

_EXPORTS = {
    "EvaluateSection": "mad_data.core.options.evaluate",
    "EvaluationResult": "mad_data.evaluate.api",
    "evaluate": "mad_data.evaluate.api",
    "load_options": "mad_data.evaluate.api",
    "run_evaluation": "mad_data.evaluate.api",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'mad_data.evaluate' has no attribute {name!r}")
