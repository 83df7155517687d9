"""Reports for the paper: tables (Markdown, booktabs LaTeX), figures (PNG, PDF), ``index.md``,
a self-contained ``index.html`` and ``report.json`` with every number shown.

```python
from mad_data.report import build_report

result = build_report("processed", "results", "raw/humaneval", "report")
print(result.sections, result.tables)
```
"""

from mad_data.core.lazy import lazy_exports

_EXPORTS = {
    "ReportSection": "mad_data.core.options.report",
    **dict.fromkeys(("ReportResult", "build_report", "load_report_options"), "mad_data.report.build"),
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
