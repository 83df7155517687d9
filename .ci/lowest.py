"""Print pip constraints pinning every direct dependency (and test extra) at the lowest version its
bound allows: CI's second install, so that the lower bounds are the ones tested."""

import re
import sys
try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib
from pathlib import Path

project = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]
requirements = project["dependencies"] + project["optional-dependencies"]["test"]
for requirement in requirements:
    spec, _, marker = requirement.partition(";")
    match = re.fullmatch(r"\s*([A-Za-z0-9_.-]+)(\[[^\]]*\])?\s*(>=|==)\s*([^,\s]+)\s*", spec)
    if match is None:
        sys.exit(f"pyproject.toml: {requirement!r}: expected NAME>=LOWEST or NAME==VERSION")
    name, _, _, version = match.groups()
    print(f"{name}=={version}" + (f"; {marker.strip()}" if marker else ""))
