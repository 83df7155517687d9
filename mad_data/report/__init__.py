"""Reports for the paper: tables (Markdown, booktabs LaTeX), figures (PNG, PDF), ``index.md``,
a self-contained ``index.html`` and ``report.json`` with every number shown.

```python
from mad_data.report import build_report

result = build_report("processed", "results", "raw/humaneval", "report")
print(result.sections, result.tables)
```
"""

from mad_data.report.build import (
    ReportResult,
    ReportSection,
    build_report,
    load_report_options,
    report_cli,
)

__all__ = ["ReportResult", "ReportSection", "build_report", "load_report_options", "report_cli"]
