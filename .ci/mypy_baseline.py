"""Check that the mypy baseline in pyproject.toml is exact: every module listed there still has
exactly the error count recorded beside it (`#   mad_data.x: N`), so a fix is noticed (the module
leaves the list, or its count drops) and so is a new error hidden by `ignore_errors`.

It runs mypy once more with the baseline's `ignore_errors = true` taken out and counts the errors per
module. Usage: `python .ci/mypy_baseline.py [MYPY COMMAND ...]` (default: this Python's `-m mypy`).
"""

import re
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

root = Path(__file__).resolve().parents[1]
text = (root / "pyproject.toml").read_text()
# the baseline block: its comment lines with the counts, then its module list, then ignore_errors
block = re.search(r"\[\[tool\.mypy\.overrides\]\]\n# the baseline:.*?ignore_errors = true\n", text, re.S)
if block is None:
    sys.exit("pyproject.toml: no mypy baseline block (`# the baseline: ...` ending in `ignore_errors = true`)")
recorded = {m: int(n) for m, n in re.findall(r"^#\s+(mad_data[\w.]+): (\d+)", block.group(0), re.M)}
listed = set(re.findall(r'^\s+"(mad_data[\w.]+)",$', block.group(0), re.M))
problems = [f"{m}: listed but no count recorded" for m in sorted(listed - recorded.keys())]
problems += [f"{m}: a count recorded but not listed" for m in sorted(recorded.keys() - listed)]

unignored = text.replace(block.group(0), block.group(0).replace("ignore_errors = true\n", ""))
command = sys.argv[1:] or [sys.executable, "-m", "mypy"]
with tempfile.TemporaryDirectory() as tmp:
    config = Path(tmp) / "mypy.toml"
    config.write_text(unignored)
    # the command is CI's own mypy (or the one given on the command line), never untrusted input
    run = subprocess.run(  # noqa: S603
        [*command, "--config-file", str(config), "mad_data"], cwd=root, capture_output=True, text=True
    )
found: Counter[str] = Counter()
for path in re.findall(r"^(mad_data/\S+?\.py):\d+: error:", run.stdout, re.M):
    module = path.removesuffix(".py").removesuffix("/__init__").replace("/", ".")
    found[module] += 1
for module in sorted(recorded.keys() | found.keys()):
    if recorded.get(module) != found.get(module, 0):
        where = "recorded" if module in recorded else "not in the baseline"
        problems.append(f"{module}: {found.get(module, 0)} errors, {where} {recorded.get(module, '')}".rstrip())
if problems:
    sys.exit("mypy baseline (pyproject.toml) is not exact:\n  " + "\n  ".join(problems))
print(f"mypy baseline exact: {sum(found.values())} errors in {len(found)} modules")
