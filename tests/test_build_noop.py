"""A build that changes nothing: every stage skipped, the dataset card kept (its fingerprint is the
manifest's ``finalize``), no file written and none of the heavy libraries imported; and what the
card step keeps is still rewritten when its code or its own files change."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from functools import cache
from pathlib import Path

import pytest

from conftest import RAW, REPO
from mad_data.engine import code
from mad_data.engine.runner import run_build
from mad_data.study_plan.plan import plan

#: run in a fresh interpreter: the console script's own entry point, then what it imported
NO_OP = """
import sys
from mad_data.cli import main
sys.argv = ["mad-data", "build", "--raw", sys.argv[1], "--out", sys.argv[2], "-q"]
try:
    main()
except SystemExit as exc:
    code = exc.code
print(code, sorted(m for m in ("pandas", "numpy", "pyarrow", "matplotlib", "scipy", "cantools") if m in sys.modules))
"""


def snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    """(inode, mtime) of every file: a file rewritten with the same bytes still shows."""
    return {p.relative_to(folder).as_posix(): (p.stat().st_ino, p.stat().st_mtime_ns) for p in folder.rglob("*")}


@pytest.fixture()
def clean_code_cache():
    code.clear_cache()
    yield
    code.clear_cache()


def test_a_no_op_build_imports_no_heavy_library_and_writes_nothing(tmp_path, built):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    before, beside = snapshot(out), sorted(p.name for p in tmp_path.iterdir())
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run(
        [sys.executable, "-c", NO_OP, str(RAW), str(out)], capture_output=True, text=True, env=env, check=True
    )
    assert done.stdout.splitlines()[-1] == "0 []"  # before: pandas, numpy and pyarrow (the card's table)
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == beside  # no staging tree left beside it


def test_the_manifest_holds_the_card_steps_fingerprint(built):
    manifest = json.loads((built / "manifest.json").read_text(encoding="utf-8"))
    assert len(manifest["finalize"]) == 64 and set(manifest["finalize"]) <= set("0123456789abcdef")


@pytest.mark.parametrize(
    ("name", "damage"),
    [
        ("README.md", lambda path: path.write_text(path.read_text(encoding="utf-8") + "my note\n", encoding="utf-8")),
        ("demonstrations.parquet", Path.unlink),
        ("SHA256SUMS", lambda path: path.write_text("", encoding="utf-8")),
    ],
)
def test_a_damaged_card_file_is_written_again(tmp_path, built, name, damage):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    damage(out / name)
    result = run_build(RAW, out, plan, jobs=1)
    assert result.ran == [] and result.changed is True
    assert (out / name).read_bytes() == (built / name).read_bytes()


def test_an_edit_to_the_card_code_writes_the_card_again(tmp_path, built, monkeypatch, clean_code_cache):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    card = code.ROOT / "dataset" / "croissant.py"  # in the closure of finalize.code (dataset.card imports it)
    real = code.file_sha256

    @cache
    def seen(path: Path) -> str:
        return hashlib.sha256(b"edited").hexdigest() if path == card else real(path)

    monkeypatch.setattr(code, "file_sha256", seen)
    before = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    readme = (out / "README.md").stat().st_ino
    result = run_build(RAW, out, plan, jobs=1)
    after = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    assert result.ran == [] and result.changed is True  # no stage reruns: only the card step's code changed
    assert after["stages"] == before["stages"] and after["finalize"] != before["finalize"]
    assert (out / "README.md").stat().st_ino != readme  # written by this build, not carried over
    assert (out / "README.md").read_bytes() == (built / "README.md").read_bytes()
